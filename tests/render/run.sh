#!/usr/bin/env bash
# Golden-image tests of the poster renderer (`w3dc render`).
#
# Each case packages a model at test time into a temporary folder, renders
# it, and compares the PNG with tests/render/golden/CASE.png (`w3dc render
# --compare`: a pixel is off when a channel differs by more than 24; a case
# fails when more than 0.2% of the pixels are off).  On a failure the render
# and a difference image (red: off) are kept in build/test-logs/render/.
#
# The comparison must be able to fail: for each case the renderer is also
# run with deliberate faults (bind pose instead of the skinned pose, the
# texture upside down or left out, normals reversed) and each of those
# renders must FAIL the comparison.
#
# Cases from `w3dc pack` (glTF through assimp): CesiumMan at t = 0 and t = 1
# (textured, skinned) and CesiumMilkTruck (static, several materials, two
# textures).  Cases from the SC3DMC reference vectors (no pack needed; a
# package written here around a copy of the vector): CesiumMan's mesh with
# its texture, and the milk truck's five untextured sub-meshes.
#
#   W3DC_RENDER_UPDATE=1 tests/render/run.sh   rewrites the golden images
#                                              (look at them before committing)
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
. "$root/tests/lib.sh"
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
w3dc=$W3DC_BIN/w3dc
golden=$here/golden
logs=$root/build/test-logs/render
size=256x256
tolerance=24
max_over=0.002

# With a sanitizer build, Mesa's own leftovers are not ours to report.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$here/lsan.supp}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$logs"

have_render() { [ -x "$w3dc" ] && "$w3dc" render --help >/dev/null 2>&1; }
have_pack() { "$w3dc" pack --help >/dev/null 2>&1; }

# compare NAME RENDER: 0 when RENDER matches golden/NAME.png.
compare() {
    "$w3dc" render --compare "$golden/$1.png" "$2" --tolerance $tolerance \
        --max-over $max_over --diff "$tmp/$1.diff.png"
}

# golden_case NAME PACKAGE [RENDER OPTIONS...]: the render matches the golden
# image (or, with W3DC_RENDER_UPDATE=1, becomes it).
golden_case() {
    local name=$1 package=$2 out=$tmp/$1.png
    shift 2
    if ! "$w3dc" render "$package" -o "$out" --size $size "$@" 2>"$tmp/$name.err"; then
        t_fail "$name: w3dc render failed: $(head -n 3 "$tmp/$name.err")"
        return
    fi
    if [ "${W3DC_RENDER_UPDATE:-0}" = 1 ]; then
        cp "$out" "$golden/$name.png"
        t_pass "$name (golden image rewritten)"
        return
    fi
    if [ ! -f "$golden/$name.png" ]; then
        t_fail "$name: no golden image $golden/$name.png (W3DC_RENDER_UPDATE=1 makes it)"
        return
    fi
    local verdict
    if verdict=$(compare "$name" "$out"); then
        t_pass "$name: $verdict"
    else
        cp "$out" "$logs/$name.png"
        cp "$tmp/$name.diff.png" "$logs/$name.diff.png" 2>/dev/null
        t_fail "$name: $verdict (see $logs/$name.png and .diff.png)"
    fi
}

# fault_case NAME FAULT PACKAGE [RENDER OPTIONS...]: a render with FAULT does
# not pass as golden/NAME.png.
fault_case() {
    local name=$1 fault=$2 package=$3 out=$tmp/$1-$2.png
    shift 3
    if [ ! -f "$golden/$name.png" ] || [ "${W3DC_RENDER_UPDATE:-0}" = 1 ]; then
        t_skip "$name with $fault: no golden image to compare with"
        return
    fi
    if ! "$w3dc" render "$package" -o "$out" --size $size --fault "$fault" "$@" 2>/dev/null; then
        t_fail "$name with $fault: w3dc render failed"
        return
    fi
    local verdict
    if verdict=$(compare "$name" "$out"); then
        cp "$out" "$logs/$name-$fault.png"
        t_fail "$name with $fault: the comparison did not catch it: $verdict"
    else
        t_pass "$name with $fault is caught: $verdict"
    fi
}

# vector_package DIR CASE TRANSFORM MATERIALS [FILE...]: a package around
# the SC3DMC reference vector CASE with the given transform and materials
# (JSON arrays); FILEs (textures) are copied beside it.
identity='[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]'
z_up='[1,0,0,0, 0,0,-1,0, 0,1,0,0, 0,0,0,1]'  # column-major: model z -> world y
vector_package() {
    local dir=$1 case=$2 transform=$3 materials=$4
    shift 4
    mkdir -p "$dir"
    cp "$W3DC_SHARED/vectors/sc3dmc-real/$case/$case.s3d" "$dir/mesh.s3d"
    for f in "$@"; do cp "$f" "$dir/"; done
    cat >"$dir/package.json" <<EOF
{"object": {"name": "$case", "shapes": [{"filename": "mesh.s3d",
  "transform": $transform, "materials": $materials}]}}
EOF
}

# w3dc pack INPUT into DIR; prints the package's path.
pack() {
    "$w3dc" pack "$1" -o "$2" >"$2.log" 2>&1 || return 1
    ls "$2"/*.json 2>/dev/null | head -n 1
}

if ! have_render; then
    t_skip "render suite: $w3dc has no render command"
    t_summary render
    exit
fi
if ! t_have_shared; then
    t_skip "render suite: ../shared is absent (set W3DC_SHARED to its path)"
    t_summary render
    exit
fi
content=$W3DC_SHARED/content
vectors=$W3DC_SHARED/vectors/sc3dmc-real

# --- from the SC3DMC reference vectors -------------------------------------
# CesiumMan's mesh is Z-up in mesh space: the transform stands it up.
vector_package "$tmp/cm1" cm1_cesiumman_skin8 "$z_up" \
    '[{"texture": "CesiumMan.jpg", "specular": [0.2, 0.2, 0.2], "shininess": 0.3}]' \
    "$content/CesiumMan/glTF/CesiumMan.jpg"
golden_case vector-cesiumman "$tmp/cm1/package.json"
for fault in flip-v no-texture flip-normals; do
    fault_case vector-cesiumman $fault "$tmp/cm1/package.json"
done

truck_materials='[{"diffuse": [0.75, 0.75, 0.72]},
  {"diffuse": [0.0, 0.04, 0.02], "specular": [0.6, 0.6, 0.6], "shininess": 0.8, "transparency": 0.3},
  {"diffuse": [0.06, 0.06, 0.06]},
  {"diffuse": [0.15, 0.15, 0.15], "specular": [0.3, 0.3, 0.3]},
  {"diffuse": [0.15, 0.15, 0.15], "specular": [0.3, 0.3, 0.3]}]'
vector_package "$tmp/tr1" tr1_milktruck_submesh_float1 "$identity" "$truck_materials"
golden_case vector-milktruck "$tmp/tr1/package.json"
fault_case vector-milktruck flip-normals "$tmp/tr1/package.json"

# A texture that does not decode: a poster without it and a warning.
vector_package "$tmp/corrupt" cm1_cesiumman_skin8 "$z_up" '[{"texture": "broken.png"}]'
printf '\x89PNG\r\n\x1a\nnot really' >"$tmp/corrupt/broken.png"
if "$w3dc" render "$tmp/corrupt/package.json" -o "$tmp/corrupt.png" --size 64x64 \
        2>"$tmp/corrupt.err" && grep -q "warning: texture broken.png" "$tmp/corrupt.err"; then
    t_pass "corrupt texture: rendered without it, with a warning"
else
    t_fail "corrupt texture: $(head -n 2 "$tmp/corrupt.err")"
fi

# Sizes outside 16..2048 are a usage error (exit 2) with a clear message.
for bad in 15x64 64x2049 0x0; do
    "$w3dc" render "$tmp/tr1/package.json" -o "$tmp/bad.png" --size $bad 2>"$tmp/bad.err"
    rc=$?
    if [ $rc -eq 2 ] && grep -q "outside 16..2048" "$tmp/bad.err"; then
        t_pass "size $bad refused"
    else
        t_fail "size $bad: exit $rc, $(head -n 1 "$tmp/bad.err")"
    fi
done

# --- from w3dc pack ---------------------------------------------------------
if ! have_pack; then
    t_skip "packed cases: $w3dc has no pack command yet"
else
    if man=$(pack "$content/CesiumMan/glTF/CesiumMan.gltf" "$tmp/CesiumMan") && [ -n "$man" ]; then
        golden_case cesiumman-t0 "$man" --time 0
        golden_case cesiumman-t1 "$man" --time 1
        fault_case cesiumman-t1 no-skinning "$man" --time 1
        for fault in flip-v no-texture flip-normals; do
            fault_case cesiumman-t0 $fault "$man" --time 0
        done
    else
        t_fail "w3dc pack CesiumMan: $(tail -n 3 "$tmp/CesiumMan.log")"
    fi
    truck_src=$content/static/CesiumMilkTruck/CesiumMilkTruck.gltf
    if truck=$(pack "$truck_src" "$tmp/CesiumMilkTruck") && [ -n "$truck" ]; then
        golden_case milktruck "$truck" --yaw 40 --pitch 20
        for fault in no-texture flip-normals; do
            fault_case milktruck $fault "$truck" --yaw 40 --pitch 20
        done
    else
        t_fail "w3dc pack CesiumMilkTruck: $(tail -n 3 "$tmp/CesiumMilkTruck.log")"
    fi
fi

t_summary render
