#!/usr/bin/env bash
# Reproductions of the open findings of docs/RELIABILITY.md ("Findings"):
# each case FAILs while its bug is there.  Not in the default suites (they
# would fail make test for everyone); when a fix lands, its case moves into
# tests/faults/run.sh (or its input into a fuzz corpus) and leaves here.
#
#   W3DC_BIN=build/mine/bin tests/faults/findings.sh
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
. "$root/tests/lib.sh"
. "$root/tests/load/serve.sh"

if ! why=$(srv_have); then
    t_skip "findings: $why"
    # F3: the idle timeout restarts with every byte, so a client that sends
# its headers a byte a second holds its connection as long as it likes;
# 1024 of them (limits.connections) lock everyone else out.
srv_start
out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 20 --seconds 12 --interval 1)
echo "     $out"
t_check "F3: 20 slow-loris connections ended by the server within 12 s (timeout_s 3)" \
    test "$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['closed_by_server'])" "$out")" = 20
srv_stop

# F5: an HTTP/1.1 request without Host is served (RFC 9112 §3.2: a
# server MUST answer 400).
srv_start
line=$(printf 'GET /healthz HTTP/1.1\r\n\r\n' | timeout 5 curl -s telnet://127.0.0.1:$port 2>/dev/null | head -n 1 | tr -d '\r')
t_check "F5: HTTP/1.1 without Host refused with 400 (got '$line')" test "${line:9:3}" = 400
srv_stop

# F6: an SC3DMC integer attribute array with the surface-normal
# prediction (mode 6) gets its cube-face symbols written into the third
# slot of each element, past the end of an array of dimension < 3
# (decoders/sc3dmc_decode.c, decode_array).  Seen by ASan: run this with
# a sanitize build's W3DC_BIN (a release replay may pass silently).
t_check "F6: the mode-6 integer attribute stream replays clean" \
    "$W3DC_BIN/replay_sc3dmc" "$here/inputs/f6_surf_normals_int_attribute.s3d"

t_summary findings
    exit 0
fi
srv_content
srv_config '"limits": {"timeout_s": 3}'
srv_start || { t_fail "server starts"; # F3: the idle timeout restarts with every byte, so a client that sends
# its headers a byte a second holds its connection as long as it likes;
# 1024 of them (limits.connections) lock everyone else out.
srv_start
out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 20 --seconds 12 --interval 1)
echo "     $out"
t_check "F3: 20 slow-loris connections ended by the server within 12 s (timeout_s 3)" \
    test "$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['closed_by_server'])" "$out")" = 20
srv_stop

# F5: an HTTP/1.1 request without Host is served (RFC 9112 §3.2: a
# server MUST answer 400).
srv_start
line=$(printf 'GET /healthz HTTP/1.1\r\n\r\n' | timeout 5 curl -s telnet://127.0.0.1:$port 2>/dev/null | head -n 1 | tr -d '\r')
t_check "F5: HTTP/1.1 without Host refused with 400 (got '$line')" test "${line:9:3}" = 400
srv_stop

# F6: an SC3DMC integer attribute array with the surface-normal
# prediction (mode 6) gets its cube-face symbols written into the third
# slot of each element, past the end of an array of dimension < 3
# (decoders/sc3dmc_decode.c, decode_array).  Seen by ASan: run this with
# a sanitize build's W3DC_BIN (a release replay may pass silently).
t_check "F6: the mode-6 integer attribute stream replays clean" \
    "$W3DC_BIN/replay_sc3dmc" "$here/inputs/f6_surf_normals_int_attribute.s3d"

t_summary findings; exit 1; }

# F1: a query of 16 arguments whose decoded form (names, values and their
# NULs) outgrows req->query writes past it, over the header pointers that
# follow: one 1023-byte GET crashes the server.
q=$(python3 -c "print('&'.join(['a' * 62] * 15 + ['a' * 76]))")
code=$(curl -s -m 5 -o /dev/null -w '%{http_code}' "$B/?$q")
t_check "F1: a 16-argument query that fills the target is answered ($code)" test "$code" != 000
sleep 0.5  # a crash takes a moment to be seen
t_check "F1: the server survives it" srv_alive
srv_alive || srv_start

# F2: a disk cache that cannot be written is not logged: the operator
# never learns that every restart decodes everything again.
srv_stop
: >"$tmp/cache-file"
: >"$tmp/server.err"
srv_start "$tmp/cache-file"
curl -s -m 10 -o /dev/null "$B/objects/grid/grid.s3d?repr=decoded"
curl -s -m 10 -o /dev/null "$B/objects/grid/grid.s3d?repr=decoded&again=1"
t_check "F2: a cache write that fails is logged once" test "$(grep -ci cache "$tmp/server.err")" = 1
srv_stop

# F3: the idle timeout restarts with every byte, so a client that sends
# its headers a byte a second holds its connection as long as it likes;
# 1024 of them (limits.connections) lock everyone else out.
srv_start
out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 20 --seconds 12 --interval 1)
echo "     $out"
t_check "F3: 20 slow-loris connections ended by the server within 12 s (timeout_s 3)" \
    test "$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['closed_by_server'])" "$out")" = 20
srv_stop

# F5: an HTTP/1.1 request without Host is served (RFC 9112 §3.2: a
# server MUST answer 400).
srv_start
line=$(printf 'GET /healthz HTTP/1.1\r\n\r\n' | timeout 5 curl -s telnet://127.0.0.1:$port 2>/dev/null | head -n 1 | tr -d '\r')
t_check "F5: HTTP/1.1 without Host refused with 400 (got '$line')" test "${line:9:3}" = 400
srv_stop

# F6: an SC3DMC integer attribute array with the surface-normal
# prediction (mode 6) gets its cube-face symbols written into the third
# slot of each element, past the end of an array of dimension < 3
# (decoders/sc3dmc_decode.c, decode_array).  Seen by ASan: run this with
# a sanitize build's W3DC_BIN (a release replay may pass silently).
t_check "F6: the mode-6 integer attribute stream replays clean" \
    "$W3DC_BIN/replay_sc3dmc" "$here/inputs/f6_surf_normals_int_attribute.s3d"

t_summary findings
