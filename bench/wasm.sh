#!/usr/bin/env bash
# SC3DMC decode in WebAssembly (www/js/decoders/wasm.js, the C decoders
# built by make) against Draco's WebAssembly decoder (npm draco3d, installed
# into bench/wasm/ on first run), in node and in headless Chromium, on the
# same meshes at 12 position bits: the Stanford dragon (871k and 203k
# triangles), CesiumMan (4.7k) and the Stanford bunny (69k).  Both decode
# into JS typed arrays (positions and indices copied out).  Warm: median
# decode after warm-up; cold: the first decode with the module's loading,
# compilation and instantiation, in a fresh process or page (median of
# COLD_RUNS; in node also in CPU time).  Target (issue 20): w3dc >= 1.5x
# Draco, warm and cold.
#
# The meshes: positions and triangles only, as bench/sc3dmc.sh prepares
# them: our stream from sc3dmc_bench (its encoder at 12 bits), Draco's
# from Debian's draco_encoder -qp 12 (compression level 7) on the same PLY;
# CesiumMan's PLY from its `w3dc pack` mesh.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${RUNS:=15}"
: "${COLD_RUNS:=5}"
out=$root/build/bench/wasm
lib=$W3DC_BIN/../lib/libw3dc.a
mkdir -p "$out"

skip() { echo "wasm bench: skipped, $*"; exit 0; }
[ -d "$W3DC_SHARED/content/static" ] || skip "../shared is absent (set W3DC_SHARED)"
[ -f "$root/www/wasm/decoders.js" ] || skip "the WebAssembly decoders are not built (make deps, then make)"
command -v node >/dev/null || skip "no node"
command -v draco_encoder >/dev/null || skip "no draco_encoder (Debian's draco; make deps)"
[ -f "$lib" ] || { echo "wasm bench: $lib missing (run make first)"; exit 1; }
if [ ! -d "$here/wasm/node_modules/draco3d" ]; then
    echo "wasm bench: installing draco3d (npm ci in bench/wasm)"
    (cd "$here/wasm" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) || { echo "wasm bench: npm ci failed"; exit 1; }
fi
cc -std=c11 -O2 -Wall -Wextra -D_GNU_SOURCE -I"$root/decoders" "$here/sc3dmc_bench.c" "$lib" -lz -lm \
    -o "$out/sc3dmc_bench" || exit 1

# CesiumMan's mesh as an ASCII PLY (positions, triangles).
"$W3DC_BIN/w3dc" pack "$W3DC_SHARED/content/CesiumMan/glTF-Binary/CesiumMan.glb" -o "$out/cesiumman-pkg" \
    >/dev/null || { echo "wasm bench: w3dc pack CesiumMan failed"; exit 1; }
node --input-type=module -e '
    import { readFileSync, readdirSync, writeFileSync } from "node:fs";
    const { decode } = await import(process.argv[1] + "/www/js/decoders/sc3dmc.js");
    const dir = process.argv[2], f = readdirSync(dir).find((x) => x.endsWith(".s3d"));
    const m = decode(new Uint8Array(readFileSync(dir + "/" + f)));
    const L = ["ply", "format ascii 1.0", `element vertex ${m.ncoord}`, "property float x", "property float y",
        "property float z", `element face ${m.ntriangles}`, "property list uchar int vertex_indices", "end_header"];
    for (let v = 0; v < m.ncoord; v++) L.push(`${m.coords[3 * v]} ${m.coords[3 * v + 1]} ${m.coords[3 * v + 2]}`);
    for (let t = 0; t < m.ntriangles; t++) L.push(`3 ${m.triangles[3 * t]} ${m.triangles[3 * t + 1]} ${m.triangles[3 * t + 2]}`);
    writeFileSync(process.argv[3], L.join("\n") + "\n");
' "$root" "$out/cesiumman-pkg" "$out/cesiumman.ply" || exit 1

dragon=$W3DC_SHARED/content/static/stanford_dragon
meshes="dragon871k dragon203k cesiumman bunny"
for m in $meshes; do
    case $m in
    dragon871k) src=$dragon/dragon_vrip.ply.gz ;;
    dragon203k) src=$dragon/dragon_vrip_res2.ply.gz ;;
    cesiumman) src=$out/cesiumman.ply ;;
    bunny) src=$W3DC_SHARED/content/static/stanford_bunny/bun_zipper.ply ;;
    esac
    ply=$out/$m.ply
    case $src in
    *.gz) gzip -dc "$src" >"$ply" ;;
    "$ply") ;;
    *) cp "$src" "$ply" ;;
    esac
    "$out/sc3dmc_bench" "$ply" 12 1 "$out/$m.raw" "$out/$m.s3d" >/dev/null || { echo "wasm bench: encoding $m failed"; exit 1; }
    draco_encoder -i "$ply" -o "$out/$m.drc" -qp 12 -cl 7 >/dev/null || { echo "wasm bench: draco_encoder $m failed"; exit 1; }
    rm -f "$out/$m.raw"
done

json() { node -e 'const r = JSON.parse(process.argv[1]); console.log(eval(process.argv[2]))' "$1" "$2"; }
median() { printf '%s\n' "$@" | sort -g | sed -n "$((($# + 1) / 2))p"; }
ratio() { echo "$1 $2" | awk '{ r = $1 / $2; printf "%.2fx %s", r, (r >= 1.5 ? "met" : "MISSED") }'; }
line() { printf '%-9s %-11s %-8s %10.2f %10.2f   %s\n' "$1" "$2" "$3" "$4" "$5" "$(ratio "$5" "$4")"; }

echo "wasm bench: SC3DMC decode into JS typed arrays, w3dc WebAssembly vs Draco's (draco3d $(json "$(cat "$here/wasm/node_modules/draco3d/package.json")" r.version)); 12 bits"
echo "warm: median of $RUNS decodes after warm-up (node: CPU time, median of 3 alternating rounds; chromium: wall time)"
echo "cold: wall time of the first decode with loading and instantiation, median of $COLD_RUNS fresh processes/pages"
echo "cold_cpu (node): the same processes' CPU time, compiler threads included (less disturbed by a busy machine)"
printf '%-9s %-11s %-8s %10s %10s   %s\n' where mesh mode w3dc_ms draco_ms 'draco/w3dc (target >= 1.5)'
for m in $meshes; do
    r=$(node "$here/wasm/bench.mjs" warm "$out/$m.s3d" "$out/$m.drc" "$RUNS") || { echo "wasm bench: node $m failed"; exit 1; }
    line node "$m" warm "$(json "$r" r.w3dc)" "$(json "$r" r.draco)"
    ours=() theirs=() ours_cpu=() theirs_cpu=()
    for _ in $(seq "$COLD_RUNS"); do
        r=$(node "$here/wasm/bench.mjs" cold w3dc "$out/$m.s3d")
        ours+=("$(json "$r" r.ms)") ours_cpu+=("$(json "$r" r.cpu)")
        r=$(node "$here/wasm/bench.mjs" cold draco "$out/$m.drc")
        theirs+=("$(json "$r" r.ms)") theirs_cpu+=("$(json "$r" r.cpu)")
    done
    line node "$m" cold "$(median "${ours[@]}")" "$(median "${theirs[@]}")"
    line node "$m" cold_cpu "$(median "${ours_cpu[@]}")" "$(median "${theirs_cpu[@]}")"
done
if [ -x "${CHROMIUM:-/usr/bin/chromium}" ] && [ -d "$root/tests/browser/node_modules/playwright-core" ]; then
    r=$(node "$here/wasm/bench.mjs" browser "$out" "$RUNS" "$COLD_RUNS" $meshes) || { echo "wasm bench: chromium failed"; exit 1; }
    for m in $meshes; do
        for mode in warm cold; do
            line chromium "$m" $mode "$(json "$r" "r.$m.w3dc.$mode")" "$(json "$r" "r.$m.draco.$mode")"
        done
    done
else
    echo "wasm bench: chromium part skipped (no chromium or tests/browser/node_modules: make deps)"
fi
rm -f "$out"/*.ply
