#!/usr/bin/env bash
# BBA codec and pose evaluation (issue 4).
#   1. Pose rate: frames per second of pose evaluation (sample between two
#      output frames + local, global and skinning matrices) for skeletons of
#      19 and 64 bones, and of stream decoding (BBA frames into a clip).
#   2. Bit rate of CesiumMan's clip (2 s, 19 bones) sampled at 30 and 25 fps,
#      coding mode 1 at several error targets and mode 0 for comparison, and
#      key-frame reduction (keyFrameIndex) at 30 and 60 fps.
#      Published range for MPEG-4 BBA: 5-40 kbit/s at 25 fps (BBA.md §2.10).
#   3. decodeAll in node, bba.js against the C decoder in WebAssembly
#      (wasm.js), on CesiumMan's clip and the largest clip of the packed
#      characters: loading (import; for wasm, instantiation), the first
#      decode of a fresh process after it, and warm, median of ROUNDS alternating rounds (bench/bba_decode.mjs).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
lib=$W3DC_BIN/../lib/libw3dc.a
out=$root/build/bench
mkdir -p "$out"
if [ ! -f "$lib" ]; then
    echo "bba bench: $lib missing (run make first)"
    exit 1
fi
cc -std=c11 -O2 -Wall -Wextra -D_GNU_SOURCE -I"$root/decoders" "$here/bba_bench.c" "$lib" -lm \
    -o "$out/bba_bench" || exit 1
field() { sed -E "s/.*[ ^]$1=([^ ]*).*/\1/" <<<" $2"; }

echo "bba bench 1: pose evaluation, 300 frames at 30 fps, best of 15 runs (a shared machine: expect noise)"
printf '%6s %8s %10s %16s %14s\n' bones bytes kbit/s decode_frames/s pose_frames/s
for nb in 19 64; do
    r=$("$out/bba_bench" speed "$nb" 300 15) || { echo "bba_bench speed failed"; exit 1; }
    printf '%6s %8s %10s %16s %14s\n' "$nb" "$(field bytes "$r")" "$(field kbit_per_s "$r")" \
        "$(field decode_fps "$r")" "$(field pose_fps "$r")"
done

echo
if [ ! -f "$root/www/wasm/decoders.js" ] || ! command -v node >/dev/null || [ ! -d "$W3DC_SHARED/content" ]; then
    echo "bba bench 3: skipped (needs node, ../shared/content and the WebAssembly decoders: make deps, make)"
else
    : "${ROUNDS:=5}"
    echo "bba bench 3: decodeAll in node, bba.js vs WebAssembly; ms, median of $ROUNDS alternating rounds"
    printf '%-22s %7s %6s %-10s %9s %9s %8s\n' clip bytes frames measure bba.js wasm js/wasm
    for m in CesiumMan/glTF-Binary/CesiumMan.glb Fox/glTF-Binary/Fox.glb RobotExpressive/RobotExpressive.glb \
             Quaternius_Robot/robot.glb; do
        "$W3DC_BIN/w3dc" pack "$W3DC_SHARED/content/$m" -o "$out/bba-pack/$(basename "$m" .glb)" >/dev/null 2>&1 ||
            { echo "bba bench 3: w3dc pack $m failed"; exit 1; }
    done
    cesium=$(ls "$out"/bba-pack/CesiumMan/*.bba | head -n 1)
    largest=$(find "$out/bba-pack" -name '*.bba' -printf '%s %p\n' | sort -n | tail -n 1 | cut -d' ' -f2)
    median() { printf '%s\n' "$@" | sort -g | sed -n "$((($# + 1) / 2))p"; }
    for clip in "$cesium" "$largest"; do
        declare -A v=()
        for ((i = 0; i < ROUNDS; i++)); do
            for k in js wasm; do
                r=$(node "$here/bba_decode.mjs" "$k" "$clip" 15) || { echo "bba bench 3: node $k failed"; exit 1; }
                for f in load first first_cpu warm; do v[$k.$f]="${v[$k.$f]:-} $(field "$f" "$r")"; done
                frames=$(field frames "$r")
            done
        done
        for f in load first first_cpu warm; do
            js=$(median ${v[js.$f]}) wasm=$(median ${v[wasm.$f]})
            printf '%-22s %7s %6s %-10s %9.3f %9.3f %7.2fx\n' "$(basename "$clip")" "$(stat -c %s "$clip")" "$frames" \
                "$f" "$js" "$wasm" "$(echo "$js $wasm" | awk '{ print $1 / $2 }')"
        done
        unset v
    done
fi

gltf=$W3DC_SHARED/content/CesiumMan/glTF/CesiumMan.gltf
if [ ! -r "$gltf" ] || ! command -v python3 >/dev/null; then
    echo "bba bench 2: skipped (python3 or ../shared/content/CesiumMan missing)"
    exit 0
fi
echo
echo "bba bench 2: CesiumMan clip, 19 bones; max_error = T (m), R (rad per Euler angle), S"
printf '%4s %4s %5s %4s %22s %11s %8s %7s %9s  %s\n' fps mode intra gap max_error "bits T/R/S" keys/all bytes kbit/s errors
configs_30_25='0 30 0 1e-4 1e-3 1e-4
0 30 0 1e-9 1e-9 1e-9
1 30 0 1e-4 1e-3 1e-4
1 30 0 1e-3 5e-3 1e-3
1 30 0 1e-5 1e-4 1e-5
1 0 0 1e-4 1e-3 1e-4
1 30 8 1e-4 1e-3 1e-4'
# at 60 fps the samples between the clip's 24 fps keys lie on its linear
# segments: what key-frame reduction is for
configs_60='1 30 0 1e-4 1e-3 1e-4
1 30 8 1e-4 1e-3 1e-4'
for fps in 30 25 60; do
    python3 "$here/bba_samples.py" "$gltf" "$fps" >"$out/cesium_$fps.txt" || exit 1
    configs=$configs_30_25
    [ $fps = 60 ] && configs=$configs_60
    while read -r mode intra gap et er es; do
        r=$("$out/bba_bench" rate "$out/cesium_$fps.txt" "$mode" "$intra" "$et" "$er" "$es" "$gap") ||
            { echo "bba_bench rate failed"; exit 1; }
        bits="-"
        [ "$mode" = 1 ] && bits="$(field bits_t "$r")/$(field bits_r "$r")/$(field bits_s "$r")"
        keys=$(($(field i_frames "$r") + $(field p_frames "$r")))
        all=$((keys + $(field interpolated "$r")))
        printf '%4s %4s %5s %4s %22s %11s %8s %7s %9s  %s\n' "$fps" "$mode" "$intra" "$gap" "$et $er $es" \
            "$bits" "$keys/$all" "$(field bytes "$r")" "$(field kbit_per_s "$r")" \
            "$(field err_t "$r") $(field err_r "$r") $(field err_s "$r")"
    done <<<"$configs"
done
echo "(published BBA range: 5-40 kbit/s at 25 fps; intra = frames between I-frames, 0 = only the first;"
echo " gap = max_interpolated, frames a key may leave to the decoder's interpolation; errors: largest"
echo " decoded-minus-sample difference, R per Euler angle at keys and rotation angle in between)"
