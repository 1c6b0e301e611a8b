#!/usr/bin/env bash
# Package sizes (issue 5, docs/SIZES.md): what `w3dc pack` writes for the
# models of ../shared/content against the source as published, its gzip -9,
# and Draco (draco_encoder, Debian's `draco`) at the same quantisation
# (positions 12 bits, normals 10, texture coordinates 10).  Prints a
# Markdown table.
#
# Columns: source = the file(s) as published (a .gltf with its .bin and
# images); gzip = gzip -9 of the same bytes; images = the source's images;
# package = every file of the package; streams = the package without its
# textures (JSON + .s3d + .anm + .bba), against the source without its
# images.  Geometry: draco_encoder's OBJ input cannot carry the Table 1
# attributes (sub-mesh index, bone indices and weights), so both sides hold
# the same geometry:
# "s3d geom" is the .s3d streams without their Table 1 attribute sections,
# "Draco" is draco_encoder (default -cl 7) on an OBJ of the very vertices,
# normals, texture coordinates and triangles the .s3d decodes to.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
w3dc=$W3DC_BIN/w3dc
ref=$root/tests/pack/reference.py
content=$W3DC_SHARED/content
out=$root/build/bench/pack
if [ ! -d "$content" ]; then
    echo "pack bench: skipped, ../shared is absent (set W3DC_SHARED)"
    exit 0
fi
[ -x "$w3dc" ] || { echo "pack bench: $w3dc missing (run make first)"; exit 1; }
command -v python3 >/dev/null || { echo "pack bench: skipped, python3 is missing"; exit 0; }
have_draco=1
command -v draco_encoder >/dev/null || have_draco=0
rm -rf "$out" && mkdir -p "$out" || exit 1

models="CesiumMan/glTF-Binary/CesiumMan.glb Fox/glTF-Binary/Fox.glb
Quaternius_Wizard/Wizard.glb girl/girl.glb Quaternius_Robot/robot.glb
RiggedFigure/RiggedFigure.glb greenman/greenman.glb webxr_generic_hand/left.glb
derived/CesiumMan_subdiv2.glb derived/CesiumMan_subdiv3.glb
static/CesiumMilkTruck/CesiumMilkTruck.gltf static/FlightHelmet/FlightHelmet.gltf
static/stanford_bunny/bun_zipper.ply static/utah_teapot/teapot.obj"

ratio() {
    python3 -c 'import sys
try: print("%.2f" % (float(sys.argv[1]) / float(sys.argv[2])))
except (ValueError, ZeroDivisionError): print("-")' "$1" "$2"
}
field() { python3 -c 'import json,sys; print(int(json.load(open(sys.argv[1]))[sys.argv[2]]))' "$1" "$2"; }

echo "| model | triangles | source | gzip -9 | images | package | pkg/src | pkg/gzip | streams | streams/(src-img) | s3d geom | Draco | geom/Draco |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for rel in $models; do
    src=$content/$rel
    [ -f "$src" ] || continue
    id=$(basename "${rel%.*}")
    if ! "$w3dc" pack "$src" -o "$out/$id" --summary-json >"$out/$id.sum" 2>"$out/$id.err"; then
        echo "| $id | pack failed: $(grep -v warning "$out/$id.err" | head -n 1) |"
        continue
    fi
    read -r total images < <(python3 "$ref" sizes "$src")
    case $rel in
    *.gltf) gz=$(cd "$(dirname "$src")" && tar cf - $(ls) | gzip -9 | wc -c) ;;
    *) gz=$(gzip -9 -c "$src" | wc -c) ;;
    esac
    tris=$(field "$out/$id.sum" triangles)
    streams=$(($(field "$out/$id.sum" mesh_bytes) + $(field "$out/$id.sum" json_bytes) + $(field "$out/$id.sum" skeleton_bytes) + $(field "$out/$id.sum" animation_bytes)))
    package=$((streams + $(field "$out/$id.sum" texture_bytes)))
    geom=0 drc=0
    for s3d in "$out/$id"/*.s3d; do
        "$w3dc" decode "$s3d" >"$out/$id.dump" || continue
        geom=$((geom + $(python3 "$ref" dump2obj "$out/$id.dump" "$out/$id.obj")))
        if [ "$have_draco" -eq 1 ] &&
            draco_encoder -i "$out/$id.obj" -o "$out/$id.drc" -qp 12 -qn 10 -qt 10 >"$out/$id.draco.log" 2>&1; then
            drc=$((drc + $(wc -c <"$out/$id.drc")))
        fi
    done
    [ "$have_draco" -eq 1 ] || drc=-
    echo "| $id | $tris | $total | $gz | $images | $package | $(ratio "$package" "$total") |" \
         "$(ratio "$package" "$gz") | $streams | $(ratio "$streams" $((total - images))) | $geom | $drc | $(ratio "$geom" "$drc") |"
done
[ "$have_draco" -eq 1 ] || echo "(draco_encoder is missing: apt-get install draco for the Draco column)"
