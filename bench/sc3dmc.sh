#!/usr/bin/env bash
# SC3DMC codec against Draco (Debian libdraco-dev, through its library) on the
# Stanford bunny (69k triangles) and dragon (871k) at 12 and 14 position bits:
# median encode and decode time, decoded triangles per second, bytes and bits
# per vertex, peak decode memory; ratios at the end of each line.
# Targets (issue 3): decode throughput >= 1.5x Draco's; decode memory <= output
# arrays (positions + triangles) + 25%.
# SC3DMC_BENCH_INSTR=1 also counts the instructions of one decode of each
# codec under callgrind (minutes, but immune to the load of a shared machine).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
lib=$W3DC_BIN/../lib/libw3dc.a
out=$root/build/bench
mkdir -p "$out"

if [ ! -d "$W3DC_SHARED/content/static" ]; then
    echo "sc3dmc bench: skipped, ../shared is absent (set W3DC_SHARED)"
    exit 0
fi
if [ ! -f "$lib" ]; then
    echo "sc3dmc bench: $lib missing (run make first)"
    exit 1
fi
cc -std=c11 -O2 -Wall -Wextra -D_GNU_SOURCE -I"$root/decoders" "$here/sc3dmc_bench.c" "$lib" -lz -lm -o "$out/sc3dmc_bench" || exit 1
have_draco=1
if ! c++ -std=c++17 -O2 "$here/draco_bench.cc" -ldraco -o "$out/draco_bench" 2>"$out/draco_build.log"; then
    have_draco=0
    echo "sc3dmc bench: Draco side not built (libdraco-dev missing?), see $out/draco_build.log"
fi

field() { sed -E "s/.*[ ^]$1=([^ ]*).*/\1/" <<<" $2"; }
# instructions FUNCTION PROGRAM ARGS...: instructions executed inside FUNCTION.
instructions() {
    local fn=$1
    shift
    valgrind --tool=callgrind --callgrind-out-file=/dev/null --collect-atstart=no \
        --toggle-collect="$fn" "$@" 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
# verdict VALUE OP TARGET (OP is >= or <=): whether the target is met.
verdict() { [ "$(echo "$1 $2 $3" | bc -l)" = 1 ] && echo met || echo MISSED; }
# round_times LINE...: each round's decode_ms, and a warning when the slowest
# is over 5 % above the fastest (the host was busy: see below).
round_times() {
    for l in "$@"; do field decode_ms "$l"; done | awk '
        { times = times $1 " "; if (NR == 1 || $1 < lo) lo = $1; if ($1 > hi) hi = $1 }
        END { printf "%s", times; if (hi > 1.05 * lo) printf "(rounds differ by %.0f %%: a busy host)", 100 * (hi / lo - 1) }'
}
# median_round LINE...: of one codec's rounds, the one with the median decode_ms.
median_round() {
    local n=$#
    printf '%s\n' "$@" | while read -r l; do echo "$(field decode_ms "$l") $l"; done |
        sort -n | sed -n "$(((n + 1) / 2))p" | cut -d' ' -f2-
}

# Both codecs run on the same CPU (the last this shell may use), in
# alternating rounds: on a virtual machine, CPUs differ in speed by a few
# per cent, which would otherwise land in the ratio.  A busy host (another
# guest on the same core) slows the w3dc decoder more than Draco's: it runs
# about 10 % more instructions than Draco (SC3DMC_BENCH_INSTR=1) and gains
# its speed from doing more of them at once, which a shared core allows
# less.  Seen here: bunny 14 bits at 5.2 against 6.8 ms in a busy spell,
# 3.2 against 4.9 ms when quiet.  The rounds' times are printed; a spell
# that starts or ends within a run makes them differ.
rounds=${BENCH_ROUNDS:-3}
pin=()
if command -v taskset >/dev/null; then
    bench_cpu=$(taskset -cp $$ | sed 's/.*: //' | tr ',' '\n' |
        awk -F- '{ for (i = $1; i <= ($2 == "" ? $1 : $2); i++) print i }' | tail -1)
    pin=(taskset -c "$bench_cpu")
    echo "both codecs on CPU $bench_cpu, $rounds alternating rounds; each figure from the median round"
else
    echo "taskset missing: the codecs run on any CPU, $rounds alternating rounds"
fi

echo "SC3DMC (w3dc) vs Draco: median per encode/decode of thread CPU time (cpu_ms; steady on a"
echo "shared machine) and of wall time (wall_ms; includes waiting for the CPU and page faults);"
echo "Mtri/s from CPU time; peak = decode memory high-water mark, arrays = decoded positions + triangles"
printf '%-8s %4s %9s %7s %9s %11s %11s %8s %9s %9s  %s\n' model bits bytes bpv enc_ms dec_cpu_ms dec_wall_ms Mtri/s peak_MB arrays_MB codec
for model in bunny dragon; do
    case $model in
    bunny) ply=$W3DC_SHARED/content/static/stanford_bunny/bun_zipper.ply runs=15 ;;
    dragon) ply=$W3DC_SHARED/content/static/stanford_dragon/dragon_vrip.ply.gz runs=5 ;;
    esac
    for bits in 12 14; do
        ours_rounds=() draco_rounds=()
        for _ in $(seq "$rounds"); do
            ours=$("${pin[@]}" "$out/sc3dmc_bench" "$ply" "$bits" "$runs" "$out/$model.raw") ||
                { echo "sc3dmc_bench failed"; exit 1; }
            ours_rounds+=("$ours")
            if [ $have_draco = 1 ] && draco=$("${pin[@]}" "$out/draco_bench" "$out/$model.raw" "$bits" "$runs"); then
                draco_rounds+=("$draco")
            fi
        done
        ours=$(median_round "${ours_rounds[@]}")
        printf '%-8s %4s %9s %7s %9s %11s %11s %8s %9.2f %9.2f  %s\n' "$model" "$bits" \
            "$(field bytes "$ours")" "$(field bpv "$ours")" "$(field encode_ms "$ours")" \
            "$(field decode_ms "$ours")" "$(field decode_wall_ms "$ours")" "$(field mtri_per_s "$ours")" \
            "$(echo "$(field peak_bytes "$ours") / 1048576" | bc -l)" \
            "$(echo "$(field arrays_bytes "$ours") / 1048576" | bc -l)" "sc3dmc (w3dc)"
        mem=$(echo "$(field peak_bytes "$ours") / $(field arrays_bytes "$ours")" | bc -l)
        if [ ${#draco_rounds[@]} = "$rounds" ]; then
            draco=$(median_round "${draco_rounds[@]}")
            printf '%-8s %4s %9s %7s %9s %11s %11s %8s %9.2f %9s  %s\n' "$model" "$bits" \
                "$(field bytes "$draco")" "$(field bpv "$draco")" "$(field encode_ms "$draco")" \
                "$(field decode_ms "$draco")" "$(field decode_wall_ms "$draco")" "$(field mtri_per_s "$draco")" \
                "$(echo "$(field peak_bytes "$draco") / 1048576" | bc -l)" "" "draco (cl 7)"
            cpu=$(echo "$(field decode_ms "$draco") / $(field decode_ms "$ours")" | bc -l)
            wall=$(echo "$(field decode_wall_ms "$draco") / $(field decode_wall_ms "$ours")" | bc -l)
            printf '%-8s %4s   decode cpu_ms of the rounds: sc3dmc %s; draco %s\n' "$model" "$bits" \
                "$(round_times "${ours_rounds[@]}")" "$(round_times "${draco_rounds[@]}")"
            printf '%-8s %4s   decode speed sc3dmc/draco: %.2fx CPU (%s), %.2fx wall (%s), target >= 1.5; size %.2fx\n' \
                "$model" "$bits" "$cpu" "$(verdict "$cpu" ">=" 1.5)" "$wall" "$(verdict "$wall" ">=" 1.5)" \
                "$(echo "$(field bytes "$ours") / $(field bytes "$draco")" | bc -l)"
        else
            echo "draco_bench failed or not built: no speed ratio"
        fi
        if [ "${SC3DMC_BENCH_INSTR:-0}" = 1 ]; then
            ci=$(instructions w3dc_sc3dmc_decode "$out/sc3dmc_bench" "$ply" "$bits" 1)
            di=$(instructions '*DecodeMeshFromBuffer*' "$out/draco_bench" "$out/$model.raw" "$bits" 1)
            if [ -n "$ci" ] && [ -n "$di" ]; then
                r=$(echo "$di / $ci" | bc -l)
                printf '%-8s %4s   decode instructions: sc3dmc %s, draco %s, draco/sc3dmc %.2fx (%s), target >= 1.5\n' \
                    "$model" "$bits" "$ci" "$di" "$r" "$(verdict "$r" ">=" 1.5)"
            else
                echo "instruction count failed (valgrind missing?)"
            fi
        fi
        printf '%-8s %4s   decode memory: %.2fx the output arrays (%s), target <= 1.25\n' \
            "$model" "$bits" "$mem" "$(verdict "$mem" "<=" 1.25)"
    done
done
rm -f "$out"/*.raw
