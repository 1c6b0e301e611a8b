#!/usr/bin/env bash
# JavaScript SC3DMC decoder speed (www/js/decoders/sc3dmc.js) in node:
#
# 1. Against the Open3DGC reference decoder o3dgc.js (issue 20: the JS
#    decoder, the fallback where WebAssembly is not available, must be
#    >= 1.5x its speed, warm and cold) on the Stanford bunny (69k
#    triangles) and dragon (203k and 871k) at 12 position bits, encoded
#    here with the reference parameters (bench/sc3dmc_bench).  o3dgc.js is
#    not ours and not on npm, so it is not in the tree: get js/o3dgc.js of
#    a clone of github.com/rbsheth/Open3DGC (a mirror of the Open3DGC
#    code, MIT licence) and set O3DGC_JS=/path/to/o3dgc.js; without it
#    that column is skipped.
#    Each round is a fresh process per decoder (bench/js_decode.mjs), the
#    two alternating, BENCH_ROUNDS rounds; a figure is the median of the
#    rounds.  "cold" is the first decode of the process (nothing compiled
#    yet: what a page that decodes one mesh pays), "warm" the median of
#    RUNS decodes after WARM more.  Both in wall time and in the process's
#    CPU time: on a shared machine the wall time includes waiting for a
#    CPU, the CPU time does not (it counts the compiler's and garbage
#    collector's threads, which a cold decode keeps busy).
# 2. Against the C decoder (`w3dc decode FILE --time N`), on the
#    bunny-sized and larger reference streams.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${RUNS:=15}"
: "${WARM:=5}"
: "${BENCH_ROUNDS:=3}"
out=$root/build/bench
command -v node >/dev/null || { echo "js bench: skipped (no node)"; exit 0; }
[ -d "$W3DC_SHARED/vectors" ] || { echo "js bench: skipped (no $W3DC_SHARED/vectors)"; exit 0; }

field() { sed -E "s/.*[ ^]$1=([^ ]*).*/\1/" <<<" $2"; }
# median_of NAME LINE...: the median of field NAME over the lines.
median_of() {
    local name=$1
    shift
    for l in "$@"; do field "$name" "$l"; done | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
verdict() { awk -v r="$1" 'BEGIN { print (r >= 1.5 ? "met" : "MISSED") }'; }

echo "js bench: node $(node --version)"
echo
echo "1. sc3dmc.js vs o3dgc.js, 12 bits: median of $BENCH_ROUNDS alternating rounds; warm = median of $RUNS decodes after $WARM"
lib=$W3DC_BIN/../lib/libw3dc.a
static=$W3DC_SHARED/content/static
if [ -z "${O3DGC_JS:-}" ] || [ ! -f "${O3DGC_JS:-}" ]; then
    echo "o3dgc.js column skipped: set O3DGC_JS to the Open3DGC reference decoder (see the comment of bench/js.sh)"
fi
if [ ! -f "$lib" ] || [ ! -d "$static" ]; then
    echo "skipped: needs $lib (make) and $static"
else
    mkdir -p "$out"
    cc -std=c11 -O2 -Wall -Wextra -D_GNU_SOURCE -I"$root/decoders" "$here/sc3dmc_bench.c" "$lib" -lz -lm \
        -o "$out/sc3dmc_bench" || exit 1
    printf '%-9s %8s %9s | %9s %9s %9s %9s | %9s %9s %9s %9s | %s\n' mesh tris bytes \
        warm_ms cold_ms warm_cpu cold_cpu o3_warm o3_cold o3_wcpu o3_ccpu "o3dgc/sc3dmc.js (target >= 1.5)"
    for m in bunny:stanford_bunny/bun_zipper.ply dragon203k:stanford_dragon/dragon_vrip_res2.ply.gz \
             dragon871k:stanford_dragon/dragon_vrip.ply.gz; do
        name=${m%%:*} s3d=$out/${m%%:*}_12.s3d
        "$out/sc3dmc_bench" "$static/${m#*:}" 12 1 /dev/null "$s3d" >/dev/null || { echo "$name: encode failed"; continue; }
        ours=() theirs=()
        for _ in $(seq "$BENCH_ROUNDS"); do
            ours+=("$(node "$here/js_decode.mjs" w3dc "$s3d" "$RUNS" "$WARM")") || { echo "$name: decode failed"; continue 2; }
            [ -n "${O3DGC_JS:-}" ] && [ -f "$O3DGC_JS" ] &&
                theirs+=("$(node "$here/js_decode.mjs" o3dgc "$s3d" "$RUNS" "$WARM")")
        done
        w=$(median_of median "${ours[@]}") c=$(median_of first "${ours[@]}")
        wc=$(median_of median_cpu "${ours[@]}") cc=$(median_of first_cpu "${ours[@]}")
        if [ ${#theirs[@]} = "$BENCH_ROUNDS" ]; then
            ow=$(median_of median "${theirs[@]}") oc=$(median_of first "${theirs[@]}")
            owc=$(median_of median_cpu "${theirs[@]}") occ=$(median_of first_cpu "${theirs[@]}")
            r1=$(ratio "$ow" "$w") r2=$(ratio "$oc" "$c") r3=$(ratio "$owc" "$wc") r4=$(ratio "$occ" "$cc")
            verdicts="warm ${r1}x cold ${r2}x, CPU warm ${r3}x ($(verdict "$r3")) cold ${r4}x ($(verdict "$r4"))"
        else
            ow=- oc=- owc=- occ=- verdicts="-"
        fi
        printf '%-9s %8s %9s | %9s %9s %9s %9s | %9s %9s %9s %9s | %s\n' "$name" "$(field triangles "${ours[0]}")" \
            "$(wc -c <"$s3d")" "$w" "$c" "$wc" "$cc" "$ow" "$oc" "$owc" "$occ" "$verdicts"
    done
fi

echo
echo "2. sc3dmc.js vs the C decoder: median of $RUNS runs after $WARM warm-up runs"
c_ok=0
"$W3DC_BIN/w3dc" decode x.s3d --help 2>/dev/null | grep -q -- '--time' && c_ok=1
cases="sc3dmc/b4_bunny_sub2 sc3dmc/b3_torus_64k sc3dmc-real/bz1_bunzipper_q12
sc3dmc-real/fh1_flighthelmet_submesh_float1 sc3dmc-real/wz1_wizard_skin9 sc3dmc-real/cm1_cesiumman_skin8
sc3dmc-real/cm3_cesiumman_skin8_ascii"
printf '%-34s %8s %8s %9s %9s %9s %8s %9s\n' case vertices tris bytes first_ms js_ms c_ms js/c
for c in $cases; do
    f=$W3DC_SHARED/vectors/$c/$(basename "$c").s3d
    [ -f "$f" ] || { echo "$c: missing"; continue; }
    js=$(node "$here/js_decode.mjs" w3dc "$f" "$RUNS" "$WARM") || { echo "$c: JS decode failed"; continue; }
    ms=$(field median "$js")
    cms=- ratio=-
    if [ "$c_ok" = 1 ]; then
        cms=$("$W3DC_BIN/w3dc" decode "$f" --time "$RUNS" | awk '/^decode_ms_median/ {print $2}' | tail -n 1)
        [ -n "$cms" ] && ratio=$(ratio "$ms" "$cms")
    fi
    printf '%-34s %8s %8s %9s %9s %9s %8s %9s\n' "$(basename "$c")" "$(field vertices "$js")" \
        "$(field triangles "$js")" "$(wc -c <"$f")" "$(field first "$js")" "$ms" "${cms:--}" "$ratio"
done
[ "$c_ok" = 1 ] || echo "(no C column: $W3DC_BIN/w3dc has no 'decode FILE.s3d --time N')"
