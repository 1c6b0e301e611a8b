#!/usr/bin/env bash
# Live streaming (docs/HTTP.md "Streaming"): latency from publish to a
# viewer's whole frame, and the server's CPU per viewer, with 1, 50 and 500
# viewers of CesiumMan's clip replayed by `w3dc live --loop` at 30 frames/s.
# Then the shared backend (docs/SERVER.md "Live streams on several
# instances") side by side with its baseline, in one run: LIVE_SHARED
# viewers (1000) of one instance in memory, then of two instances sharing
# the stream through a redis-server, spread by nginx with the shipped
# config (the publisher through nginx too); p50 and p99 latency, frames
# lost (a gap that does not land on an I-frame: never expected) and skips
# to an I-frame (a viewer that fell out of the window), and the ratio of
# the p99s.
#
#   latency = time a viewer has the frame's last byte - time the publisher
#             sent its POST (both CLOCK_REALTIME, one machine); median, p99;
#             frames published before the viewers joined (the backlog a
#             joiner gets at once, from the latest I-frame on) are left out
#   cpu     = server user+system seconds over the run / seconds (the
#             publisher's POSTs included), and that / viewers
#
# The viewers are one Python process (selectors, non-blocking sockets):
# with many viewers its own scheduling is part of the latency measured.
# Then a packaged clip on the server path: a cold server's first and last
# byte of a long decoded W3DA, which it sends while it makes it.
#   LIVE_SECONDS (30) per row; LIVE_VIEWERS ("1 50 500"); LIVE_SHARED (1000).
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
seconds=${LIVE_SECONDS:-30}
gltf=$W3DC_SHARED/content/CesiumMan/glTF/CesiumMan.gltf
if [ ! -f "$gltf" ] || ! command -v python3 >/dev/null; then
    echo "live: skipped (needs ../shared/content/CesiumMan and python3)"
    exit 0
fi
tmp=$(mktemp -d)
server_pid=
shared_pids=()
trap '[ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; for p in "${shared_pids[@]}"; do kill "$p" 2>/dev/null; done; rm -rf "$tmp"' EXIT
"$W3DC_BIN/w3dc" pack "$gltf" -o "$tmp/content/CesiumMan" --name CesiumMan >/dev/null 2>&1 || exit 1
pkg=$tmp/content/CesiumMan/CesiumMan.json
clipname=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["object"]["shapes"][0]["animation"]["bba_streams"][0]["name"])' "$pkg")
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
echo '{"live": {"token": "bench", "record_dir": "'"$tmp/rec"'"}}' >"$tmp/w3dc.json"
"$W3DC_BIN/w3dc-server" --config "$tmp/w3dc.json" --content "$tmp/content" --listen "127.0.0.1:$port" \
    --log-level error >/dev/null 2>&1 &
server_pid=$!
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break; sleep 0.05; done

cat >"$tmp/viewers.py" <<'EOF'
import selectors, socket, struct, sys, time, zlib
port, path, n, until, out = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
sel = selectors.DefaultSelector()
req = ("GET %s HTTP/1.1\r\nHost: x\r\n\r\n" % path).encode()
state = {}
for v in range(n):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(req)
    s.setblocking(False)
    sel.register(s, selectors.EVENT_READ)
    # raw bytes, de-chunked body, header size once known, the viewer's number
    state[s] = [b"", bytearray(), None, v]
log = open(out, "w")
log.write("joined %.6f\n" % time.time())  # frames sent before: the join's backlog
def body(st):
    raw = st[0]
    if st[2] is None and b"\r\n\r\n" in raw:
        raw = raw.split(b"\r\n\r\n", 1)[1]
        st[2] = -1
    while st[2] is not None:
        i = raw.find(b"\r\n")
        if i < 0: break
        size = int(raw[:i].split(b";")[0], 16)
        if len(raw) < i + 2 + size + 2: break
        st[1] += raw[i + 2:i + 2 + size]
        raw = raw[i + 2 + size + 2:]
    st[0] = raw
while time.time() < until:
    for key, _ in sel.select(0.5):
        s, st = key.fileobj, state[key.fileobj]
        data = s.recv(1 << 16)
        if not data:
            sel.unregister(s); continue
        st[0] += data
        body(st)
        b, now = st[1], time.time()
        if st[2] == -1 and len(b) >= 22:  # BBA.md §5.2: the header's size
            nb = struct.unpack(">H", bytes(b[20:22]))[0]
            st[2] = 22 + 3 * nb + (78 if b[5] == 1 else 0)
            del b[:st[2]]
        while st[2] and st[2] > 0 and len(b) >= 4 and len(b) >= 4 + struct.unpack(">I", bytes(b[:4]))[0]:
            k = 4 + struct.unpack(">I", bytes(b[:4]))[0]
            log.write("%d %d %.6f\n" % (st[3], zlib.crc32(bytes(b[:k])), now))
            del b[:k]
EOF

cat >"$tmp/latency.py" <<'EOF'
import sys, struct, zlib
# the clip's frames (by content) in order, the publisher's trace, the viewers' log
clip = open(sys.argv[1], "rb").read()
nb = struct.unpack(">H", clip[20:22])[0]
off = 22 + 3 * nb + (78 if clip[5] == 1 else 0)
frames = []
while off < len(clip):
    k = 4 + struct.unpack(">I", clip[off:off + 4])[0]
    frames.append(zlib.crc32(clip[off:off + k])); off += k
index = {h: i for i, h in enumerate(frames)}
# The I-frames' contents: frameType, the byte after frameSize, is 0
# (BBA.md §5.3); what may follow each frame's content in the loop.
off, i, intra = 22 + 3 * nb + (78 if clip[5] == 1 else 0), 0, set()
while off < len(clip):
    if clip[off + 4] == 0: intra.add(frames[i])
    off += 4 + struct.unpack(">I", clip[off:off + 4])[0]; i += 1
follows = {}
for i, f in enumerate(frames):
    follows.setdefault(f, set()).add(frames[(i + 1) % len(frames)])
sent = {}  # clip index -> send times
for line in open(sys.argv[2]):
    seq, ns = line.split()
    sent.setdefault(int(seq) % len(frames), []).append(int(ns) / 1e9)
lat, joined, last, lost, skips = [], 0.0, {}, 0, 0
for line in open(sys.argv[3]):
    if line.startswith("joined"):
        joined = float(line.split()[1]); continue
    v, h, t = line.split(); t = float(t)
    # Each viewer's frames follow the looped clip; a jump is a skip when it
    # lands on an I-frame (the server's window, live.h), else frames lost.
    # By content: a clip may repeat a frame (CesiumMan's last is its first).
    h = int(h)
    if v in last and h not in follows[last[v]]:
        if h in intra: skips += 1
        else: lost += 1
    last[v] = h
    times = [s for s in sent.get(index.get(int(h), -1), []) if s <= t]
    # A frame published before the viewers joined (the latest I-frame on,
    # sent at once on joining) has no publish-to-viewer latency.
    if times and max(times) >= joined: lat.append(t - max(times))
lat.sort()
if not lat: print("- - 0 %d %d" % (lost, skips)); sys.exit()
print("%.2f %.2f %d %d %d" % (lat[len(lat) // 2] * 1e3, lat[min(len(lat) - 1, int(len(lat) * 0.99))] * 1e3,
                              len(lat), lost, skips))
EOF

cpu() { awk '{print $14 + $15}' "/proc/$server_pid/stat"; }
tick=$(getconf CLK_TCK)
clip=$(ls "$tmp"/content/CesiumMan/*.bba | head -n 1)
printf '%-8s %10s %10s %10s %14s %16s\n' viewers "median ms" "p99 ms" frames "server cpu %" "cpu ms/s/viewer"
for n in ${LIVE_VIEWERS:-1 50 500}; do
    "$W3DC_BIN/w3dc" live "$pkg" --clip "$clipname" --url "http://127.0.0.1:$port" --token bench \
        --loop --fps 30 --seconds $((seconds + 4)) --trace "$tmp/trace" 2>/dev/null & pub=$!
    sleep 1
    c0=$(cpu)
    python3 "$tmp/viewers.py" "$port" "/live/CesiumMan/$clipname" "$n" \
        "$(python3 -c "import time; print(time.time() + $seconds)")" "$tmp/recv"
    c1=$(cpu)
    wait "$pub"
    read -r med p99 count _ <<<"$(python3 "$tmp/latency.py" "$clip" "$tmp/trace" "$tmp/recv")"
    total=$(awk -v c=$((c1 - c0)) -v t="$tick" -v s="$seconds" 'BEGIN { printf "%.1f", c / t / s * 100 }')
    per=$(awk -v c=$((c1 - c0)) -v t="$tick" -v s="$seconds" -v n="$n" 'BEGIN { printf "%.3f", c / t / s / n * 1000 }')
    printf '%-8s %10s %10s %10s %14s %16s\n' "$n" "$med" "$p99" "${count:-0}" "$total" "$per"
done

# ---- the shared backend beside its baseline, in one run
# live_case NAME PUBLISH_PORT VIEW_PORT N: one row.
live_case() {
    "$W3DC_BIN/w3dc" live "$pkg" --clip "$clipname" --url "http://127.0.0.1:$2" --token bench \
        --loop --fps 30 --seconds $((seconds + 6)) --trace "$tmp/trace" 2>"$tmp/pub-$1.log" & pub=$!
    sleep 2  # every instance mirrors the stream
    python3 "$tmp/viewers.py" "$3" "/live/CesiumMan/$clipname" "$4" \
        "$(python3 -c "import time; print(time.time() + $seconds)")" "$tmp/recv"
    wait "$pub"
    read -r med p99 count lost skips <<<"$(python3 "$tmp/latency.py" "$clip" "$tmp/trace" "$tmp/recv")"
    printf '%-26s %8s %10s %10s %10s %8s %8s\n' "$1" "$4" "$med" "$p99" "${count:-0}" "${lost:-?}" "${skips:-?}"
    eval "p99_$5=\$p99"
}
NGINX=${NGINX:-/usr/sbin/nginx}
shared=${LIVE_SHARED:-1000}
if command -v redis-server >/dev/null && [ -x "$NGINX" ]; then
    ulimit -n 65536 2>/dev/null || ulimit -n "$(ulimit -H -n)"
    free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
    rport=$(free_port) p1=$(free_port) p2=$(free_port) nport=$(free_port)
    redis-server --port "$rport" --bind 127.0.0.1 --save '' --appendonly no --dir "$tmp" >/dev/null 2>&1 &
    shared_pids+=($!)
    echo '{"live": {"token": "bench", "viewers": '$((shared + 10))', "redis": "redis://127.0.0.1:'$rport'", "record_dir": "'"$tmp/rec"'"}}' >"$tmp/shared.json"
    echo '{"live": {"token": "bench", "viewers": '$((shared + 10))', "record_dir": "'"$tmp/rec"'"}}' >"$tmp/memory.json"
    kill "$server_pid" 2>/dev/null; wait "$server_pid" 2>/dev/null
    "$W3DC_BIN/w3dc-server" --config "$tmp/memory.json" --content "$tmp/content" --listen "127.0.0.1:$port" \
        --log-level error >/dev/null 2>&1 &
    server_pid=$!
    for p in "$p1" "$p2"; do
        "$W3DC_BIN/w3dc-server" --config "$tmp/shared.json" --content "$tmp/content" --listen "127.0.0.1:$p" \
            --log-level error >/dev/null 2>&1 &
        shared_pids+=($!)
    done
    mkdir -p "$tmp/nginx/logs" "$tmp/nginx/temp" "$tmp/nginx/cache"
    sed -e "s|127.0.0.1:8081|127.0.0.1:$p1|; s|127.0.0.1:8082|127.0.0.1:$p2|" \
        -e "s|listen 80;|listen 127.0.0.1:$nport;|" -e "s|/var/cache/nginx/w3dc|$tmp/nginx/cache|" \
        "$root/config/nginx/w3dc.conf" >"$tmp/nginx/w3dc.conf"
    cat >"$tmp/nginx/nginx.conf" <<NGX
$([ "$(id -u)" -eq 0 ] && echo "user root;")
daemon off;
pid $tmp/nginx/nginx.pid;
error_log $tmp/nginx/logs/error.log warn;
worker_rlimit_nofile 65536;
events { worker_connections $((4 * shared + 256)); }
http {
    access_log off;
    client_body_temp_path $tmp/nginx/temp/body;
    proxy_temp_path $tmp/nginx/temp/proxy;
    include $tmp/nginx/w3dc.conf;
}
NGX
    "$NGINX" -p "$tmp/nginx" -c "$tmp/nginx/nginx.conf" -e "$tmp/nginx/logs/error.log" &
    shared_pids+=($!)
    for p in "$port" "$p1" "$p2" "$nport"; do
        for _ in $(seq 100); do curl -sf "http://127.0.0.1:$p/healthz" >/dev/null 2>&1 && break; sleep 0.05; done
    done
    echo
    printf '%-26s %8s %10s %10s %10s %8s %8s\n' backend viewers "p50 ms" "p99 ms" frames lost skips
    live_case "memory, 1 instance" "$port" "$port" "$shared" memory
    live_case "redis, 2 instances, nginx" "$nport" "$nport" "$shared" redis
    awk -v r="$p99_redis" -v m="$p99_memory" 'BEGIN { if (m > 0) printf "p99 redis / memory: %.2f (the issue asks within 2)\n", r / m }'
    for p in "${shared_pids[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
    shared_pids=()
else
    echo "live: the shared backend skipped (needs redis-server and $NGINX)"
fi

# Progressive delivery of a packaged clip on the server path: a cold
# server's time to the first and the last byte of a decoded W3DA (sent
# while it is made, docs/HTTP.md), CesiumMan's clip 100 times over; a fresh
# server without disk cache for each of 5 runs, medians.
command -v node >/dev/null || { echo "live: W3DA streaming skipped (needs node)"; exit 0; }
kill "$server_pid" 2>/dev/null; wait "$server_pid" 2>/dev/null
node "$root/tests/browser/longclip.mjs" "$tmp/content/CesiumMan" "$tmp/long/CesiumManLong" 100 >/dev/null || exit 1
firsts=() lasts=()
for _ in 1 2 3 4 5; do
    "$W3DC_BIN/w3dc-server" --content "$tmp/long" --cache "" --listen "127.0.0.1:$port" --log-level error >/dev/null 2>&1 &
    server_pid=$!
    for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break; sleep 0.05; done
    read -r first last size < <(curl -s -o /dev/null -w '%{time_starttransfer} %{time_total} %{size_download}\n' \
        "http://127.0.0.1:$port/objects/CesiumManLong/long.bba?repr=decoded")
    firsts+=("$first") lasts+=("$last")
    kill "$server_pid"; wait "$server_pid" 2>/dev/null
done
server_pid=
median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { printf "%.0f", v[int((NR + 1) / 2)] * 1000 }'; }
echo "cold decoded W3DA of $size bytes (CesiumMan's clip 100 times over): first byte $(median "${firsts[@]}") ms, last byte $(median "${lasts[@]}") ms (median of 5)"
