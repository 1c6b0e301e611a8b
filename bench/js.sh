#!/usr/bin/env bash
# JavaScript SC3DMC decoder speed (www/js/decoders/sc3dmc.js) in node, on
# the bunny-sized and larger reference streams, against the C decoder
# (`w3dc decode FILE --time N`, which prints decode_ms_median last).
# JS: median of RUNS decodes after WARM warm-up decodes (the JIT has
# compiled the hot loops by then; "first" is the cold first decode, what a
# page that decodes one mesh pays).  A shared machine: expect noise.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${RUNS:=15}"
: "${WARM:=5}"
command -v node >/dev/null || { echo "js bench: skipped (no node)"; exit 0; }
[ -d "$W3DC_SHARED/vectors" ] || { echo "js bench: skipped (no $W3DC_SHARED/vectors)"; exit 0; }
c_ok=0
"$W3DC_BIN/w3dc" decode x.s3d --help 2>/dev/null | grep -q -- '--time' && c_ok=1

cases="sc3dmc/b4_bunny_sub2 sc3dmc/b3_torus_64k sc3dmc-real/bz1_bunzipper_q12
sc3dmc-real/fh1_flighthelmet_submesh_float1 sc3dmc-real/wz1_wizard_skin9 sc3dmc-real/cm1_cesiumman_skin8
sc3dmc-real/cm3_cesiumman_skin8_ascii"

echo "js bench: SC3DMC decode in node $(node --version), median of $RUNS runs after $WARM warm-up runs"
printf '%-34s %8s %8s %9s %9s %9s %8s %9s\n' case vertices tris bytes first_ms js_ms c_ms js/c
for c in $cases; do
    f=$W3DC_SHARED/vectors/$c/$(basename "$c").s3d
    [ -f "$f" ] || { echo "$c: missing"; continue; }
    js=$(node --input-type=module -e '
        import { readFileSync } from "node:fs";
        const { decode } = await import(process.argv[1]);
        const bytes = new Uint8Array(readFileSync(process.argv[2]));
        const runs = Number(process.argv[3]), warm = Number(process.argv[4]);
        let t = performance.now();
        const m = decode(bytes);
        const first = performance.now() - t;
        for (let i = 0; i < warm; i++) decode(bytes);
        const ms = [];
        for (let i = 0; i < runs; i++) { t = performance.now(); decode(bytes); ms.push(performance.now() - t); }
        ms.sort((a, b) => a - b);
        console.log(m.ncoord, m.ntriangles, bytes.length, first.toFixed(2), ms[ms.length >> 1].toFixed(2));
    ' "$root/www/js/decoders/sc3dmc.js" "$f" "$RUNS" "$WARM") || { echo "$c: JS decode failed"; continue; }
    read -r nv nt bytes first ms <<<"$js"
    cms=- ratio=-
    if [ "$c_ok" = 1 ]; then
        cms=$("$W3DC_BIN/w3dc" decode "$f" --time "$RUNS" | awk '/^decode_ms_median/ {print $2}' | tail -n 1)
        [ -n "$cms" ] && ratio=$(awk -v a="$ms" -v b="$cms" 'BEGIN { printf "%.2f", a / b }')
    fi
    printf '%-34s %8s %8s %9s %9s %9s %8s %9s\n' "$(basename "$c")" "$nv" "$nt" "$bytes" "$first" "$ms" "${cms:--}" "$ratio"
done
[ "$c_ok" = 1 ] || echo "(no C column: $W3DC_BIN/w3dc has no 'decode FILE.s3d --time N')"
