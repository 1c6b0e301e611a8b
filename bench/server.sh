#!/usr/bin/env bash
# w3dc-server against nginx, side by side in one run, on the loopback:
# a raw .s3d (7 KB: w3dc holds files that small with its catalog, nginx
# sendfiles it) and a decoded buffer (from w3dc's memory cache; for
# nginx the same bytes as a static file), with 1, 64 and 512 keep-alive
# connections.  Both servers get one worker (w3dc is one event loop) pinned
# to one CPU, wrk (one thread) to another, so neither steals the other's
# core.  Every configuration runs BENCH_ROUNDS times, w3dc and nginx
# interleaved (their order alternating), since neighbours on a shared
# machine move single runs a lot: the table gives medians, each ratio is
# the median of the rounds' w3dc/nginx ratios, with their spread (min-max).
# Beside requests per second, each server's own CPU time per request
# (from /proc/PID/schedstat, nginx's worker for nginx), which neighbours
# on a busy host move far less than r/s.
# w3dc's RSS is taken after a warm-up (both representations fetched and
# cached) and after each round: flat means no growth across rounds.
#
#   BENCH_SECONDS=3 BENCH_ROUNDS=3 bench/server.sh   (W3DC_BIN as for the tests)
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
. "$root/tests/lib.sh"
: "${W3DC_BIN:=$root/build/bin}"
SERVER=$W3DC_BIN/w3dc-server
W3DC=$W3DC_BIN/w3dc
NGINX=${NGINX:-/usr/sbin/nginx}
seconds=${BENCH_SECONDS:-3}
rounds=${BENCH_ROUNDS:-3}
for tool in wrk curl taskset "$NGINX" "$SERVER" "$W3DC"; do
    command -v "$tool" >/dev/null || { echo "bench/server.sh: skipped: $tool is missing"; exit 0; }
done
# The server under test on one CPU, wrk on another (the last two allowed).
read -r server_cpu client_cpu < <(taskset -cp $$ | sed 's/.*: //' | tr ',' '\n' |
    awk -F- '{ for (i = $1; i <= ($2 == "" ? $1 : $2); i++) print i }' | tail -2 | tr '\n' ' ')
[ -n "${client_cpu:-}" ] || client_cpu=$server_cpu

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
taskset -c "$server_cpu" "$SERVER" --config "$tmp/w3dc.json" --content "$content" \
    --listen "127.0.0.1:$wport" &
wpid=$!
pids+=($wpid)
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$wport/healthz" >/dev/null && break; sleep 0.1; done
# RSS at rest: the server hands memory back on its once-a-second timer.
rss_mb() { sleep 1.5; awk '/^VmRSS/{printf "%.1f", $2 / 1024}' "/proc/$1/status"; }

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
taskset -c "$server_cpu" "$NGINX" -p "$tmp/nginx" -c "$tmp/nginx/nginx.conf" -e "$tmp/nginx/logs/error.log" &
npid=$!
pids+=($npid)
for _ in $(seq 100); do curl -sf -o /dev/null "http://127.0.0.1:$nport/objects/grid/grid.s3d" && break; sleep 0.1; done
nworker=$(pgrep -P "$npid" | head -1)

# Nanoseconds of CPU a process has run (the first field of schedstat).
cpu_ns() { awk '{ print $1 }' "/proc/$1/schedstat"; }

# wrk URL CONNECTIONS PID [SECONDS] -> "requests/s p99-ms cpu-us-per-request"
run() {
    local before after
    before=$(cpu_ns "$3")
    taskset -c "$client_cpu" wrk -t 1 -c "$2" -d "${4:-$seconds}s" --latency "$1" 2>/dev/null >"$tmp/wrk.out"
    after=$(cpu_ns "$3")
    awk -v ns=$((after - before)) '
        /requests in/ { n = $1 }
        /Requests\/sec:/ { rps = $2 }
        $1 == "99%" { v = $2; u = v; sub(/[0-9.]+/, "", u); sub(/[a-z]+$/, "", v)
                      ms = u == "us" ? v / 1000 : u == "s" ? v * 1000 : v }
        END { printf "%.0f %.3f %.2f\n", rps, ms, (n > 0 ? ns / 1000 / n : 0) }' "$tmp/wrk.out"
}
pid_of() { [ "$1" = nginx ] && echo "$nworker" || echo "$wpid"; }
url() {  # url w3dc|nginx raw|decoded
    local port=$wport
    [ "$1" = nginx ] && port=$nport
    case $1/$2 in
        */raw) echo "http://127.0.0.1:$port/objects/grid/grid.s3d" ;;
        w3dc/decoded) echo "http://127.0.0.1:$port/objects/grid/grid.s3d?repr=decoded" ;;
        nginx/decoded) echo "http://127.0.0.1:$port/objects/grid/grid.w3dv" ;;
    esac
}

# Warm-up: both representations, through both servers, once at full load.
for what in raw decoded; do
    for srv in w3dc nginx; do run "$(url $srv $what)" 64 "$(pid_of $srv)" 1 >/dev/null; done
done
rss=("$(rss_mb $wpid)")

# rps/p99/cpu[what.conns.server] = one value per round, space-separated
declare -A rps p99 cpu
for ((r = 0; r < rounds; r++)); do
    order="w3dc nginx"
    [ $((r % 2)) -eq 1 ] && order="nginx w3dc"
    for what in raw decoded; do
        for c in 1 64 512; do
            for srv in $order; do
                read -r a b u < <(run "$(url $srv $what)" $c "$(pid_of $srv)")
                rps[$what.$c.$srv]+="$a " p99[$what.$c.$srv]+="$b " cpu[$what.$c.$srv]+="$u "
            done
        done
    done
    rss+=("$(rss_mb $wpid)")
done

# median LIST..., and "median min max" of the element-wise ratios A/B
median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
ratios() {
    awk -v a="$1" -v b="$2" 'BEGIN { n = split(a, x, " "); split(b, y, " ")
        for (i = 1; i <= n; i++) print (y[i] > 0 ? x[i] / y[i] : 0) }' | sort -g |
        awk '{ v[NR] = $1 } END { m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
               printf "%.2f %.2f-%.2f", m, v[1], v[NR] }'
}

echo "w3dc-server vs nginx $("$NGINX" -v 2>&1 | sed 's|.*/||'), loopback, $(nproc) cores;" \
     "servers on CPU $server_cpu, wrk -t1 on CPU $client_cpu; $rounds rounds of ${seconds}s, medians"
echo "grid.s3d $(wc -c <"$content/grid/grid.s3d") bytes raw, $(wc -c <"$tmp/www/objects/grid/grid.w3dv") bytes decoded"
printf '%-8s %5s | %10s %8s | %10s %8s | %5s %-11s | %5s %-11s | %11s %-11s\n' what conns "w3dc r/s" "p99 ms" \
    "nginx r/s" "p99 ms" "r/s x" "(spread)" "p99 x" "(spread)" "CPU/req x" "(spread)"
for what in raw decoded; do
    for c in 1 64 512; do
        k=$what.$c
        read -r rm rs < <(ratios "${rps[$k.w3dc]}" "${rps[$k.nginx]}")
        read -r pm ps < <(ratios "${p99[$k.w3dc]}" "${p99[$k.nginx]}")
        read -r cm cs < <(ratios "${cpu[$k.w3dc]}" "${cpu[$k.nginx]}")
        # shellcheck disable=SC2086
        printf '%-8s %5d | %10.0f %8.3f | %10.0f %8.3f | %5s %-11s | %5s %-11s | %11s %-11s\n' $what $c \
            "$(median ${rps[$k.w3dc]})" "$(median ${p99[$k.w3dc]})" \
            "$(median ${rps[$k.nginx]})" "$(median ${p99[$k.nginx]})" "$rm" "($rs)" "$pm" "($ps)" "$cm" "($cs)"
    done
done
echo "w3dc-server RSS MB: ${rss[0]} after the warm-up, then after each round: ${rss[*]:1}"
echo "targets: r/s ratio >= 1.00, CPU per request ratio <= 1.00, p99 ratio <= 1.50, RSS flat across rounds"
