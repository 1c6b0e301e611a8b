#!/usr/bin/env bash
# Poster render time (`w3dc render --repeat`): CesiumMan (3k vertices,
# textured, skinned at t = 1) and the Stanford dragon (437k vertices, 871k
# triangles), square posters of 256, 512 and 1024 px, on a warm context
# (the server's case: scene loaded and context made once per worker).
# Prints a table; skips what is missing (../shared, w3dc pack).
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
w3dc=$W3DC_BIN/w3dc
runs=${RENDER_RUNS:-7}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "== render: poster time in ms, wall (CPU of all threads), median of renders 2..$runs"
echo "   (3x3 supersampling up to 512 px, 2x2 above; the first render compiles shaders)"
if ! "$w3dc" render --help >/dev/null 2>&1 || ! "$w3dc" pack --help >/dev/null 2>&1; then
    echo "render bench: skipped ($w3dc lacks render or pack)"
    exit 0
fi
if [ ! -d "$W3DC_SHARED/content" ]; then
    echo "render bench: skipped (../shared is absent)"
    exit 0
fi

# package NAME INPUT: packs INPUT, prints the package path.
package() {
    "$w3dc" pack "$2" -o "$tmp/$1" >"$tmp/$1.log" 2>&1 && ls "$tmp/$1"/*.json | head -n 1
}

printf '%-12s %10s %16s %16s %16s %12s\n' model triangles 256px 512px 1024px first-256px
row() {
    local name=$1 json=$2 tris=$3 cells="" first=""
    shift 3
    for side in 256 512 1024; do
        local line cell
        line=$("$w3dc" render "$json" -o "$tmp/out.png" --size ${side}x$side --repeat "$runs" "$@" 2>&1)
        cell=$(sed -nE 's/.*median ([0-9.]+) ms \(cpu ([0-9.]+) ms\).*/\1 (\2)/p' <<<"$line")
        [ -n "$first" ] || first=$(sed -nE 's/.*first ([0-9.]+) ms.*/\1/p' <<<"$line")
        cells="$cells $(printf '%16s' "${cell:-fail}")"
    done
    printf '%-12s %10s%s %12s\n' "$name" "$tris" "$cells" "${first:-fail}"
}

if man=$(package CesiumMan "$W3DC_SHARED/content/CesiumMan/glTF/CesiumMan.gltf"); then
    row CesiumMan "$man" 4672 --time 1
else
    echo "CesiumMan: pack failed: $(tail -n 1 "$tmp/CesiumMan.log")"
fi
dragon_gz=$W3DC_SHARED/content/static/stanford_dragon/dragon_vrip.ply.gz
if [ -f "$dragon_gz" ] && gzip -dc "$dragon_gz" >"$tmp/dragon.ply" &&
   dragon=$(package dragon "$tmp/dragon.ply"); then
    row dragon "$dragon" 871414
else
    echo "dragon: skipped (missing or pack failed: $(tail -n 1 "$tmp/dragon.log" 2>/dev/null))"
fi
