# Sourced by tests/nginx/run.sh: live streams across the two instances,
# shared through the suite's redis-server (live.redis), all through nginx
# with the shipped config, whose round robin sends a publisher's requests
# and the viewers to either instance.
#
#   - `w3dc live` publishes through nginx and exits 0; 20 viewers through
#     nginx each receive the header and every frame from their join on (one
#     run of consecutive frames from an I-frame to the last frame sent,
#     bba_frames.py check); both instances list the clip while live; the
#     recording is written by one instance and holds every frame sent;
#   - kill -9 of an instance mid-stream: its viewers' responses are cut, a
#     viewer that reconnects through nginx continues from the latest
#     I-frame, and the publisher's requests go to the other instance;
#   - kill -9 of Redis mid-stream: the viewers' responses end cleanly,
#     /healthz says live is unavailable, the publisher is answered 503 and
#     retries; Redis back (empty), the publisher starts the stream again
#     and exits 0;
#   - the viewer in Chromium through nginx (tests/browser/live.mjs), its
#     requests on either instance: it gets ready, frames arrive and move
#     the pose, it says when the stream ended and resumes when it is back.
# Uses $B, $p1, $p2, $srv1, $srv2, $content, $tmp, $W3DC, $LIVE_TOKEN,
# redis_up and instance from run.sh.
frames_py="python3 $root/tests/live/bba_frames.py"
pkg=$content/CesiumMan/CesiumMan.json
clip=$(ls "$content"/CesiumMan/*.bba | head -n 1)
clipname=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["object"]["shapes"][0]["animation"]["bba_streams"][0]["name"])' "$pkg")
mkdir -p "$tmp/frames"
nframes=$($frames_py split "$clip" "$tmp/frames" >/dev/null && ls "$tmp/frames" | grep -c '^[0-9]')
L=/live/CesiumMan/$clipname
rec=$tmp/recordings/CesiumMan/$clipname-live.bba

health_live() { curl -s "http://127.0.0.1:$1/healthz" | python3 -c 'import json,sys; print(json.load(sys.stdin)["live"])'; }
t_check "live: both instances reach Redis (/healthz live: $(health_live "$p1") $(health_live "$p2"))" \
    test "$(health_live "$p1") $(health_live "$p2")" = "ok ok"
# listed_on PORT: the clip is in that instance's manifest "live" list.
listed_on() {
    curl -s "http://127.0.0.1:$1/api/objects/CesiumMan/manifest?decoders=sc3dmc,anm,bba&webgl=2" |
        python3 -c 'import json,sys; sys.exit(sys.argv[1] not in json.load(sys.stdin)["live"])' "$clipname"
}
both_list() { listed_on "$p1" && listed_on "$p2"; }
# frames_sent LOG: what `w3dc live` says it sent.
frames_sent() { grep -oE '[0-9]+ frames sent' "$1" | cut -d' ' -f1; }
# ends_at_last CHECK_LOG CAPTURE SENT [RUNS]: the capture is at most RUNS
# (1) runs, each from an I-frame (bba_frames.py check), and its last frame
# is the last of the SENT frames of the looped clip.
ends_at_last() {
    local line runs last
    line=$(grep -F "$2 " "$1") || return 1
    runs=$(grep -oE 'runs=[0-9]+' <<<"$line" | cut -d= -f2)
    last=$(grep -oE 'last=[0-9]+' <<<"$line" | cut -d= -f2)
    [ "$runs" -ge 1 ] && [ "$runs" -le "${4:-1}" ] && [ "$last" = $((($3 - 1) % nframes)) ]
}

# ---- one publisher and 20 viewers, all through nginx
"$W3DC" live "$pkg" --clip "$clipname" --url "$B" --token "$LIVE_TOKEN" --loop --seconds 6 \
    2>"$tmp/pub1.log" & pub=$!
for _ in $(seq 100); do both_list && break; sleep 0.1; done
t_check "live: the manifests of both instances list the clip" both_list
viewers=()
for v in $(seq 20); do curl -sN -o "$tmp/lv$v.bba" "$B$L" & viewers+=($!); done
wait "$pub"
rc=$?
t_check "live: w3dc live through nginx exits 0 ($(tail -n 1 "$tmp/pub1.log"))" test $rc = 0
t_check "live: the 20 viewers' responses ended cleanly" t_wait_all "${viewers[@]}"
sent=$(frames_sent "$tmp/pub1.log")
$frames_py check "$clip" "$tmp"/lv*.bba >"$tmp/lcheck.log" 2>&1
ok=1
for v in $(seq 20); do ends_at_last "$tmp/lcheck.log" "$tmp/lv$v.bba" "${sent:-0}" || ok=0; done
t_check "live: each viewer received the header and every frame from its join on, to the last of the ${sent:-?} sent" test $ok = 1
[ $ok = 1 ] || head -n 3 "$tmp/lcheck.log" "$tmp/pub1.log"
ok=1
for v in 1 2 3; do "$W3DC" decode "$tmp/lv$v.bba" >/dev/null 2>&1 || ok=0; done
t_check "live: their bytes decode as BBA streams (w3dc decode, three of them)" test $ok = 1
for _ in $(seq 50); do [ -f "$rec" ] && break; sleep 0.1; done
mkdir -p "$tmp/recframes"
recorded=$($frames_py split "$rec" "$tmp/recframes" >/dev/null 2>&1 && ls "$tmp/recframes" | grep -c '^[0-9]')
$frames_py check "$clip" "$rec" >"$tmp/reccheck.log" 2>&1
t_check "live: the recording holds the ${sent:-?} frames sent, from the first ($(cat "$tmp/reccheck.log"))" \
    bash -c "[ '${recorded:-0}' = '${sent:-x}' ] && grep -q 'runs=1 first=0' '$tmp/reccheck.log'"
t_check "live: one instance wrote it" test "$(cat "$tmp"/w3dc[12].err | grep -c "live CesiumMan/$clipname: recorded")" = 1
rm -f "$rec"

# ---- kill -9 of an instance mid-stream
"$W3DC" live "$pkg" --clip "$clipname" --url "$B" --token "$LIVE_TOKEN" --loop --seconds 6 \
    2>"$tmp/pub2.log" & pub=$!
for _ in $(seq 100); do both_list && break; sleep 0.1; done
curl -sN -o "$tmp/cut.bba" "http://127.0.0.1:$p2$L" & cut=$!
sleep 1
kill -9 "$srv2"
wait "$srv2" 2>/dev/null
wait "$cut"
rc=$?
t_check "kill -9 of an instance: its viewer's response is cut (curl exit $rc)" test $rc != 0
curl -sN -o "$tmp/again.bba" "$B$L" & again=$!
wait "$pub"
rc=$?
t_check "kill -9 of an instance: the publisher went on through the other and exits 0 ($(tail -n 1 "$tmp/pub2.log"))" test $rc = 0
wait "$again"
$frames_py check "$clip" "$tmp/again.bba" >"$tmp/again.log" 2>&1
# The POST that the killed instance was taking may or may not have reached
# Redis when the publisher sends it again through the other (it cannot tell:
# frames carry no sequence number), which can make the viewers skip once to
# the next I-frame (seen once in the clean-clone runs), so one skip is
# allowed here.
t_check "kill -9 of an instance: a viewer reconnecting through nginx continues from the latest I-frame to the end, at most one skip to an I-frame ($(cat "$tmp/again.log"))" \
    ends_at_last "$tmp/again.log" "$tmp/again.bba" "$(frames_sent "$tmp/pub2.log")" 2
instance 2
t_wait_healthz "http://127.0.0.1:$p2" "$srv2" || t_fail "instance 2 starts again"

# ---- kill -9 of Redis mid-stream, then Redis back (empty)
"$W3DC" live "$pkg" --clip "$clipname" --url "$B" --token "$LIVE_TOKEN" --loop --seconds 12 \
    2>"$tmp/pub3.log" & pub=$!
for _ in $(seq 100); do both_list && break; sleep 0.1; done
pids=()
for v in 1 2 3 4; do curl -sN -o "$tmp/rv$v.bba" "$B$L" & pids+=($!); done
sleep 1
kill -9 "$redis_pid"
wait "$redis_pid" 2>/dev/null
t_check "kill -9 of Redis: the viewers' responses ended cleanly" t_wait_all "${pids[@]}"
for _ in $(seq 30); do [ "$(health_live "$p1") $(health_live "$p2")" = "unavailable unavailable" ] && break; sleep 0.1; done
t_check "kill -9 of Redis: /healthz says live is unavailable on both instances" \
    test "$(health_live "$p1") $(health_live "$p2")" = "unavailable unavailable"
code=$(curl -s -o "$tmp/down.json" -w '%{http_code}' "$B$L")
t_check "kill -9 of Redis: a viewer is answered 503 with a message ($(cat "$tmp/down.json"))" \
    bash -c "[ $code = 503 ] && grep -q 'Redis' '$tmp/down.json'"
fetch "$B/objects/cube/cube.s3d"
t_check "kill -9 of Redis: everything else serves" test "$code" = 200
redis_up
wait "$pub"
rc=$?
t_check "Redis back: the publisher retried with backoff, started again and exits 0 ($(tail -n 1 "$tmp/pub3.log"))" \
    bash -c "[ $rc = 0 ] && grep -q 'again in' '$tmp/pub3.log' && grep -q 'starting the stream again' '$tmp/pub3.log'"
t_check "Redis back: /healthz says live is ok" test "$(health_live "$p1") $(health_live "$p2")" = "ok ok"
rm -f "$rec"

# ---- the viewer in Chromium, through nginx
if [ -x "${CHROMIUM:=/usr/bin/chromium}" ] && [ -d "$root/tests/browser/node_modules/playwright-core" ]; then
    t_cases "live: the browser through nginx" "$tmp/browser-live.out" env W3DC_URL="$B" W3DC="$W3DC" \
        W3DC_LIVE_TOKEN="$LIVE_TOKEN" W3DC_PACKAGE="$pkg" CHROMIUM="$CHROMIUM" node "$root/tests/browser/live.mjs"
else
    t_skip "live: the browser through nginx: no Chromium at $CHROMIUM or no playwright-core (run: make deps)"
fi
rm -f "$rec"
