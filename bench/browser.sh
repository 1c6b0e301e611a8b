#!/usr/bin/env bash
# Time to first frame, cold, in headless Chromium (SwiftShader): the viewer
# on both decode paths against three.js r170 (GLTFLoader + DRACOLoader) on
# the same models, Draco-compressed by Debian's draco_transcoder (-qp 12
# -qt 10 -qn 10) and served by nginx, both on loopback (issue 20's goal:
# the viewer at most 0.7x three.js's time on both paths).  Medians of RUNS
# loads, the three sides alternating within each run.  "client decode" is
# the client's decode time on the client path, "engine" what ran it.  A
# second table gives the CPU time the whole browser spent on each load
# (on 2 cores a first frame is bounded by it; ttff.mjs says how).
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${CHROMIUM:=/usr/bin/chromium}"
: "${RUNS:=3}"
: "${NGINX:=/usr/sbin/nginx}"
export CHROMIUM RUNS
for need in "$W3DC_BIN/w3dc-server" "$W3DC_BIN/w3dc" "$CHROMIUM"; do
    [ -x "$need" ] || { echo "browser bench: skipped (no $need)"; exit 0; }
done
modules=$root/tests/browser/node_modules
[ -d "$modules/playwright-core" ] || { echo "browser bench: skipped (no playwright-core: make deps)"; exit 0; }
[ -d "$W3DC_SHARED/content" ] || { echo "browser bench: skipped (no $W3DC_SHARED/content)"; exit 0; }
. "$root/tests/lib.sh"

work=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-bench-browser.XXXXXX")
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; rm -rf "$work"' EXIT
objects=
three=1
[ -f "$modules/three/build/three.module.js" ] || { three=; echo "browser bench: no three.js column (no $modules/three: make deps)"; }
command -v draco_transcoder >/dev/null && [ -x "$NGINX" ] || { three=; echo "browser bench: no three.js column (needs draco_transcoder and nginx)"; }
mkdir -p "$work/glb"
for spec in Fox:Fox/glTF/Fox.gltf CesiumMan:CesiumMan/glTF/CesiumMan.gltf \
            CesiumMan_subdiv3:derived/CesiumMan_subdiv3.glb FlightHelmet:static/FlightHelmet/FlightHelmet.gltf; do
    id=${spec%%:*} src=$W3DC_SHARED/content/${spec#*:}
    if ! "$W3DC_BIN/w3dc" pack "$src" -o "$work/content/$id" --name "$id" >"$work/pack-$id.log" 2>&1; then
        echo "browser bench: cannot pack $id: $(tail -n 1 "$work/pack-$id.log")"
        continue
    fi
    objects="$objects $id"
    if [ -n "$three" ] && ! draco_transcoder -i "$src" -o "$work/glb/$id.glb" -qp 12 -qt 10 -qn 10 >"$work/draco-$id.log" 2>&1; then
        echo "browser bench: draco_transcoder failed on $id: $(tail -n 1 "$work/draco-$id.log")"
        three=
    fi
done
[ -n "$objects" ] || exit 1

port=$(t_free_port)
(cd "$root" && exec "$W3DC_BIN/w3dc-server" --listen "127.0.0.1:$port" --content "$work/content" \
    --cache "$work/cache" --log-level warn) >"$work/server.log" 2>&1 &
pids+=($!)
three_url=
if [ -n "$three" ]; then
    tport=$(t_free_port)
    mkdir -p "$work/nginx/logs" "$work/nginx/temp"
    cat >"$work/nginx/nginx.conf" <<CONF
daemon off;
worker_processes 1;
user root;
pid $work/nginx/nginx.pid;
error_log $work/nginx/logs/error.log;
events { worker_connections 256; }
http {
    include /etc/nginx/mime.types;
    types { application/wasm wasm; }
    access_log off;
    sendfile on;
    client_body_temp_path $work/nginx/temp;
    proxy_temp_path $work/nginx/temp;
    fastcgi_temp_path $work/nginx/temp;
    uwsgi_temp_path $work/nginx/temp;
    scgi_temp_path $work/nginx/temp;
    server {
        listen 127.0.0.1:$tport;
        root $root/bench/three;
        location /three/ { alias $modules/three/; }
        location /glb/ { alias $work/glb/; }
    }
}
CONF
    "$NGINX" -p "$work/nginx" -c "$work/nginx/nginx.conf" 2>"$work/nginx/stderr" &
    pids+=($!)
    three_url=http://127.0.0.1:$tport
fi
for _ in $(seq 1 100); do
    curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 &&
        { [ -z "$three_url" ] || curl -fsS "$three_url/" >/dev/null 2>&1; } && break
    sleep 0.1
done
echo "== browser: time to first frame, cold (headless Chromium, SwiftShader, $(nproc) cores, median of $RUNS)"
W3DC_URL="http://127.0.0.1:$port" THREE_URL=$three_url W3DC_OBJECTS=$objects node "$root/tests/browser/ttff.mjs"
