#!/usr/bin/env bash
# Suite "pack": `w3dc pack` on every model of ../shared/content.
#
#  - every model packs, or (the files assimp refuses) fails with exit 1, one
#    line on stderr, and nothing left behind;
#  - every package passes `w3dc check` (skipped until check exists);
#  - the summary (--summary-json) says what the sources say: triangles, clips
#    and weight sums counted by tests/pack/reference.py from the glTF/OBJ
#    files themselves, bones, sub-meshes and merges from the README's
#    description of each model;
#  - fidelity: decoded positions of static models within half a quantisation
#    step of the source; skinned poses (`w3dc pose`) against the glTF source
#    skinned by reference.py (skipped until pose exists);
#  - the options: --strict, --clip, a missing texture, an OUTDIR that is not
#    a package, packing twice.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
w3dc=$W3DC_BIN/w3dc
ref=$here/reference.py

if ! t_have_shared; then
    t_skip "pack: ../shared is absent (set W3DC_SHARED to its path)"
    t_summary pack
    exit
fi
if ! command -v python3 >/dev/null; then
    t_skip "pack: python3 is missing"
    t_summary pack
    exit
fi
content=$W3DC_SHARED/content
tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-pack.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
have() { "$w3dc" "$1" --help >/dev/null 2>&1; }

# Models assimp 5.2 cannot read (README: "the converter must report it cleanly").
refused=" minetest_character/character.b3d "

# id of a model path: its path with '/' and '.' made '_'.
model_id() { local s=${1%.*}; s=${s//\//_}; echo "${s//./_}"; }
# The NAME w3dc pack gives by default: the file's base name without extension
# (both of MODEL.ply.gz).
model_name() { local b=${1##*/}; b=${b%.gz}; echo "${b%.*}"; }
# json_get FILE KEY: one field of a summary.
json_get() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get(sys.argv[2], ""))' "$1" "$2"; }

models=$(cd "$content" && find . -type f \( -iname '*.glb' -o -iname '*.gltf' -o -iname '*.fbx' \
    -o -iname '*.dae' -o -iname '*.obj' -o -iname '*.x' -o -iname '*.b3d' -o -iname '*.ply' -o -iname '*.ply.gz' \) |
    sed 's|^\./||' | sort)

for rel in $models; do
    id=$(model_id "$rel") out=$tmp/pkg/$id
    "$w3dc" pack "$content/$rel" -o "$out" --summary-json >"$tmp/$id.sum" 2>"$tmp/$id.err"
    rc=$?
    if [[ $refused == *" $rel "* ]]; then
        lines=$(wc -l <"$tmp/$id.err")
        left=$(ls -d "$out"* 2>/dev/null | wc -l)
        if [ "$rc" -eq 1 ] && [ "$lines" -eq 1 ] && [ "$left" -eq 0 ]; then
            t_pass "pack $rel: refused cleanly: $(cat "$tmp/$id.err")"
        else
            t_fail "pack $rel: exit $rc, $lines stderr lines, $left folders left (want 1, 1, 0)"
        fi
        continue
    fi
    if [ "$rc" -ne 0 ] || [ ! -f "$out/$(model_name "$rel").json" ]; then
        t_fail "pack $rel: exit $rc: $(grep -v warning "$tmp/$id.err" | head -n 1)"
        continue
    fi
    t_pass "pack $rel"
    if have check; then
        if "$w3dc" check "$out/$(model_name "$rel").json" >"$tmp/$id.check" 2>&1; then
            t_pass "check $rel"
        else
            t_fail "check $rel: $(head -n 3 "$tmp/$id.check" | tr '\n' ' ')"
        fi
    else
        t_skip "check $rel: w3dc check is not built"
    fi
done

# expect REL KEY=VALUE...: the summary of REL has these values; the source's
# own counts (reference.py facts: triangles, clips in the file, weight sums)
# are checked for glTF and OBJ files.
expect() {
    local rel=$1 id sum key want got bad=""
    shift
    id=$(model_id "$rel") sum=$tmp/$(model_id "$rel").sum
    if [ ! -s "$sum" ] || [ "$(json_get "$sum" ok)" != True ]; then
        t_fail "summary $rel: no summary"
        return
    fi
    local checks=("$@")
    case $rel in
    *.glb | *.gltf | *.obj | *.ply | *.ply.gz)
        facts=$(python3 "$ref" facts "$content/$rel") || { t_fail "summary $rel: reference.py"; return; }
        for pair in triangles:triangles clips:source_clips weights_renormalised:weights_renormalised; do
            # a value given explicitly replaces the source's count
            [[ " ${checks[*]}" == *" ${pair#*:}="* ]] && continue
            want=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$facts" "${pair%%:*}")
            checks+=("${pair#*:}=$want")
        done ;;
    esac
    for kv in "${checks[@]}"; do
        key=${kv%%=*} want=${kv#*=}
        got=$(json_get "$sum" "$key")
        [ "$got" = "$want" ] || bad="$bad $key=$got (want $want)"
    done
    if [ -z "$bad" ]; then t_pass "summary $rel: ${checks[*]}"; else t_fail "summary $rel:$bad"; fi
}

# README: 19 joints, 1 texture, 210 vertices whose weights do not sum to 1.
expect CesiumMan/glTF-Binary/CesiumMan.glb clips=1 bones=19 submeshes=1 textures=1 weights_cut=0 skinned_meshes=1
# README: 24 joints, 3 clips.
expect Fox/glTF-Binary/Fox.glb clips=3 bones=24 submeshes=1 textures=1 weights_cut=0
# README: 2 textures, 5 rigid meshes parented to bones.  32 joints.
expect Quaternius_Wizard/Wizard.glb clips=11 bones=32 submeshes=2 textures=2 rigid_merged=5 skinned_meshes=1 shapes=1 animated_nodes=0
# README: 2 skins, 12 rigid parts under bones (15 meshes as assimp splits
# them by material), morph targets left out.
expect RobotExpressive/RobotExpressive.glb clips=14 bones=44 skinned_meshes=4 rigid_merged=15 shapes=1 morph_meshes=3
# README: 2 skinned meshes sharing one skin, merged.  23 joints + the
# animated armature node above them.
expect girl/girl.glb clips=2 bones=24 skinned_meshes=2 shapes=1 submeshes=1
# README: 19 groups (one shape each), 4 textured materials.
expect static/assimp_spider_obj/spider.obj shapes=19 streams=19 submeshes=19 textures=4 bones=0
# README: 4 sub-meshes, one atlas.  Its one clip turns the two wheel nodes
# (node animation, no skin): they become bones (the root node, the two
# wheels and the two nodes between), the wheel mesh is merged twice into the
# animated shape, weighted 1 to each wheel; the body stays a static shape.
# Triangles: the source's 2856 (reference.py facts) and the second wheel's
# 768 (accessor 10: 2304 indices).
expect static/CesiumMilkTruck/CesiumMilkTruck.gltf triangles=3624 clips=1 shapes=2 streams=2 submeshes=4 textures=1 bones=5 rigid_merged=2 animated_nodes=2 outside_channels=0
# README: up to 6 weights per vertex.  Counts as assimp 5.2 reads the file:
# 2112 triangles, 15 nodes in the skeleton, 1515 vertices over 4 weights.
expect assimp_skinned/animation_with_skeleton.fbx triangles=2112 bones=15 clips=1 weights_cut=1515 cameras=1 lights=1
# gzip-compressed PLY, inflated by w3dc pack: one static shape.
expect static/stanford_dragon/dragon_vrip_res4.ply.gz shapes=1 submeshes=1 bones=0 textures=0

# ---- fidelity: a static model's decoded positions ----
for rel in static/utah_teapot/teapot.obj static/stanford_bunny/bunny_lowres_npm.obj \
    static/stanford_dragon/dragon_vrip_res4.ply.gz; do
    id=$(model_id "$rel")
    s3d=$tmp/pkg/$id/$(model_name "$rel")_0.s3d
    if "$w3dc" decode "$s3d" >"$tmp/$id.dump" 2>"$tmp/$id.derr"; then
        read -r worst slack < <(python3 "$ref" near "$tmp/$id.dump" "$content/$rel")
        # Half a step, and the float rounding of the dequantisation (§8.2).
        if python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= 0.5 + float(sys.argv[2]) else 1)' "$worst" "$slack"; then
            t_pass "fidelity $rel: decoded positions within $worst quantisation steps"
        else
            t_fail "fidelity $rel: a decoded position is $worst steps from the source (max 0.5 + $slack)"
        fi
    else
        t_fail "fidelity $rel: w3dc decode: $(head -n 1 "$tmp/$id.derr")"
    fi
done

fox=$content/Fox/glTF-Binary/Fox.glb

# A PLY has no material: the package gets VRML97's default one (§6.27:
# diffuse 0.8, ambientIntensity 0.2, no specular), not the white diffuse,
# specular and ambient that assimp makes up for it.
for rel in static/stanford_bunny/bun_zipper.ply static/stanford_dragon/dragon_vrip_res4.ply.gz; do
    pkg=$tmp/pkg/$(model_id "$rel")/$(model_name "$rel").json
    got=$(python3 -c 'import json,sys; m=json.load(open(sys.argv[1]))["object"]["shapes"][0]["materials"][0]; print(m["diffuse"], m["specular"], m["ambient"])' "$pkg" 2>&1)
    t_check "material $rel: VRML97's default ($got)" test "$got" = "[0.8, 0.8, 0.8] [0, 0, 0] 0.2"
done

# ---- fidelity: skinned poses against the glTF source ----
# `w3dc pose` decodes the package (SC3DMC, ANM, BBA) and skins it on the CPU;
# reference.py skins the glTF itself.  Compared as point sets (the decoded
# vertex order is SC3DMC's), both ways.  Tolerance: 1/500 of the model's
# size.  The 12-bit positions alone are within 1/8190 of it; the rest is the
# BBA quantiser (W3DC_BBA_ENCODE_DEFAULTS: 1e-3 rad per Euler angle, so a
# limb of length L moves by up to ~2e-3 L per bone of the chain).
# pose_check NAME PACKAGE MODEL CLIP T [REF_T]: REF_T (default T) is the
# reference's time; a different one shows that the comparison can fail.
# $ref_flags: more arguments of `reference.py skin` (--moving).
ref_flags=
pose_check() {
    local name=$1 pkg=$2 model=$3 clip=$4 t=$5 rt=${6:-$5} d
    if ! "$w3dc" pose "$pkg" --time "$t" >"$tmp/pose.txt" 2>"$tmp/pose.err"; then
        t_fail "$name: w3dc pose: $(head -n 1 "$tmp/pose.err")"
        return 2
    fi
    python3 "$ref" skin "$model" "$clip" "$rt" $ref_flags >"$tmp/ref.txt" || { t_fail "$name: reference.py"; return 2; }
    d=$(python3 "$ref" distance "$tmp/ref.txt" "$tmp/pose.txt")
    dist=${d% *} diag=${d#* }
    python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= float(sys.argv[2]) / 500 else 1)' "$dist" "$diag"
}
if have pose; then
    cm=$content/CesiumMan/glTF-Binary/CesiumMan.glb
    pose_check "pose CesiumMan" "$tmp/pkg/$(model_id CesiumMan/glTF-Binary/CesiumMan.glb)/CesiumMan.json" "$cm" clip0 0.5 1.03
    case $? in
    0) t_fail "pose CesiumMan: t=0.5 matches the source at t=1.03 ($dist): the comparison cannot fail" ;;
    1) t_pass "pose CesiumMan: t=0.5 differs from the source at t=1.03 by $dist" ;;
    esac
    # w3dc pose plays bba_streams[0]: one package per clip.  Fox has 3
    # clips; Wizard 5 rigid props merged under bones; girl 2 skins merged;
    # RobotExpressive 2 skins, 15 rigid parts and morph targets (left out).
    while read -r rel clip times <&3; do
        name=$(model_name "$rel")
        "$w3dc" pack "$content/$rel" --clip "$clip" -o "$tmp/pose_$name$clip" >/dev/null 2>&1
        for t in $times; do
            if pose_check "pose $name $clip t=$t" "$tmp/pose_$name$clip/$name.json" "$content/$rel" "$clip" "$t"; then
                t_pass "pose $name $clip t=$t: within $dist of the glTF source (size $diag)"
            elif [ $? -eq 1 ]; then
                t_fail "pose $name $clip t=$t: $dist from the glTF source (size $diag; max 1/500)"
            fi
        done
    done 3<<'EOF'
CesiumMan/glTF-Binary/CesiumMan.glb clip0 0 0.5 1.03 1.7
Fox/glTF-Binary/Fox.glb Survey 0 0.3 0.61 2.5
Fox/glTF-Binary/Fox.glb Walk 0 0.3 0.61
Fox/glTF-Binary/Fox.glb Run 0 0.3 0.61
Quaternius_Wizard/Wizard.glb Walk 0 0.4 0.9
girl/girl.glb RunTrack 0.2 0.7
RobotExpressive/RobotExpressive.glb Wave 0.5 1.2
EOF

    # Node animation outside the skins.  The milk truck's clip turns its
    # wheels: the animated shape holds the two wheels, against the glTF's
    # wheels placed by its own node animation (reference.py skin --moving).
    truck=static/CesiumMilkTruck/CesiumMilkTruck.gltf
    tpkg=$tmp/pkg/$(model_id "$truck")/CesiumMilkTruck.json
    ref_flags=--moving
    for t in 0 0.3 0.6 1.1; do
        if pose_check "pose milk truck t=$t" "$tpkg" "$content/$truck" clip0 "$t"; then
            t_pass "pose milk truck t=$t: wheels within $dist of the glTF source (size $diag)"
        elif [ $? -eq 1 ]; then
            t_fail "pose milk truck t=$t: wheels $dist from the glTF source (size $diag; max 1/500)"
        fi
    done
    ref_flags=
    # Vertex by vertex (a turned wheel is nearly the same point set as a
    # still one): every vertex of the animated shape at T0 = 0, matched to
    # its source vertex, must be where the source's animation moves that
    # vertex at T (the wheels: a rotation about their axle; the robot's and
    # the wizard's rigid props: their bone's motion), and must have moved.
    # track_check NAME PACKAGE MODEL CLIP T [POSE_T]: POSE_T (default T) is
    # the time the package is posed at; another one shows that it can fail.
    track_check() {
        local name=$1 pkg=$2 model=$3 clip=$4 t=$5 pt=${6:-$5} out
        "$w3dc" pose "$pkg" --time 0 >"$tmp/track0.txt" 2>"$tmp/track.err" &&
            "$w3dc" pose "$pkg" --time "$pt" >"$tmp/track1.txt" 2>>"$tmp/track.err" ||
            { t_fail "$name: w3dc pose: $(head -n 1 "$tmp/track.err")"; return 2; }
        out=$(python3 "$ref" track "$model" "$clip" 0 "$t" "$tmp/track0.txt" "$tmp/track1.txt") ||
            { t_fail "$name: reference.py track"; return 2; }
        read -r miss motion size <<<"$out"
        python3 -c 'import sys; m, mo, d = map(float, sys.argv[1:]); sys.exit(0 if m <= d / 500 and mo > d / 50 else 1)' \
            "$miss" "$motion" "$size"
    }
    track_check "track milk truck" "$tpkg" "$content/$truck" clip0 0.6 0
    case $? in
    0) t_fail "track milk truck: the wheels at rest match the source turned at t=0.6: the check cannot fail" ;;
    1) t_pass "track milk truck: the wheels at rest miss the source turned at t=0.6 by $miss" ;;
    esac
    while read -r rel clip t pkg <&3; do
        [ "$pkg" = - ] && pkg=$tmp/pose_$(model_name "$rel")$clip/$(model_name "$rel").json
        if track_check "track $rel $clip t=$t" "$pkg" "$content/$rel" "$clip" "$t"; then
            t_pass "track $rel $clip t=$t: every vertex within $miss of its source's motion ($motion; size $size)"
        elif [ $? -eq 1 ]; then
            t_fail "track $rel $clip t=$t: a vertex $miss from its source's motion ($motion; size $size; max 1/500, min 1/50)"
        fi
    done 3<<EOF
$truck clip0 0.3 $tpkg
$truck clip0 0.6 $tpkg
$truck clip0 1.1 $tpkg
RobotExpressive/RobotExpressive.glb Wave 0.5 -
RobotExpressive/RobotExpressive.glb Wave 1.2 -
Quaternius_Wizard/Wizard.glb Walk 0.4 -
EOF
else
    t_skip "pose: w3dc pose is not built"
fi

# ---- options and failures ----
if "$w3dc" pack "$fox" -o "$tmp/strict" --strict >/dev/null 2>"$tmp/strict.err"; then
    t_fail "strict: Fox (3 clips) packed with --strict"
elif [ -e "$tmp/strict" ] || ls -d "$tmp"/strict.tmp* >/dev/null 2>&1; then
    t_fail "strict: a folder was left behind"
else
    t_pass "strict: Fox's 3 clips refused: $(head -n 1 "$tmp/strict.err")"
fi
"$w3dc" pack "$fox" -o "$tmp/walk" --strict --clip Walk --summary-json >"$tmp/walk.sum" 2>/dev/null
t_check "strict --clip Walk: one clip" [ "$(json_get "$tmp/walk.sum" clips)" = 1 ]
"$w3dc" pack "$fox" -o "$tmp/fps" --clip Run --fps 10 >/dev/null 2>&1
t_check "--fps 10: one BBA stream written" [ -s "$tmp/fps/Fox_0_0.bba" ]
if "$w3dc" pack "$fox" -o "$tmp/noclip" --clip Dance >/dev/null 2>"$tmp/noclip.err"; then
    t_fail "--clip Dance: Fox has no such clip, yet packed"
else
    t_pass "--clip Dance refused: $(head -n 1 "$tmp/noclip.err")"
fi

# A missing texture is an error, and nothing is written.
mkdir -p "$tmp/src"
printf 'mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3 4/4\n' >"$tmp/src/quad.obj"
printf 'newmtl m\nKd 1 0 0\nmap_Kd nowhere.png\n' >"$tmp/src/quad.mtl"
if "$w3dc" pack "$tmp/src/quad.obj" -o "$tmp/quad" >/dev/null 2>"$tmp/quad.err"; then
    t_fail "missing texture: packed anyway"
elif [ "$(wc -l <"$tmp/quad.err")" -ne 1 ] || [ -e "$tmp/quad" ]; then
    t_fail "missing texture: want one line and no folder: $(cat "$tmp/quad.err")"
else
    t_pass "missing texture refused: $(cat "$tmp/quad.err")"
fi
printf 'newmtl m\nKd 1 0 0\n' >"$tmp/src/quad.mtl"
"$w3dc" pack "$tmp/src/quad.obj" -o "$tmp/quad" --summary-json >"$tmp/quad.sum" 2>/dev/null
t_check "untextured OBJ quad: 2 triangles" [ "$(json_get "$tmp/quad.sum" triangles)" = 2 ]
t_check "untextured OBJ quad keeps its colour" grep -q '"diffuse": \[1, 0, 0\]' "$tmp/quad/quad.json"

# OUTDIR: replaced when it holds a package, refused when it holds other files.
"$w3dc" pack "$tmp/src/quad.obj" -o "$tmp/quad" >/dev/null 2>&1
t_check "pack twice: the package is replaced" [ -f "$tmp/quad/quad.json" ]
t_check "pack twice: no temporary folder left" [ -z "$(ls -d "$tmp"/quad.tmp* 2>/dev/null)" ]
mkdir -p "$tmp/notpkg" && echo keep >"$tmp/notpkg/notes.txt"
if "$w3dc" pack "$tmp/src/quad.obj" -o "$tmp/notpkg" >/dev/null 2>&1; then
    t_fail "OUTDIR with other files: replaced"
else
    t_check "OUTDIR with other files: refused and kept" [ -f "$tmp/notpkg/notes.txt" ]
fi
if "$w3dc" pack "$tmp/src/nothing.obj" -o "$tmp/none" >/dev/null 2>"$tmp/none.err"; then
    t_fail "unreadable input: packed"
else
    t_check "unreadable input: one line" [ "$(wc -l <"$tmp/none.err")" -eq 1 ]
fi

t_summary pack
