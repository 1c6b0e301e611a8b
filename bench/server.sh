#!/usr/bin/env bash
# w3dc-server against nginx, side by side in one run, on the loopback:
# a raw .s3d (sendfile) and a decoded buffer (from w3dc's memory cache; for
# nginx the same bytes as a static file), with 1, 64 and 512 keep-alive
# connections.  Both servers get one worker (w3dc is one event loop).
# Prints requests/s and p99 latency, their ratios to nginx, and w3dc's RSS.
#
#   BENCH_SECONDS=5 bench/server.sh      (W3DC_BIN as for the tests)
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
. "$root/tests/lib.sh"
: "${W3DC_BIN:=$root/build/bin}"
SERVER=$W3DC_BIN/w3dc-server
W3DC=$W3DC_BIN/w3dc
NGINX=${NGINX:-/usr/sbin/nginx}
seconds=${BENCH_SECONDS:-5}
for tool in wrk curl "$NGINX" "$SERVER" "$W3DC"; do
    command -v "$tool" >/dev/null || { echo "bench/server.sh: skipped: $tool is missing"; exit 0; }
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-bench.XXXXXX")
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
. "$root/tests/integration/content.sh"

content=$tmp/content
make_mesh_package "$content" grid grid_raw 100   # 10201 vertices, 20000 triangles
wport=$(t_free_port) nport=$(t_free_port)
echo '{"access_log": "", "log_level": "warn"}' >"$tmp/w3dc.json"
"$SERVER" --config "$tmp/w3dc.json" --content "$content" --listen "127.0.0.1:$wport" &
wpid=$!
pids+=($wpid)
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$wport/healthz" >/dev/null && break; sleep 0.1; done
rss() { awk '/^VmRSS/{print $2 " kB"}' "/proc/$1/status"; }
rss_start=$(rss $wpid)

# nginx serves the same raw file, and the decoded bytes as a static file.
mkdir -p "$tmp/www/objects/grid" "$tmp/nginx/logs" "$tmp/nginx/temp"
cp "$content/grid/grid.s3d" "$tmp/www/objects/grid/grid.s3d"
curl -sf -o "$tmp/www/objects/grid/grid.w3dv" "http://127.0.0.1:$wport/objects/grid/grid.s3d?repr=decoded"
user=""
[ "$(id -u)" -eq 0 ] && user="user root;"
cat >"$tmp/nginx/nginx.conf" <<EOF
$user
daemon off;
worker_processes 1;
pid $tmp/nginx/nginx.pid;
error_log $tmp/nginx/logs/error.log warn;
events { worker_connections 4096; }
http {
    access_log off;
    sendfile on;
    tcp_nopush on;
    keepalive_requests 1000000;
    client_body_temp_path $tmp/nginx/temp/body;
    proxy_temp_path $tmp/nginx/temp/proxy;
    fastcgi_temp_path $tmp/nginx/temp/fastcgi;
    uwsgi_temp_path $tmp/nginx/temp/uwsgi;
    scgi_temp_path $tmp/nginx/temp/scgi;
    server {
        listen 127.0.0.1:$nport;
        root $tmp/www;
        etag on;
    }
}
EOF
"$NGINX" -p "$tmp/nginx" -c "$tmp/nginx/nginx.conf" -e "$tmp/nginx/logs/error.log" &
pids+=($!)
for _ in $(seq 100); do curl -sf -o /dev/null "http://127.0.0.1:$nport/objects/grid/grid.s3d" && break; sleep 0.1; done

# wrk URL CONNECTIONS -> "requests/s p99-ms"
run() {
    local threads=2
    [ "$2" -lt 2 ] && threads=1
    wrk -t "$threads" -c "$2" -d "${seconds}s" --latency "$1" 2>/dev/null | awk '
        /Requests\/sec:/ { rps = $2 }
        $1 == "99%" { v = $2; u = v; sub(/[0-9.]+/, "", u); sub(/[a-z]+$/, "", v)
                      ms = u == "us" ? v / 1000 : u == "s" ? v * 1000 : v }
        END { printf "%.0f %.3f\n", rps, ms }'
}

echo "w3dc-server vs nginx $("$NGINX" -v 2>&1 | sed 's|.*/||'), loopback, ${seconds}s per run, $(nproc) cores"
echo "grid.s3d $(wc -c <"$content/grid/grid.s3d") bytes raw, $(wc -c <"$tmp/www/objects/grid/grid.w3dv") bytes decoded"
printf '%-8s %5s | %10s %9s | %10s %9s | %7s %7s\n' what conns "w3dc req/s" "p99 ms" "nginx r/s" "p99 ms" "r/s x" "p99 x"
for what in raw decoded; do
    wurl="http://127.0.0.1:$wport/objects/grid/grid.s3d" nurl="http://127.0.0.1:$nport/objects/grid/grid.s3d"
    [ $what = decoded ] && wurl="$wurl?repr=decoded" nurl="http://127.0.0.1:$nport/objects/grid/grid.w3dv"
    for c in 1 64 512; do
        read -r wr wp < <(run "$wurl" $c)
        read -r nr np < <(run "$nurl" $c)
        printf '%-8s %5d | %10s %9s | %10s %9s | %7s %7s\n' $what $c "$wr" "$wp" "$nr" "$np" \
            "$(awk -v a="$wr" -v b="$nr" 'BEGIN { printf "%.2f", b ? a / b : 0 }')" \
            "$(awk -v a="$wp" -v b="$np" 'BEGIN { printf "%.2f", b ? a / b : 0 }')"
    done
done
echo "w3dc-server RSS: $rss_start at start, $(rss $wpid) after the runs"
echo "targets: req/s ratio >= 0.90, p99 ratio <= 1.50"
