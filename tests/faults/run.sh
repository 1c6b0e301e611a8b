#!/usr/bin/env bash
# Faults suite: the real w3dc-server on a free loopback port, with content
# made by `w3dc encode` in a temporary folder, under the faults a server
# meets in production: files changed while they are served, a disk cache
# that is full or not writable, kill -9 in the middle of a cache write,
# clients that vanish, decode bombs, hostile requests.  Each case says what
# the server must do; figures go to docs/RELIABILITY.md.
#
#   W3DC_BIN=build/mine/bin tests/faults/run.sh
#   W3DC_SERVER=path/to/w3dc-server overrides the server (sanitizers).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
. "$root/tests/lib.sh"
. "$root/tests/load/serve.sh"

if ! why=$(srv_have); then
    t_skip "faults: $why"
    t_summary faults
    exit 0
fi

# ---- content: a grid to decode, a large file to be caught in flight, bombs ----
srv_content
mkdir -p "$tmp/content/big" "$tmp/content/bombs" "$tmp/content/large"
srv_grid 250 "$tmp/content/large/large.s3d"  # 63001 vertices: a decode that takes a while
srv_package "$tmp/content/large" large large.s3d
head -c $((24 << 20)) /dev/urandom >"$tmp/big.bin"
cp "$tmp/big.bin" "$tmp/content/big/big.png"
cp "$tmp/content/grid/grid.s3d" "$tmp/content/big/big.s3d"
cat >"$tmp/content/big/big.json" <<'JSON'
{"object": {"name": "big", "shapes": [{"filename": "big.s3d",
  "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
  "materials": [{"texture": "big.png"}]}]}}
JSON
# Decode bombs: tiny streams whose header claims work that the data cannot
# hold (SC3DMC.md §4: ncoord at byte 14, nFloatAttr at 22, ntriangles at 30).
python3 - "$tmp/content/grid/grid.s3d" "$tmp/content/bombs" <<'PY'
import struct, sys
d = open(sys.argv[1], "rb").read()
for name, fields in [("vertices", {14: 0x7fffffff}), ("triangles", {30: 0x7fffffff}),
                     ("attributes", {22: 256}), ("in-limits", {14: 19999, 30: 39000})]:
    b = bytearray(d)
    for off, val in fields.items():
        struct.pack_into("<I", b, off, val)
    open("%s/%s.s3d" % (sys.argv[2], name), "wb").write(b)
PY
for b in vertices triangles attributes in-limits; do
    mkdir -p "$tmp/content/bomb-$b"
    mv "$tmp/content/bombs/$b.s3d" "$tmp/content/bomb-$b/"
    srv_package "$tmp/content/bomb-$b" "bomb-$b" "$b.s3d"
done
rmdir "$tmp/content/bombs"

# header_timeout_s 2: well under the idle timeout and the 8 s downloads.
live_token=faults-token
# Recordings in a folder of their own (live.record_dir), capped small.
record_bytes=4096
srv_config '"limits": {"decode_vertices": 70000, "timeout_s": 5, "header_timeout_s": 2}, "live": {"token": "'$live_token'", "record_dir": "'$tmp/recordings'", "record_bytes": '$record_bytes'}'
srv_start || { t_fail "server starts"; t_summary faults; exit 1; }
t_pass "server starts"

# fetch [CURL-ARGS...] URL: status in $code, headers in $tmp/h, body in $tmp/b.
fetch() {
    rm -f "$tmp/b"
    code=$(curl -s -m 20 -o "$tmp/b" -D "$tmp/h" -w '%{http_code}' "$@")
    touch "$tmp/b"
}
hdr() { grep -i "^$1:" "$tmp/h" | head -n 1 | cut -d' ' -f2- | tr -d '\r'; }
decoded_once() { fetch "$B/objects/grid/grid.s3d?repr=decoded"; [ "$code" = 200 ] && cmp -s "$tmp/b" "$tmp/grid.w3dv"; }
wait_for() { for _ in $(seq 50); do "$@" && return 0; sleep 0.1; done; return 1; }
# Every error body seen, checked at the end for paths and internals.
errors=$tmp/error-bodies
: >"$errors"
keep_error() { [ "$code" -ge 400 ] && { cat "$tmp/b"; echo; } >>"$errors"; return 0; }

fetch "$B/objects/grid/grid.s3d?repr=decoded"
cp "$tmp/b" "$tmp/grid.w3dv"
t_check "decoded reference fetched" test "$code" = 200 -a -s "$tmp/grid.w3dv"

# ---- files changed while served ---------------------------------------------
# inflight NAME ACTION...: a 24 MiB download at 3 MiB/s; ACTION one second
# in.  The download must end (no stuck connection) with the old bytes, or
# fail cleanly with a prefix of them (curl 18: the server closed early).
# A download that met the catalog while it re-read a replaced file gets
# 503 "being replaced; retry" at once, before any ACTION: it retries.
inflight() {
    local name=$1 rc got try; shift
    for try in 1 2 3; do
        curl -s -m 30 --limit-rate 3M -o "$tmp/inflight" "$B/objects/big/big.png" &
        local cpid=$!
        sleep 1
        # Over before the fault (a 503 while the catalog still rescans the
        # previous case's change): once the file is served whole, again.
        if ! kill -0 "$cpid" 2>/dev/null; then
            wait "$cpid"
            served_whole
            continue
        fi
        "$@"
        wait "$cpid"
        rc=$?
        break
    done
    got=$(wc -c <"$tmp/inflight")
    echo "     $name: curl exit ${rc:-none} after $got of $(wc -c <"$tmp/big.bin") bytes"
    t_check "in flight, $name: old bytes whole, or a clean early close with a prefix of them" \
        bash -c "{ [ '${rc:-}' = 0 ] && cmp -s '$tmp/inflight' '$tmp/big.bin'; } || { [ '${rc:-}' = 18 ] && cmp -s -n $got '$tmp/inflight' '$tmp/big.bin'; }"
}
# served_whole: waits (up to 30 s: the rescan re-reads the 24 MiB file, slow
# in the sanitize build on a busy machine) until the large file is served whole.
served_whole() {
    for _ in $(seq 60); do
        curl -s -m 10 "$B/objects/big/big.png" | cmp -s - "$tmp/big.bin" && return 0
        sleep 0.5
    done
    return 1
}
# restore_big: the large file back, atomically, and served whole again.
restore_big() {
    cp "$tmp/big.bin" "$tmp/content/big/.new" && mv "$tmp/content/big/.new" "$tmp/content/big/big.png"
    served_whole
}

inflight "file replaced (rename over it)" bash -c "head -c 1000 /dev/urandom >'$tmp/new.bin' && cp '$tmp/new.bin' '$tmp/content/big/.new' && mv '$tmp/content/big/.new' '$tmp/content/big/big.png'"
t_check "after the replacement: the new bytes" wait_for bash -c "[ \"\$(curl -s -m 5 '$B/objects/big/big.png' | cmp - '$tmp/new.bin' && echo same)\" = same ]"
restore_big

inflight "file truncated in place" truncate -s 1000 "$tmp/content/big/big.png"
t_check "after the truncation: 1000 bytes, the file's" wait_for bash -c "[ \"\$(curl -s -m 5 '$B/objects/big/big.png' | cmp - <(head -c 1000 '$tmp/big.bin') && echo same)\" = same ]"
restore_big

inflight "file deleted" rm "$tmp/content/big/big.png"
t_check "after the deletion: not served" wait_for bash -c "[ \"\$(curl -s -m 5 -o /dev/null -w '%{http_code}' '$B/objects/big/big.png')\" -ge 400 ]"

# ---- clients that vanish --------------------------------------------------------
# 40 downloads of the decoded mesh and of a large file cut after a moment;
# then the connection gauge must come back down and the server answer.
restore_big
clients=()
for i in $(seq 20); do
    curl -s -m 0.3 --limit-rate 100K -o /dev/null "$B/objects/big/big.png" &
    clients+=($!)
    curl -s -m 0.3 --limit-rate 10K -o /dev/null "$B/objects/grid/grid.s3d?repr=decoded" &
    clients+=($!)
done
wait "${clients[@]}"
gauge() { curl -s -m 5 "$B/metrics" | awk '$1 == "w3dc_connections"{print $2}'; }
t_check "files changed in flight: server still up" srv_alive
t_check "clients gone mid-response: connections back to 1 (this one)" wait_for test "$(gauge)" = 1
t_check "clients gone mid-response: still serving" curl -sf -m 5 -o /dev/null "$B/healthz"

# ---- slow clients ---------------------------------------------------------------
# Slow loris: headers dribbled a byte a second, on fresh connections and on
# keep-alive ones after a whole request.  The server must end them (by
# limits.header_timeout_s; the next request of a keep-alive connection has
# timeout_s + header_timeout_s from the previous answer), well before the
# client would finish its 4 KiB of headers, and serve a normal client
# meanwhile.  Downloads and live streams that outlast the deadline are not
# touched by it.
metric() { curl -s -m 5 "$B/metrics" | awk -v m="$1" '$1 == m {print $2}'; }
field() { python3 -c "import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$out" "$1"; }
for mode in fresh after-request; do
    out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 20 --interval 1 \
        --seconds $([ $mode = fresh ] && echo 6 || echo 12) $([ $mode = fresh ] || echo --after-request))
    echo "     slow clients, $mode: $out"
    t_check "slow loris ($mode connections): the server ended all 20" test "$(field closed_by_server)" = 20
    t_check "slow loris ($mode connections): a normal client served meanwhile, no error" \
        test "$(field normal)" -gt 0 -a "$(field normal_errors)" = 0
done
t_check "slow loris: w3dc_header_timeouts_total counts the 40" test "$(metric w3dc_header_timeouts_total)" = 40
t_check "slow loris: connections back to 1 (this one)" wait_for test "$(gauge)" = 1
curl -s -m 30 --limit-rate 3M -o "$tmp/slow-download" "$B/objects/big/big.png"
t_check "a download slower than the header deadline (24 MiB at 3 MiB/s) completes" cmp -s "$tmp/slow-download" "$tmp/big.bin"
# A live viewer of a stream without frames yet waits past the deadline; the
# publisher's DELETE ends its response.  Header: BBA.md §5.2, codingMode 0,
# 25/1 fps, numOutputFrames 0 (live), one bone.
python3 -c "import struct,sys; sys.stdout.buffer.write(struct.pack('>4sBBHIIIHHB', b'BBA1', 1, 0, 0, 25, 1, 0, 1, 0, 0))" >"$tmp/live-header"
auth="Authorization: Bearer $live_token"
fetch -X POST -H "$auth" --data-binary "@$tmp/live-header" "$B/live/grid/wait"
t_check "live stream started ($code)" test "$code" = 201
curl -s -m 30 -o "$tmp/live-view" "$B/live/grid/wait" &
viewer=$!
sleep 4
t_check "live viewer still connected after twice the header deadline" kill -0 "$viewer"
fetch -X DELETE -H "$auth" "$B/live/grid/wait"
wait "$viewer"
vrc=$?
t_check "live viewer: its response ended whole with the stream (curl exit $vrc)" \
    bash -c "[ $vrc = 0 ] && cmp -s '$tmp/live-view' '$tmp/live-header'"

# Hot reload while a live stream is published: the recording went into the
# watched package folder and every frame restarted the reload's debounce (a
# new package appeared only after the stream ended).  Polled for 1 s at
# most; the recording stops at live.record_bytes with a log line.
gltf=${W3DC_SHARED:-}/content/CesiumMan/glTF/CesiumMan.gltf
if [ -f "$gltf" ] && "$W3DC" pack "$gltf" -o "$tmp/spare/CesiumMan" --name CesiumMan >/dev/null 2>&1; then
    "$W3DC" live "$tmp/spare/CesiumMan/CesiumMan.json" --clip clip0 --id grid --url "$B" \
        --token "$live_token" --loop --seconds 60 --fps 60 2>"$tmp/reload-pub.log" & publisher=$!
    publishing() { curl -s "$B/live/" | grep -q '"clip":"clip0"'; }
    wait_for publishing
    sleep 1  # frames flow
    mkdir -p "$tmp/spare/fresh" && cp "$tmp/content/grid/grid.s3d" "$tmp/spare/fresh/fresh.s3d"
    srv_package "$tmp/spare/fresh" fresh fresh.s3d
    mv "$tmp/spare/fresh" "$tmp/content/"
    listed() { curl -s -m 1 "$B/api/objects" | grep -q '"fresh"'; }
    seen=0 polls=0
    for polls in $(seq 20); do listed && { seen=1; break; }; sleep 0.05; done
    t_check "hot reload during a live stream: a new package is listed within 1 s (poll $polls of 20, 50 ms apart)" test $seen = 1
    t_check "... the stream was still live then" publishing
    t_check "... and nothing was written into the content folder" \
        test -z "$(find "$tmp/content" -name '*live*')"
    kill -TERM "$publisher"
    wait "$publisher"
    rec=$tmp/recordings/grid/clip0-live.bba
    t_check "live.record_bytes: the recording stopped at the cap ($(wc -c <"$rec" 2>/dev/null) of $record_bytes bytes) and decodes" \
        bash -c "[ -s '$rec' ] && [ \$(wc -c <'$rec') -le $record_bytes ] && '$W3DC' decode '$rec' >/dev/null"
    t_check "... with a log line that says so" grep -q "live grid/clip0: recording stopped at [0-9]* bytes (live.record_bytes)" "$tmp/server.err"
    rm -rf "$tmp/content/fresh"
else
    t_skip "hot reload during a live stream: needs ../shared/content/CesiumMan"
fi

# ---- decode bombs ------------------------------------------------------------------
hwm() { awk '/^VmHWM:/{print $2}' "/proc/$pid/status"; }
hwm0=$(hwm)
for b in vertices triangles attributes in-limits; do
    fetch "$B/objects/bomb-$b/$b.s3d?repr=decoded"
    keep_error
    msg=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['error']['message'])" "$tmp/b" 2>/dev/null)
    echo "     bomb $b: $code $msg"
    t_check "bomb $b: refused with a reason (422, or 404 when the catalog refused the package)" \
        bash -c "[ '$code' = 422 -o '$code' = 404 ] && [ -n '$msg' ]"
done
# Deep nesting and a huge array in a package, added while the server runs
# (after the in-flight cases: see finding F4): refused by the parser's caps.
mkdir -p "$tmp/spare/deep" "$tmp/spare/wide"
python3 -c "print('{\"object\": ' + '[' * 100000 + ']' * 100000 + '}')" >"$tmp/spare/deep/deep.json"
python3 -c "print('{\"object\": {\"name\": \"w\", \"shapes\": [' + ','.join(['{}'] * 200000) + ']}}')" >"$tmp/spare/wide/wide.json"
mv "$tmp/spare/deep" "$tmp/spare/wide" "$tmp/content/"
for p in deep wide; do
    t_check "package bomb $p: listed invalid" wait_for bash -c "curl -s -m 10 '$B/api/objects?all=1' | grep -q '\"$p\"'"
done
echo "     peak RSS ${hwm0} KiB before the bombs, $(hwm) KiB after"
t_check "bombs: peak RSS grew by less than 64 MiB" test $(($(hwm) - hwm0)) -lt 65536

# ---- hostile requests (raw sockets) ------------------------------------------------------
# raw REQUEST-BYTES-AS-PYTHON: the status line of the answer ("" if none).
raw() {
    python3 - "$port" "$1" <<'PY'
import socket, sys
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])), timeout=10)
data = b""
try:
    s.sendall(eval(sys.argv[2]))
except OSError:
    pass  # the server may answer and close before the request is all sent
try:
    while b"\r\n" not in data:
        chunk = s.recv(65536)
        if not chunk:
            break
        data += chunk
except OSError:
    pass
print(data.split(b"\r\n", 1)[0].decode("latin-1"))
PY
}
status_of() { set -- $1; echo "${2:-none}"; }
for c in \
    "414|b'GET /' + b'a' * 100000 + b' HTTP/1.1\r\nHost: x\r\n\r\n'" \
    "414|b'GET /?' + b'&'.join([b'a' * 63] * 15 + [b'a' * 61]) + b' HTTP/1.1\r\nHost: x\r\n\r\n'" \
    "431|b'GET /healthz HTTP/1.1\r\nHost: x\r\n' + b''.join(b'X-%d: %s\r\n' % (i, b'v' * 50) for i in range(1000)) + b'\r\n'" \
    "431|b'GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: ' + b'b' * 200000 + b'\r\n\r\n'" \
    "close|b'\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03' + bytes(range(256)) * 4" \
    "400|b'GET /he\x00lthz HTTP/1.1\r\nHost: x\r\n\r\n'" \
    "505|b'GET /healthz HTTP/9.9\r\nHost: x\r\n\r\n'" \
    "400|b'GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n'" \
    "400|b'GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999\r\n\r\n'" \
    "=400|b'POST /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n'" \
    "=400|b'POST /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 6\r\n\r\nhello!'" \
    "=501|b'POST /healthz HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n'" \
    "=501|b'POST /live/grid/clip HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\nTransfer-Encoding: gzip\r\n\r\n0\r\n\r\n'" \
    "=400|b'GET /healthz HTTP/1.1\r\nHost: x\r\nHost: y\r\n\r\n'" \
    "=400|b'GET /healthz\x00junk HTTP/1.1\r\nHost: x\r\n\r\n'" \
    "=405|b'POST /healthz HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n'"; do
    want=${c%%|*} req=${c#*|}
    line=$(raw "$req")
    got=$(status_of "$line")
    # 400 stands for any 4xx, =400 for 400 exactly (the framing refused as
    # nginx does, before any route: RFC 9112 §3.2, §6.1, §6.3; a NUL in
    # the target is not /healthz); "close" for a 4xx or no answer (not HTTP).
    t_check "hostile request answered $want, got '${line:0:40}': ${req:0:70}" \
        bash -c "[ '$got' = '${want#=}' ] || { [ '$want' != 414 -a '$want' != 431 -a '$want' != 505 -a '${want#=}' = '$want' ] && [ '$got' -ge 400 ] 2>/dev/null && [ '$got' -lt 500 ]; } || [ '$want/$got' = close/none ]"
done
t_check "hostile requests: still serving" curl -sf -m 5 -o /dev/null "$B/healthz"
# RFC 9112 §3.2: an HTTP/1.1 request without Host is a 400, on every route;
# HTTP/1.0 has no Host requirement.
for t in /healthz /live/grid/clip; do
    line=$(raw "b'GET $t HTTP/1.1\r\n\r\n'")
    t_check "HTTP/1.1 without Host: 400 on $t, got '$line'" test "$(status_of "$line")" = 400
done
line=$(raw "b'GET /healthz HTTP/1.0\r\n\r\n'")
t_check "HTTP/1.0 without Host: served, got '$line'" test "$(status_of "$line")" = 200
# limits.header_bytes is the limit, exact (libmicrohttpd's pool took
# 3.8 KiB more): a head of 16384 bytes is served, one of 16385 is a 431.
head_of() { echo "b'GET /healthz HTTP/1.1\r\nHost: x\r\nX-Pad: ' + b'a' * ($1 - 43) + b'\r\n\r\n'"; }
line=$(raw "$(head_of 16384)")
t_check "a request head of header_bytes (16384) is served, got '$line'" test "$(status_of "$line")" = 200
line=$(raw "$(head_of 16385)")
t_check "a request head of header_bytes + 1 is a 431, got '$line'" test "$(status_of "$line")" = 431

for m in TRACE CONNECT PROPFIND PUT DELETE FOO; do
    fetch -X "$m" "$B/objects/grid/grid.s3d"
    keep_error
    t_check "method $m: 405 with Allow" test "$code" = 405 -a -n "$(hdr Allow)"
done
# OPTIONS (RFC 9110 §9.3.7): 204, what the resource takes in Allow, no body.
for c in "/objects/grid/grid.s3d|GET, HEAD, OPTIONS" "/api/objects|GET, HEAD, OPTIONS" \
         "/live/|GET, HEAD, OPTIONS" "/live/grid/clip|GET, HEAD, POST, DELETE, OPTIONS"; do
    fetch -X OPTIONS "$B${c%%|*}"
    t_check "method OPTIONS ${c%%|*}: 204, Allow '$(hdr Allow)', no body" \
        test "$code" = 204 -a "$(hdr Allow)" = "${c#*|}" -a ! -s "$tmp/b"
done
line=$(raw "b'OPTIONS * HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n'")
t_check "method OPTIONS *: 204, got '$line'" test "$(status_of "$line")" = 204
fetch -X OPTIONS "$B/nothing"
t_check "method OPTIONS on no route: 404 ($code)" test "$code" = 404
for p in /www/ /objects/ /objects/grid/ /api/ /objects/grid/.; do
    fetch --path-as-is "$B$p"
    keep_error
    t_check "no listing: $p ($code)" bash -c "[ '$code' -ge 300 ] || { [ '$code' = 200 ] && ! grep -q grid.s3d '$tmp/b'; }"
done

fetch "$B/"
csp=$(hdr Content-Security-Policy)
t_check "viewer: CSP without unsafe-eval or blob:" bash -c "[ -n \"\$1\" ] && [[ \$1 != *\"'unsafe-eval'\"* && \$1 != *blob:* ]]" _ "$csp"
t_check "viewer: X-Content-Type-Options nosniff" test "$(hdr X-Content-Type-Options)" = nosniff
t_check "viewer: Referrer-Policy" test -n "$(hdr Referrer-Policy)"
fetch "$B/objects/nothing/x.s3d"
keep_error
t_check "error answers: nosniff too" test "$(hdr X-Content-Type-Options)" = nosniff
t_check "error bodies: no paths, no traces" \
    bash -c "[ -s '$errors' ] && ! grep -qE '$tmp|/work/|/home/|/tmp/|\\.c:[0-9]|0x[0-9a-f]{6}|Traceback|#[0-9]+ ' '$errors'"

# ---- content that is not what the catalog expects ---------------------------------
# A FIFO in a content folder: opening one without O_NONBLOCK waits for a
# writer, and the catalog is read on the loop thread (the whole server
# froze).  One beside the files, one named like a live recording (the
# catalog opens those unasked), one named by a package as its mesh, one as
# a package's JSON itself.
mkfifo "$tmp/content/grid/stray.fifo" "$tmp/content/grid/clip-live.bba"
mkdir -p "$tmp/spare/fifo-mesh" "$tmp/spare/fifo-json"
srv_package "$tmp/spare/fifo-mesh" fifo-mesh mesh.s3d
mkfifo "$tmp/spare/fifo-mesh/mesh.s3d" "$tmp/spare/fifo-json/fifo-json.json"
mv "$tmp/spare/fifo-mesh" "$tmp/spare/fifo-json" "$tmp/content/"
t_check "FIFO named by a package: listed invalid, not a regular file" \
    wait_for bash -c "curl -s -m 5 '$B/api/objects?all=1' | grep -q 'mesh.s3d: not a regular file'"
t_check "FIFO as a package's JSON: listed invalid" \
    wait_for bash -c "curl -s -m 5 '$B/api/objects?all=1' | grep -q '\"fifo-json\"'"
t_check "FIFOs in package folders: /healthz answers" curl -sf -m 5 -o /dev/null "$B/healthz"
t_check "FIFOs in package folders: the grid still served" decoded_once
rm -rf "$tmp/content/fifo-mesh" "$tmp/content/fifo-json" "$tmp/content/grid/stray.fifo" \
    "$tmp/content/grid/clip-live.bba"

# A file rewritten in place, same size, its mtime set back to the very
# nanosecond it had: the bytes changed, so must the ETag and the decoded
# form (the catalog kept the old hash on path, size, whole-second mtime and
# inode).  rwref holds the new bytes from the start, for reference.
cube_raw 1 >"$tmp/cube-a.txt" && "$W3DC" encode "$tmp/cube-a.txt" -o "$tmp/cube-a.s3d" >/dev/null
cube_raw 1.5 >"$tmp/cube-b.txt" && "$W3DC" encode "$tmp/cube-b.txt" -o "$tmp/cube-b.s3d" >/dev/null
mkdir -p "$tmp/spare/rw" "$tmp/spare/rwref"
cp "$tmp/cube-a.s3d" "$tmp/spare/rw/rw.s3d" && srv_package "$tmp/spare/rw" rw rw.s3d
cp "$tmp/cube-b.s3d" "$tmp/spare/rwref/rw.s3d" && srv_package "$tmp/spare/rwref" rwref rw.s3d
mv "$tmp/spare/rw" "$tmp/spare/rwref" "$tmp/content/"
t_check "rewrite in place: the two meshes have the same size" \
    test "$(wc -c <"$tmp/cube-a.s3d")" = "$(wc -c <"$tmp/cube-b.s3d")"
t_check "rewrite in place: the package is served" wait_for curl -sf -m 5 -o /dev/null "$B/objects/rw/rw.s3d"
fetch "$B/objects/rw/rw.s3d"
old_etag=$(hdr ETag)
fetch "$B/objects/rw/rw.s3d?repr=decoded"
cp "$tmp/b" "$tmp/rw-old.w3dv"
fetch "$B/objects/rwref/rw.s3d?repr=decoded"
cp "$tmp/b" "$tmp/rw-new.w3dv"
same=$(python3 - "$tmp/content/rw/rw.s3d" "$tmp/cube-b.s3d" <<'PY'
import os, sys
st = os.stat(sys.argv[1])
with open(sys.argv[1], "r+b") as f:
    f.write(open(sys.argv[2], "rb").read())
os.utime(sys.argv[1], ns=(st.st_atime_ns, st.st_mtime_ns))
now = os.stat(sys.argv[1])
print("same" if (now.st_mtime_ns, now.st_size, now.st_ino) == (st.st_mtime_ns, st.st_size, st.st_ino) else "differ")
PY
)
t_check "rewrite in place: same inode, size and mtime to the nanosecond ($same)" test "$same" = same
new_etag() { fetch "$B/objects/rw/rw.s3d"; [ "$code" = 200 ] && [ "$(hdr ETag)" != "$old_etag" ]; }
t_check "rewrite in place: a new ETag ($old_etag, then $(curl -s -m 5 -D - -o /dev/null "$B/objects/rw/rw.s3d" | grep -i ^etag: | tr -d '\r' | cut -d' ' -f2))" wait_for new_etag
t_check "rewrite in place: the new bytes" cmp -s "$tmp/b" "$tmp/cube-b.s3d"
fetch -H "If-None-Match: $old_etag" "$B/objects/rw/rw.s3d"
t_check "rewrite in place: the old ETag no longer gets a 304 ($code)" test "$code" = 200
fetch "$B/objects/rw/rw.s3d?repr=decoded"
t_check "rewrite in place: the decoded form is the new mesh's" \
    bash -c "cmp -s '$tmp/b' '$tmp/rw-new.w3dv' && ! cmp -s '$tmp/b' '$tmp/rw-old.w3dv'"

# ---- the disk cache: full, not a folder, killed mid-write ------------------------------------
srv_stop
t_check "server stops cleanly" test "$stop_rc" = 0
decoded_twice() {  # the decoded grid, twice: equal to the reference both times
    local ok=0 n
    for n in 1 2; do
        fetch "$B/objects/grid/grid.s3d?repr=decoded"
        [ "$code" = 200 ] && cmp -s "$tmp/b" "$tmp/grid.w3dv" && ok=$((ok + 1))
    done
    [ "$ok" = 2 ]
}
cache_lines() { grep -ci cache "$tmp/server.err"; }
# unwritable_cache WHAT REASON: with the server on a cache folder that
# cannot be written, the decoded form (twice) and two posters (two more
# writes) are served from memory, and the failure is logged once, with
# strerror's REASON.
unwritable_cache() {
    t_check "cache folder $1: decoded form served from memory" decoded_twice
    t_check "cache folder $1: two posters served" bash -c "for w in 32 48; do [ \"\$(curl -s -m 30 -o /dev/null -w '%{http_code}' '$B/objects/grid/poster.png?w='\$w)\" = 200 ] || exit 1; done"
    t_check "cache folder $1: logged once with the reason ($(cache_lines) lines: $(grep -i cache "$tmp/server.err" | head -n 1 | cut -c1-160))" \
        test "$(cache_lines)" = 1 -a "$(grep -ci "cache.*$2" "$tmp/server.err")" = 1
}

mkdir -p "$tmp/cache-full"
if mount -t tmpfs -o size=64k tmpfs "$tmp/cache-full" 2>/dev/null; then
    trap 'umount "$tmp/cache-full" 2>/dev/null; t__cleanup' EXIT
    head -c 60000 /dev/zero >"$tmp/cache-full/filler" 2>/dev/null
    : >"$tmp/server.err"
    srv_start "$tmp/cache-full" || t_fail "server starts on a full cache folder"
    unwritable_cache full "No space left on device"
    srv_stop
    mount -o remount,ro "$tmp/cache-full"
    : >"$tmp/server.err"
    srv_start "$tmp/cache-full" || t_fail "server starts on a read-only cache folder"
    unwritable_cache read-only "Read-only file system"
    srv_stop
    umount "$tmp/cache-full"
else
    t_skip "cache folder full or read-only: cannot mount a tmpfs here"
fi

: >"$tmp/cache-file"
: >"$tmp/server.err"
if srv_start "$tmp/cache-file"; then
    unwritable_cache "is a file" "Not a directory"
    srv_stop
else
    t_check "cache path is a file: refused at start with a message" grep -qi cache "$tmp/server.err"
fi

# kill -9 while the large mesh is decoded and written to the cache, at
# several moments; after each restart the decoded form must be whole.
mkdir -p "$tmp/cache-kill" "$tmp/cache-clean"
srv_start "$tmp/cache-clean" || t_fail "server starts (clean cache)"
fetch "$B/objects/large/large.s3d?repr=decoded"
cp "$tmp/b" "$tmp/large.w3dv"
srv_stop
t_check "large decoded reference fetched" test "$code" = 200 -a -s "$tmp/large.w3dv"
whole=0 tries=0
for delay in 0.05 0.1 0.2 0.3 0.5 0.8; do
    srv_start "$tmp/cache-kill" || break
    curl -s -m 10 -o /dev/null "$B/objects/large/large.s3d?repr=decoded" &
    cpid=$!
    sleep "$delay"
    kill -9 "$pid"; wait "$pid" 2>/dev/null; pid=""
    wait "$cpid"
    srv_start "$tmp/cache-kill" || break
    fetch "$B/objects/large/large.s3d?repr=decoded"
    tries=$((tries + 1))
    [ "$code" = 200 ] && cmp -s "$tmp/b" "$tmp/large.w3dv" && whole=$((whole + 1))
    srv_stop
done
t_check "kill -9 during cache writes: $whole of 6 restarts served the whole decoded form" test "$whole" = 6 -a "$tries" = 6
t_check "kill -9 during cache writes: no temporary file left after the restarts ($(find "$tmp/cache-kill" -name '*.tmp.*' | wc -l))" \
    test "$(find "$tmp/cache-kill" -name '*.tmp.*' | wc -l)" = 0
# A killed writer's temporary file (its PID gone) goes at start; a live
# writer's stays.
sleep 1000 & live_writer=$!
bash -c 'exit 0' & dead=$!; wait "$dead"
: >"$tmp/cache-kill/0123-w3dv1.tmp.$dead.7"
: >"$tmp/cache-kill/4567-w3dv1.tmp.$live_writer.3"
srv_start "$tmp/cache-kill" && srv_stop
t_check "start: a dead writer's temporary file is removed" test ! -e "$tmp/cache-kill/0123-w3dv1.tmp.$dead.7"
t_check "start: a live writer's temporary file is kept" test -e "$tmp/cache-kill/4567-w3dv1.tmp.$live_writer.3"
kill "$live_writer"; wait "$live_writer" 2>/dev/null

# The disk cache within limits.disk_cache_bytes: the 49 posters of sides
# 16 to 1024 (43 distinct ones: an aspect past 16:1 is kept as 16:1,
# poster.h), several MB in all, into a 1 MiB folder; the oldest go, the
# newest stay.
srv_config '"limits": {"disk_cache_bytes": 1048576}'
mkdir -p "$tmp/cache-bound"
if srv_start "$tmp/cache-bound"; then
    ok=0
    for w in 16 32 64 128 256 512 1024; do
        for h in 16 32 64 128 256 512 1024; do
            [ "$(curl -s -m 30 -o /dev/null -w '%{http_code}' "$B/objects/grid/poster.png?w=$w&h=$h")" = 200 ] && ok=$((ok + 1))
        done
    done
    bytes=$(du -sb "$tmp/cache-bound" | cut -f1) files=$(find "$tmp/cache-bound" -type f | wc -l)
    echo "     49 posters, bound 1 MiB: $ok served, $files files, $bytes bytes on disk"
    t_check "disk cache bound: all 49 posters served" test "$ok" = 49
    t_check "disk cache bound: the folder within 1 MiB ($bytes bytes, $files files)" test "$bytes" -le $((1048576 + 4096))
    srv_stop
    srv_start "$tmp/cache-bound"
    curl -s -m 30 -o /dev/null "$B/objects/grid/poster.png?w=1024&h=1024"
    newest=$(metric w3dc_disk_cache_hits_total)
    curl -s -m 30 -o /dev/null "$B/objects/grid/poster.png?w=16&h=16"
    oldest=$(( $(metric w3dc_disk_cache_hits_total) - newest ))
    t_check "disk cache bound: after a restart the newest poster is read from disk ($newest hit), the oldest was evicted ($oldest)" \
        test "$newest" = 1 -a "$oldest" = 0
    srv_stop
else
    t_fail "disk cache bound: the server did not start"
fi

# Poster jobs nobody waits for: 300 requests of the static grid at 300
# times, each abandoned after 50 ms, cost one render (a still object has
# one poster per size, poster.h); 30 of 30 distinct sizes, abandoned the
# same way, leave most of their queued jobs undone (dropped before they
# run, jobs.h); a decode asked for meanwhile is answered.  The sizes are
# large enough that a render takes a good part of the 50 ms: with sides
# up to 512, a fast host rendered up to 16 of 30 before they were given
# up, a count of the host's speed more than of the queue's dropping.
mkdir -p "$tmp/cache-abandon"
if srv_start "$tmp/cache-abandon"; then
    before=$(metric w3dc_decode_seconds_count) clients=()
    for t in $(seq 300); do
        curl -s -m 0.05 -o /dev/null "$B/objects/grid/poster.png?w=16&t=$t" &
        clients+=($!)
    done
    wait "${clients[@]}"
    renders_one() {
        local n last=-1
        for _ in $(seq 100); do  # until no job finishes for 0.5 s
            n=$(metric w3dc_decode_seconds_count)
            [ "$n" = "$last" ] && break
            last=$n
            sleep 0.5
        done
        echo $((n - $1))
    }
    one=$(renders_one "$before")
    t_check "300 abandoned poster requests of a still object at 300 times: $one render" test "$one" -le 1
    before=$(metric w3dc_decode_seconds_count) clients=() n=0
    for w in 64 128 256 512 1024; do
        for h in 32 64 128 256 512 1024; do
            curl -s -m 0.05 -o /dev/null "$B/objects/grid/poster.png?w=$w&h=$h" &
            clients+=($!) n=$((n + 1))
        done
    done
    fetch "$B/objects/large/large.s3d?repr=decoded"
    decoded=$code
    wait "${clients[@]}"
    done_jobs=$(( $(renders_one "$before") - 1 ))  # less the decode
    t_check "$n abandoned distinct posters: $done_jobs rendered, the rest dropped; a decode meanwhile: $decoded" \
        test "$done_jobs" -lt $((n / 2)) -a "$decoded" = 200
    # 300 poster requests at once, the large object's biggest sides first
    # (98 distinct jobs of two objects, the rest joining them or over
    # limits.queued_jobs), all abandoned after 50 ms; then a normal client
    # and a cheap decode (the grid's, not made yet).  Both are answered, and
    # the decode is not queued behind the poster jobs: at most those that
    # ran when it came (decode_jobs, 2) are done before it.
    before=$(metric w3dc_decode_seconds_count)
    python3 - "$port" >"$tmp/posters.json" <<'PY'
import json, socket, sys, time
port = int(sys.argv[1])
sides = [1024, 512, 256, 128, 64, 32, 16]
targets = ["/objects/%s/poster.png?w=%d&h=%d" % (o, w, h) for o in ("large", "grid") for w in sides for h in sides]
held = []
for i in range(300):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(b"GET %s HTTP/1.1\r\nHost: x\r\n\r\n" % targets[i % len(targets)].encode())
    held.append(s)
time.sleep(0.05)
for s in held:
    s.close()
def timed(path):
    t = time.monotonic()
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    s.sendall(b"GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n" % path.encode())
    data = b""
    while True:
        c = s.recv(65536)
        if not c:
            break
        data += c
    return data.split(b" ", 2)[1].decode(), round((time.monotonic() - t) * 1000, 1), data
h = timed("/healthz")
d = timed("/objects/grid/grid.s3d?repr=decoded")
jobs = [l.split()[1] for l in timed("/metrics")[2].decode().splitlines() if l.startswith("w3dc_decode_seconds_count ")]
print(json.dumps({"healthz": h[0], "healthz_ms": h[1], "decode": d[0], "decode_ms": d[1], "jobs_then": jobs[0]}))
PY
    out=$(cat "$tmp/posters.json")
    at=$(field jobs_then)
    total=$(( $(renders_one "$before") - 1 ))
    ahead=$((at - before - 1))
    echo "     300 abandoned posters, then: $out; poster jobs done before the decode $ahead, in all $total"
    t_check "300 abandoned posters: a normal client answered meanwhile ($(field healthz))" test "$(field healthz)" = 200
    t_check "300 abandoned posters: a cheap decode answered, not behind them ($(field decode), $ahead poster jobs done before it, $total in all)" \
        test "$(field decode)" = 200 -a "$ahead" -le 2
    srv_stop
else
    t_fail "abandoned posters: the server did not start"
fi

# ---- a decode's memory within limits.decode_bytes -------------------------------
# A small stream becomes a large W3DV (the 63,001-vertex grid: 2 MB from
# 0.3 MB; a 4.2M-vertex one 151 MB from 59 KB), held with the decoder's
# arrays, its copy and its gzip variant: decode_bytes must bound all of it,
# not only the decoder's output and scratch.  The server names what a decode
# holds ("holds N bytes at once"): N covers the W3DV twice at least; with N
# it decodes, with N - 1 it refuses.
decode_limited() {  # decode_limited BYTES: a fresh server, empty disk cache
    srv_config '"limits": {"decode_bytes": '"$1"'}'
    rm -rf "$tmp/cache-limit" && mkdir -p "$tmp/cache-limit"
    srv_start "$tmp/cache-limit"
}
held=""
if decode_limited 1024; then
    fetch "$B/objects/large/large.s3d?repr=decoded"
    held=$(python3 -c "import json,re,sys; m=re.search(r'holds (\d+) bytes', json.load(open(sys.argv[1]))['error']['message']); print(m.group(1) if m else '')" "$tmp/b" 2>/dev/null)
    t_check "decode_bytes 1024: 422 naming what the decode holds ($code, $held bytes)" test "$code" = 422 -a -n "$held"
    srv_stop
fi
if [ -n "$held" ] && decode_limited "$held"; then
    fetch "$B/objects/large/large.s3d?repr=decoded"
    w3dv=$(wc -c <"$tmp/b")
    echo "     decode_bytes $held: W3DV $w3dv bytes"
    t_check "decode_bytes at what it holds: decoded" test "$code" = 200 -a "$w3dv" -gt 0
    t_check "decode_bytes at what it holds: it counts the W3DV and its copy (2 x $w3dv <= $held)" test $((2 * w3dv)) -le "$held"
    srv_stop
fi
if [ -n "$held" ] && decode_limited $((held - 1)); then
    fetch "$B/objects/large/large.s3d?repr=decoded"
    t_check "decode_bytes one byte less: 422 ($code)" test "$code" = 422
    srv_stop
fi

# ---- the known sizes within limits.known_sizes ---------------------------------
# Each decoded form made leaves its exact size for the catalog's
# decoded_bytes (null until known); the table keeps limits.known_sizes of
# them, the oldest out first.  Three one-mesh objects decoded in turn: with
# the default bound all three are known, with 2 the first is forgotten.
for n in 10 11 12; do
    mkdir -p "$tmp/content/known$n"
    srv_grid $n "$tmp/content/known$n/known$n.s3d"
    srv_package "$tmp/content/known$n" "known$n" "known$n.s3d"
done
# known_after_three [CONFIG]: a fresh server decodes known10, 11, 12; prints
# which of them the catalog knows the decoded size of.
known_after_three() {
    srv_config "${1:-}"
    rm -rf "$tmp/cache-known" && mkdir -p "$tmp/cache-known"
    srv_start "$tmp/cache-known" || { echo "server did not start"; return; }
    for n in 10 11 12; do fetch "$B/objects/known$n/known$n.s3d?repr=decoded"; done
    curl -s "$B/api/objects" | python3 -c 'import json,sys
print(" ".join(o["id"] for o in json.load(sys.stdin)["objects"]
               if o["id"].startswith("known") and o["decoded_bytes"] is not None))'
    srv_stop
}
known=$(known_after_three)
t_check "known sizes: with the default bound all three are known ($known)" test "$known" = "known10 known11 known12"
known=$(known_after_three '"limits": {"known_sizes": 2}')
t_check "known sizes: with limits.known_sizes 2 the oldest is forgotten ($known)" test "$known" = "known11 known12"
rm -rf "$tmp/content"/known1[012]

# ---- the connection limit ------------------------------------------------------------------
# Slow clients fill every slot; once the header deadline ends them, new
# clients must be served again (MHD re-arms its listening socket only at
# the start of a run, which must follow those closes: server/loop.c).
srv_config '"limits": {"connections": 10, "timeout_s": 5, "header_timeout_s": 2}'
if srv_start; then
    out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 30 --seconds 6 --interval 1)
    echo "     30 slow clients on 10 slots: $out"
    t_check "connection limit: slow clients ended by the server ($(field closed_by_server) of 30)" \
        test "$(field closed_by_server)" -ge 10
    t_check "connection limit: served again once they are gone" curl -sf -m 5 -o /dev/null "$B/healthz"
    srv_stop
else
    t_fail "server starts with limits.connections 10"
fi


# ---- the access log says what happened ----------------------------------------------------------
# No request starts as a 500: a 431 is logged as such (ours at
# header_bytes + 1, libmicrohttpd's past its pool), a client that hangs up
# before the answer as 499 (nginx's code), a download cut short with the
# bytes its client acknowledged, not the file's length.
srv_config '"access_log": "'$tmp/access.log'"'
rm -rf "$tmp/cache-log" && mkdir -p "$tmp/cache-log"
: >"$tmp/access.log"
if srv_start "$tmp/cache-log"; then
    raw "$(head_of 16385 | sed 's|/healthz|/healthz?ours|')" >/dev/null
    raw "b'GET /healthz?pool HTTP/1.1\r\nHost: x\r\nX-Big: ' + b'b' * 200000 + b'\r\n\r\n'" >/dev/null
    curl -s -m 0.1 -o /dev/null "$B/objects/large/poster.png?w=1024&h=1024"
    curl -s -m 1 --limit-rate 1M -o /dev/null "$B/objects/big/big.png"
    sleep 0.5
    srv_stop
    logged() { awk -v t="$1" '$7 == t {print $9, $10}' "$tmp/access.log" | head -n 1; }
    for c in "/healthz?ours|431" "/healthz?pool|431" "/objects/large/poster.png?w=1024&h=1024|499"; do
        t_check "access log: ${c%%|*} logged ${c#*|} ($(logged "${c%%|*}"))" test "$(logged "${c%%|*}" | cut -d' ' -f1)" = "${c#*|}"
    done
    set -- $(logged /objects/big/big.png)
    echo "     a download cut after 1 s at 1 MiB/s: logged ${1:-none} ${2:-} of $((24 << 20)) bytes"
    t_check "access log: a cut download is a 200 with the bytes received (${2:-none} of $((24 << 20)))" \
        bash -c "[ '${1:-}' = 200 ] && [ '${2:-0}' -gt 0 ] && [ '${2:-0}' -lt $((24 << 20)) ]"
    t_check "access log: no 500 ($(awk '$9 == 500' "$tmp/access.log" | wc -l))" test "$(awk '$9 == 500' "$tmp/access.log" | wc -l)" = 0
else
    t_fail "access log: the server did not start"
fi

# ---- slow request bodies ----------------------------------------------------------------------
# A body dribbled a byte a second: MHD's idle timeout restarts with every
# byte, so the reception has its own deadline and minimum rate (server/
# loop.c: header_timeout_s from the request line, plus a second per 8 KiB
# received, counted up to what the route takes).  100 publishers without
# the token dribbling 1 MiB bodies after a 16 KiB burst: their memory stays
# bounded (the token is checked before a byte of the body is kept), and all
# are ended; then 40 on POST /healthz fill limits.connections 40 and a
# normal client must still be answered once their deadline has passed.
srv_config '"limits": {"timeout_s": 5, "header_timeout_s": 2}, "live": {"token": "'$live_token'"}'
if srv_start; then
    rss0=$(srv_rss_kb) peak=$rss0
    python3 "$root/tests/load/slowclient.py" --port "$port" --slow 100 --seconds 8 --interval 1 \
        --post /live/grid/clip --header "Authorization: Bearer not-$live_token" --burst 16384 >"$tmp/bodies.json" &
    bodies=$!
    while kill -0 "$bodies" 2>/dev/null; do
        r=$(srv_rss_kb); [ "$r" -gt "$peak" ] && peak=$r
        sleep 0.2
    done
    wait "$bodies"
    out=$(cat "$tmp/bodies.json")
    echo "     100 slow bodies: $out; RSS $rss0 KiB before, peak $peak KiB"
    t_check "slow bodies: RSS within +16 MB under 100 of them ($((peak - rss0)) KiB more)" test $((peak - rss0)) -lt 16384
    t_check "slow bodies: the server ended all 100 ($(field closed_by_server))" test "$(field closed_by_server)" = 100
    t_check "slow bodies: a normal client served meanwhile, no error" test "$(field normal)" -gt 0 -a "$(field normal_errors)" = 0
    srv_stop
else
    t_fail "slow bodies: the server did not start"
fi
srv_config '"limits": {"connections": 40, "timeout_s": 5, "header_timeout_s": 2}'
if srv_start; then
    out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 40 --seconds 8 --interval 1 --post /healthz)
    echo "     40 slow bodies on 40 slots: $out"
    t_check "slow bodies on every slot: all 40 ended by the server ($(field closed_by_server))" test "$(field closed_by_server)" = 40
    t_check "slow bodies on every slot: a normal client answered after their deadline, no error" \
        test "$(field normal)" -gt 0 -a "$(field normal_errors)" = 0
    srv_stop
else
    t_fail "slow bodies: the server did not start with limits.connections 40"
fi

# ---- live viewers that never read ----------------------------------------------------------------
# 39 viewers with a tiny receive buffer that read nothing, a publisher at
# 250 frames/s, limits.connections 40: each viewer must take what waits in
# its socket, or 16 KiB of it, every timeout_s (server/loop.c); a reader
# that never does holds its slot no longer, and a normal client is served.
gltf=${W3DC_SHARED:-}/content/CesiumMan/glTF/CesiumMan.gltf
if t_have_shared && [ -f "$gltf" ] && "$W3DC_BIN/w3dc" pack "$gltf" -o "$tmp/content/CesiumMan" --name CesiumMan >"$tmp/pack.log" 2>&1; then
    pkg=$tmp/content/CesiumMan/CesiumMan.json
    clip=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["object"]["shapes"][0]["animation"]["bba_streams"][0]["name"])' "$pkg")
    srv_config '"limits": {"connections": 40, "timeout_s": 3, "header_timeout_s": 2}, "live": {"token": "'$live_token'", "fps": 1000}'
    if srv_start; then
        "$W3DC_BIN/w3dc" live "$pkg" --clip "$clip" --url "$B" --token "$live_token" --loop --seconds 40 --fps 250 \
            2>"$tmp/publisher.log" & publisher=$!
        for _ in $(seq 100); do curl -s -m 2 "$B/live/" | grep -q "\"$clip\"" && break; sleep 0.1; done
        python3 - "$port" "/live/CesiumMan/$clip" <<'PY' & stallers=$!
import socket, sys, time
held = []
for _ in range(39):
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    s.connect(("127.0.0.1", int(sys.argv[1])))
    s.sendall(b"GET %s HTTP/1.1\r\nHost: x\r\n\r\n" % sys.argv[2].encode())
    held.append(s)
time.sleep(25)  # reads nothing
PY
        sleep 1
        started=$(date +%s.%N)
        fetch -m 20 "$B/healthz"
        served=$code
        waited=$(python3 -c "import sys,time; print('%.1f' % (time.time() - float(sys.argv[1])))" "$started")
        t_check "viewers that never read: a normal client served while they hold on ($served after $waited s)" test "$served" = 200
        viewers() { curl -s -m 5 "$B/metrics" | awk '$1 == "w3dc_live_viewers"{print $2}'; }
        t_check "viewers that never read: all 39 dropped ($(viewers) left)" wait_for test "$(viewers)" = 0
        kill "$stallers" "$publisher" 2>/dev/null; wait "$stallers" "$publisher" 2>/dev/null
        srv_stop
    else
        t_fail "viewers that never read: the server did not start"
    fi
    rm -rf "$tmp/content/CesiumMan"
else
    t_skip "viewers that never read: ../shared/content/CesiumMan is absent (or did not pack)"
fi

t_summary faults
