#!/usr/bin/env bash
# Time to first frame of the viewer in headless Chromium (SwiftShader), for
# CesiumMan and the largest demo model (CesiumMan subdivided to 299k
# triangles), in both decode paths, cold cache, median of RUNS loads.
# "decode ms" is the client Worker's decode time on the client path; on the
# server path it is what the server reports in Server-Timing (0 if none).
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${CHROMIUM:=/usr/bin/chromium}"
: "${RUNS:=3}"
export CHROMIUM RUNS
for need in "$W3DC_BIN/w3dc-server" "$W3DC_BIN/w3dc" "$CHROMIUM"; do
    [ -x "$need" ] || { echo "browser bench: skipped (no $need)"; exit 0; }
done
[ -d "$root/tests/browser/node_modules/playwright-core" ] || { echo "browser bench: skipped (no playwright-core)"; exit 0; }
[ -d "$W3DC_SHARED/content" ] || { echo "browser bench: skipped (no $W3DC_SHARED/content)"; exit 0; }

work=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-bench-browser.XXXXXX")
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
objects=
for spec in CesiumMan:CesiumMan/glTF/CesiumMan.gltf CesiumMan_subdiv3:derived/CesiumMan_subdiv3.glb; do
    id=${spec%%:*} src=$W3DC_SHARED/content/${spec#*:}
    if "$W3DC_BIN/w3dc" pack "$src" -o "$work/content/$id" --name "$id" >"$work/pack-$id.log" 2>&1; then
        objects="$objects $id"
    else
        echo "browser bench: cannot pack $id: $(tail -n 1 "$work/pack-$id.log")"
    fi
done
[ -n "$objects" ] || exit 1
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
(cd "$root" && exec "$W3DC_BIN/w3dc-server" --listen "127.0.0.1:$port" --content "$work/content" \
    --cache "$work/cache" --log-level warn) >"$work/server.log" 2>&1 &
pid=$!
for _ in $(seq 1 100); do
    curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done
echo "== browser: time to first frame (headless Chromium, SwiftShader, $(nproc) cores, median of $RUNS cold loads)"
W3DC_URL="http://127.0.0.1:$port" W3DC_OBJECTS=$objects node "$root/tests/browser/ttff.mjs"
