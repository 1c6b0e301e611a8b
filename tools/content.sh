#!/usr/bin/env bash
# make content: the demo packages of `make run`, one folder per object
# (OUTDIR/<id>/<id>.json), packed with `w3dc pack`.
#
#   W3DC_BIN=build/bin tools/content.sh OUTDIR
#
# Sources, downloaded once into build/content-src/ with the registries'
# ordinary clients (../shared/content/README.md, "Obtainable on any Debian
# machine"):
#   npm:    bunny, teapot (JavaScript arrays, written out as OBJ here)
#   Debian: libirrlicht-doc (ninja.b3d: skinned, textured, 20 animation
#           ranges in one clip), assimp-testmodels (Testwuson.X: skinned and
#           animated; duck.dae: static and textured)
# and, when ../shared/content is present (W3DC_SHARED), the models listed
# there.  A package is packed again only when its source or w3dc is newer,
# so a second run does nothing.  A source that cannot be fetched (no
# network, no apt lists) is reported and skipped; the exit status is 1 when
# a package failed to pack, or when no package could be made at all.
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
out=${1:?usage: tools/content.sh OUTDIR}
w3dc=$W3DC_BIN/w3dc
src=$root/build/content-src
mkdir -p "$out" "$src/log" || exit 1
failed=0 made=0 skipped=0

say() { echo "content: $*"; }

# ---- downloads ----

fetch_npm() {
    local pkg=$1
    [ -d "$src/npm/$pkg/package" ] && return 0
    command -v npm >/dev/null || { say "npm is missing: $pkg skipped"; return 1; }
    mkdir -p "$src/npm/$pkg" &&
        (cd "$src/npm" && npm pack --silent "$pkg" >"$pkg.name" 2>"$pkg.log") &&
        tar xzf "$src/npm/$(cat "$src/npm/$pkg.name")" -C "$src/npm/$pkg" ||
        { say "npm pack $pkg failed (see $src/npm/$pkg.log): skipped"; rm -rf "$src/npm/$pkg"; return 1; }
}

fetch_deb() {
    local pkg=$1
    [ -f "$src/deb/$pkg.done" ] && return 0
    command -v apt-get >/dev/null || { say "apt-get is missing: $pkg skipped"; return 1; }
    mkdir -p "$src/deb" &&
        (cd "$src/deb" && apt-get download "$pkg" >"$pkg.log" 2>&1) &&
        dpkg-deb -x "$(ls "$src/deb/${pkg}"_*.deb | head -n 1)" "$src/deb/root" &&
        touch "$src/deb/$pkg.done" ||
        { say "apt-get download $pkg failed (apt-get update first?): skipped"; return 1; }
}

# npm's JavaScript arrays (exports.positions, exports.cells) as an OBJ.
js_to_obj() {
    local js=$1 obj=$2
    [ -f "$obj" ] && [ "$obj" -nt "$js" ] && return 0
    mkdir -p "$(dirname "$obj")" || return 1
    command -v node >/dev/null || { say "node is missing: $obj skipped"; return 1; }
    node -e '
        const m = require(process.argv[1]);
        const lines = m.positions.map(p => "v " + p.join(" "));
        for (const c of m.cells) lines.push("f " + c.map(i => i + 1).join(" "));
        require("fs").writeFileSync(process.argv[2], lines.join("\n") + "\n");
    ' "$js" "$obj.tmp" && mv "$obj.tmp" "$obj"
}

# ---- packing ----

# pack ID SOURCE [OPTIONS...]: OUTDIR/ID from SOURCE unless it is up to date
# (newer than the source, the files beside it and w3dc).
pack() {
    local id=$1 source=$2 json=$out/$1/$1.json
    shift 2
    if [ -f "$json" ] && [ "$json" -nt "$w3dc" ] &&
        [ -z "$(find "$(dirname "$source")" -maxdepth 1 -newer "$json" -print -quit)" ]; then
        skipped=$((skipped + 1))
        return
    fi
    if "$w3dc" pack "$source" -o "$out/$id" --name "$id" "$@" >"$src/log/$id.log" 2>&1; then
        say "$id: packed from ${source#"$root"/}"
        made=$((made + 1))
    else
        say "$id: FAILED: $(grep -v warning "$src/log/$id.log" | head -n 1)"
        failed=$((failed + 1))
    fi
}

[ -x "$w3dc" ] || { say "$w3dc is not built (make first)"; exit 1; }

if fetch_npm bunny && js_to_obj "$src/npm/bunny/package/index.js" "$src/obj/bunny/bunny.obj"; then
    pack bunny "$src/obj/bunny/bunny.obj"
fi
if fetch_npm teapot && js_to_obj "$src/npm/teapot/package/teapot.js" "$src/obj/teapot/teapot.obj"; then
    pack teapot "$src/obj/teapot/teapot.obj"
fi
if fetch_deb libirrlicht-doc; then
    media=$src/deb/root/usr/share/doc/libirrlicht-dev/media
    pack ninja "$media/ninja.b3d.gz"  # as Debian ships it: w3dc pack inflates it
fi
if fetch_deb assimp-testmodels; then
    models=$src/deb/root/usr/share/assimp/models
    pack wuson "$models/X/Testwuson.X"
    pack duck "$models/Collada/duck.dae"
fi

# The models of ../shared/content (README table), packed from there.
shared=$W3DC_SHARED/content
if [ -d "$shared" ]; then
    while read -r id rel; do
        [ -f "$shared/$rel" ] && pack "$id" "$shared/$rel"
    done <<'EOF'
cesiumman      CesiumMan/glTF-Binary/CesiumMan.glb
fox            Fox/glTF-Binary/Fox.glb
riggedfigure   RiggedFigure/RiggedFigure.glb
simpleskin     SimpleSkin/SimpleSkin.gltf
greenman       greenman/greenman.glb
greenman_sword greenman/greenman_sword.glb
girl           girl/girl.glb
wizard         Quaternius_Wizard/Wizard.glb
robot          Quaternius_Robot/robot.glb
robotexpressive RobotExpressive/RobotExpressive.glb
epileptic      assimp_skinned/BCN_Epileptic.X
huesitos       assimp_skinned/huesitos.fbx
skeleton_fbx   assimp_skinned/animation_with_skeleton.fbx
ninja_shared   irrlicht_ninja/ninja.b3d
hand           webxr_generic_hand/left.glb
cesiumman_dae  derived/CesiumMan_assimp_export/CesiumMan.dae
cesiumman_75k  derived/CesiumMan_subdiv2.glb
cesiumman_299k derived/CesiumMan_subdiv3.glb
spider         static/assimp_spider_obj/spider.obj
milktruck      static/CesiumMilkTruck/CesiumMilkTruck.gltf
flighthelmet   static/FlightHelmet/FlightHelmet.gltf
bunny_69k      static/stanford_bunny/bun_zipper.ply
dragon         static/stanford_dragon/dragon_vrip.ply.gz
utah_teapot    static/utah_teapot/teapot.obj
EOF
fi

say "$made packed, $skipped up to date, $failed failed"
[ "$failed" -eq 0 ] && [ $((made + skipped)) -gt 0 ]
