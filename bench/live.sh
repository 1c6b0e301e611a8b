#!/usr/bin/env bash
# Live streaming (docs/HTTP.md "Streaming"): latency from publish to a
# viewer's whole frame, and the server's CPU per viewer, with 1, 50 and 500
# viewers of CesiumMan's clip replayed by `w3dc live --loop` at 30 frames/s.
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
#   LIVE_SECONDS (30) per row; LIVE_VIEWERS ("1 50 500").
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
trap '[ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; rm -rf "$tmp"' EXIT
"$W3DC_BIN/w3dc" pack "$gltf" -o "$tmp/content/CesiumMan" --name CesiumMan >/dev/null 2>&1 || exit 1
pkg=$tmp/content/CesiumMan/CesiumMan.json
clipname=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["object"]["shapes"][0]["animation"]["bba_streams"][0]["name"])' "$pkg")
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
echo '{"live": {"token": "bench"}}' >"$tmp/w3dc.json"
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
for _ in range(n):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(req)
    s.setblocking(False)
    sel.register(s, selectors.EVENT_READ)
    # raw bytes, de-chunked body, header size once known, frames seen
    state[s] = [b"", bytearray(), None, 0]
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
            log.write("%d %.6f\n" % (zlib.crc32(bytes(b[:k])), now))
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
sent = {}  # clip index -> send times
for line in open(sys.argv[2]):
    seq, ns = line.split()
    sent.setdefault(int(seq) % len(frames), []).append(int(ns) / 1e9)
lat, joined = [], 0.0
for line in open(sys.argv[3]):
    h, t = line.split(); t = float(t)
    if h == "joined":
        joined = t; continue
    times = [s for s in sent.get(index.get(int(h), -1), []) if s <= t]
    # A frame published before the viewers joined (the latest I-frame on,
    # sent at once on joining) has no publish-to-viewer latency.
    if times and max(times) >= joined: lat.append(t - max(times))
lat.sort()
if not lat: print("- -"); sys.exit()
print("%.2f %.2f %d" % (lat[len(lat) // 2] * 1e3, lat[min(len(lat) - 1, int(len(lat) * 0.99))] * 1e3, len(lat)))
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
    read -r med p99 count <<<"$(python3 "$tmp/latency.py" "$clip" "$tmp/trace" "$tmp/recv")"
    total=$(awk -v c=$((c1 - c0)) -v t="$tick" -v s="$seconds" 'BEGIN { printf "%.1f", c / t / s * 100 }')
    per=$(awk -v c=$((c1 - c0)) -v t="$tick" -v s="$seconds" -v n="$n" 'BEGIN { printf "%.3f", c / t / s / n * 1000 }')
    printf '%-8s %10s %10s %10s %14s %16s\n' "$n" "$med" "$p99" "${count:-0}" "$total" "$per"
done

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
