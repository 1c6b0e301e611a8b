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

echo "== render: poster time, median of $runs renders (ms; 3x3 supersampling to 512, 2x2 above)"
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

printf '%-12s %10s %10s %10s %10s\n' model triangles 256px 512px 1024px
row() {
    local name=$1 json=$2 tris=$3 cells=""
    shift 3
    for side in 256 512 1024; do
        local line
        line=$("$w3dc" render "$json" -o "$tmp/out.png" --size ${side}x$side --repeat "$runs" "$@" 2>&1 |
               grep -o 'median [0-9.]* ms' | grep -o '[0-9.]*')
        cells="$cells $(printf '%10s' "${line:-fail}")"
    done
    printf '%-12s %10s%s\n' "$name" "$tris" "$cells"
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
