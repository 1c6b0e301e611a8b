#!/usr/bin/env bash
# The live suite: /live/{id}/{clip} on the real w3dc-server (docs/HTTP.md
# "Streaming"), with CesiumMan packed by `w3dc pack` from ../shared.
#
#   - publisher token: none or a wrong one is 401, and nothing starts;
#   - frame by frame with curl: a malformed frame is 400 and the stream goes
#     on (the next P-frame is taken); a viewer from the start receives the
#     whole clip, a late joiner the header and the frames from the latest
#     I-frame; the recording after DELETE is the header and every frame;
#   - www/js/live.js in Node decodes the frames from the fetch body's
#     ReadableStream as they come;
#   - `w3dc live` with 50 viewers joining while it runs (then ~9 s) and one
#     that stalls: every capture is the header then runs of consecutive
#     frames, each run starting at an I-frame (bba_frames.py check) and
#     nine of them and the stalled one decode with the C decoder (w3dc
#     decode: the slowest part on a busy machine); the stalled viewer was
#     skipped forward; the publisher's end finishes every response;
#   - while live, the clip is in the catalog's and the manifest's "live";
#   - the recording becomes clip {clip}-live of the package (catalog,
#     manifest, raw file);
#   - a publisher that sends nothing for live.idle_s (10 s) has its
#     stream ended: its viewer's response finishes, the recording is kept;
#   - SIGHUP applies a new live.token;
#   - /metrics has the live series; SIGTERM ends a live stream's viewers.
#
#   W3DC_SERVER=path/to/w3dc-server overrides the server binary (sanitizers).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
SERVER=${W3DC_SERVER:-$W3DC_BIN/w3dc-server}
W3DC=$W3DC_BIN/w3dc
frames_py="python3 $here/bba_frames.py"
gltf=${W3DC_SHARED:-}/content/CesiumMan/glTF/CesiumMan.gltf

if ! t_have_shared || [ ! -f "$gltf" ]; then
    t_skip "live: ../shared/content/CesiumMan is absent"
    t_summary live
    exit
fi
if ! command -v python3 >/dev/null || ! command -v curl >/dev/null; then
    t_skip "live: needs python3 and curl"
    t_summary live
    exit
fi

t_tmpdir live
tmp=$t_tmp

mkdir -p "$tmp/content" "$tmp/f"
if ! "$W3DC" pack "$gltf" -o "$tmp/content/CesiumMan" --name CesiumMan >"$tmp/pack.log" 2>&1; then
    t_fail "live: w3dc pack CesiumMan ($(tail -n 1 "$tmp/pack.log"))"
    t_summary live
    exit 1
fi
pkg=$tmp/content/CesiumMan/CesiumMan.json

# A clip the package does not have: refused before any request, and the
# message names the package's clips (read here from its JSON).
clips=$(python3 -c 'import json, sys; print(", ".join(b["name"] for s in json.load(open(sys.argv[1]))["object"]["shapes"] for b in s.get("animation", {}).get("bba_streams", [])))' "$pkg")
if "$W3DC" live "$pkg" --clip NOPE --url http://127.0.0.1:9 --token x >/dev/null 2>"$tmp/nope.err"; then
    t_fail "w3dc live --clip NOPE: published"
else
    t_check "w3dc live --clip NOPE lists the clips there are: $(cat "$tmp/nope.err")" \
        grep -qx "w3dc live: $pkg: no clip named NOPE; its clips: $clips" "$tmp/nope.err"
fi
clip=$(ls "$tmp"/content/CesiumMan/*.bba | head -n 1)
iframes=$($frames_py split "$clip" "$tmp/f")
nframes=$(ls "$tmp/f" | grep -c '^[0-9]')
clipname=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["object"]["shapes"][0]["animation"]["bba_streams"][0]["name"])' "$pkg")

port=$(t_free_port)
B=http://127.0.0.1:$port
L=$B/live/CesiumMan/$clipname
TOKEN=live-suite-token
# A small window, so that the stalled viewer falls out of it quickly (its
# socket buffers hold a few hundred frames first), and frames fast enough.
recs=$tmp/recordings/CesiumMan  # live.record_dir: not the content folder
echo "{\"live\": {\"token\": \"$TOKEN\", \"window\": 16, \"fps\": 1000, \"record_dir\": \"$tmp/recordings\"}}" >"$tmp/w3dc.json"
t_spawn "$SERVER" --config "$tmp/w3dc.json" --content "$tmp/content" \
    --listen "127.0.0.1:$port" >"$tmp/server.log" 2>&1
server_pid=$t_pid
t_wait_healthz "$B" "$server_pid" || t_fail "the server starts: $(tail -n 2 "$tmp/server.log")"

# post BODY_FILE [TOKEN [URL]]: prints the status of a POST to the stream
# (URL: $L).
post() { curl -s -o "$tmp/answer" -w '%{http_code}' -X POST --data-binary "@$1" \
             ${2:+-H "Authorization: Bearer $2"} "${3:-$L}"; }
listing() { curl -s "$B/live/"; }
# viewers_are N: the clip under test is live with N viewers (grep, not a
# JSON parser: the polls must stay cheap on a busy machine).
viewers_are() { listing | grep -qE "\"clip\":\"$clipname\",[^}]*\"viewers\":$1[,}]"; }
decodes() { "$W3DC" decode "$1" >/dev/null 2>&1; }

# ---- tokens
t_check "401 without a token" test "$(post "$tmp/f/header")" = 401
t_check "401 with a wrong token" test "$(post "$tmp/f/header" wrong-token)" = 401
t_check "nothing started without the token" test "$(listing)" = '{"streams":[]}'
t_check "404 for a viewer of a stream that is not live" \
    test "$(curl -s -o /dev/null -w '%{http_code}' "$L")" = 404
# GET /live/ stays JSON with many streams of the longest names (63 bytes).
long=$(printf 'c%.0s' $(seq 61))
ok=1
for i in $(seq 10 21); do [ "$(post "$tmp/f/header" $TOKEN "$B/live/CesiumMan/$long$i")" = 201 ] || ok=0; done
t_check "twelve streams of 63-byte names start" test $ok = 1
long_streams() { listing | python3 -c 'import json,sys; print(len([s for s in json.load(sys.stdin)["streams"] if len(s["clip"]) == 63]))'; }
t_check "GET /live/ lists them as JSON" test "$(long_streams)" = 12
for i in $(seq 10 21); do curl -s -o /dev/null -X DELETE -H "Authorization: Bearer $TOKEN" "$B/live/CesiumMan/$long$i"; done
rm -f "$recs/$long"*-live.bba
t_check "they end" test "$(long_streams)" = 0

# live_in DOC: the "live" clips of CesiumMan in the catalog (DOC=catalog)
# or its manifest (DOC=manifest), one per line.
live_in() {
    if [ "$1" = catalog ]; then
        curl -s "$B/api/objects" | python3 -c 'import json,sys; print("\n".join(*[o["live"] for o in json.load(sys.stdin)["objects"] if o["id"]=="CesiumMan"]))'
    else
        curl -s "$B/api/objects/CesiumMan/manifest?decoders=sc3dmc,anm,bba&webgl=2" | python3 -c 'import json,sys; print("\n".join(json.load(sys.stdin)["live"]))'
    fi
}

# ---- frame by frame
t_check "not live: the catalog and the manifest list no live clip" test -z "$(live_in catalog)$(live_in manifest)"
t_check "201 for the header" test "$(post "$tmp/f/header" $TOKEN)" = 201
t_check "live: the catalog lists the clip" test "$(live_in catalog)" = "$clipname"
t_check "live: the manifest lists the clip" test "$(live_in manifest)" = "$clipname"
curl -sN -o "$tmp/early.bba" "$L" & early=$!
js=
if command -v node >/dev/null; then
    node "$here/js_viewer.mjs" "$L" >"$tmp/js.log" 2>&1 & js=$!
fi
for _ in $(seq 100); do viewers_are "$([ -n "$js" ] && echo 2 || echo 1)" && break; sleep 0.05; done
last_i=$(tr ' ' '\n' <<<"$iframes" | tail -n 1)
half=$((last_i + 3))  # a few frames past the last I-frame
[ "$half" -lt "$nframes" ] || half=$((nframes - 1))
ok=1
for i in $(seq 0 $((half - 1))); do [ "$(post "$tmp/f/$(printf %03d "$i")" $TOKEN)" = 204 ] || ok=0; done
t_check "204 for each of the first $half frames" test $ok = 1
next=$tmp/f/$(printf %03d "$half")
# numUpdatedBones (bytes 7-8, BBA.md §5.3) far over the bone count.
python3 -c 'import sys; b=bytearray(open(sys.argv[1],"rb").read()); b[7:9]=b"\xff\xff"; open(sys.argv[2],"wb").write(b)' \
    "$next" "$tmp/bad"
t_check "400 for a malformed frame" test "$(post "$tmp/bad" $TOKEN)" = 400
head -c 3 "$next" >"$tmp/cut"
t_check "400 for a cut frame" test "$(post "$tmp/cut" $TOKEN)" = 400
t_check "409 for a second header while live" test "$(post "$tmp/f/header" $TOKEN)" = 409
t_check "the stream goes on: the next P-frame is taken" test "$(post "$next" $TOKEN)" = 204
curl -sN -o "$tmp/late.bba" "$L" & late=$!
for _ in $(seq 100); do viewers_are "$([ -n "$js" ] && echo 3 || echo 2)" && break; sleep 0.05; done
ok=1
for i in $(seq $((half + 1)) $((nframes - 1))); do [ "$(post "$tmp/f/$(printf %03d "$i")" $TOKEN)" = 204 ] || ok=0; done
t_check "204 for the rest of the clip" test $ok = 1
code=$(curl -s -o "$tmp/answer" -w '%{http_code}' -X DELETE -H "Authorization: Bearer $TOKEN" "$L")
t_check "DELETE ends the stream (200)" test "$code" = 200
t_check "ended: the catalog and the manifest list no live clip" test -z "$(live_in catalog)$(live_in manifest)"
wait "$early" && wait "$late"
t_check "the viewers' responses ended cleanly" test $? = 0
cat "$tmp/f/header" "$tmp"/f/[0-9]* >"$tmp/whole"
t_check "a viewer from the start received the whole clip" cmp -s "$tmp/early.bba" "$tmp/whole"
if [ -n "$js" ]; then
    wait "$js"
    t_check "www/js/live.js decoded the $nframes frames as they came ($(cat "$tmp/js.log"))" \
        test "$(cat "$tmp/js.log")" = "frames=$nframes first=I"
else
    t_skip "www/js/live.js: node is absent"
fi
cat "$tmp/f/header" $(for i in $(seq "$last_i" $((nframes - 1))); do echo "$tmp/f/$(printf %03d "$i")"; done) >"$tmp/from_i"
t_check "a late joiner starts at the latest I-frame ($last_i)" cmp -s "$tmp/late.bba" "$tmp/from_i"
rec=$recs/$clipname-live.bba
t_check "the recording is the header and every frame" cmp -s "$rec" "$tmp/whole"
t_check "the recording decodes" decodes "$rec"
t_check "no temporary file is left" test -z "$(ls -A "$recs/.tmp")"
t_check "nothing was written into the content folder" test -z "$(ls "$tmp/content/CesiumMan" | grep -- -live)"
# The recording is a clip of the package from then on (the folder watch
# rebuilds the catalog): "{clip}-live" in the catalog and the manifest.
recorded_clip() { curl -s "$B/api/objects" | python3 -c 'import json,sys; o=[o for o in json.load(sys.stdin)["objects"] if o["id"]=="CesiumMan"][0]; sys.exit(sys.argv[1] not in o["clips"])' "$1"; }
for _ in $(seq 100); do recorded_clip "$clipname-live" && break; sleep 0.1; done
t_check "the recording is listed in the catalog as clip $clipname-live" recorded_clip "$clipname-live"
url=$(curl -s "$B/api/objects/CesiumMan/manifest?decoders=sc3dmc,anm,bba&webgl=2" | python3 -c '
import json, sys
clips = json.load(sys.stdin)["shapes"][0]["clips"]
print(" ".join(c["url"] for c in clips if c["name"] == sys.argv[1]))' "$clipname-live")
t_check "... and in the manifest (${url:-absent}), served as recorded" cmp -s <(curl -s "$B${url:-/none}") "$rec"

# ---- a publisher that goes silent (checked after the next part, which
# lasts longer than live.idle_s's 10 s): its stream ends as by DELETE
S=$B/live/CesiumMan/silent
t_check "201 for the header of a stream whose publisher will vanish" test "$(post "$tmp/f/header" $TOKEN "$S")" = 201
curl -sN -o "$tmp/silent.bba" "$S" & silent=$!
for i in 0 1 2; do post "$tmp/f/$(printf %03d $i)" $TOKEN "$S" >/dev/null; done

# ---- the publisher, 50 viewers and a stalled one
"$W3DC" live "$pkg" --clip "$clipname" --url "$B" --token $TOKEN --loop --seconds 120 --fps 250 \
    2>"$tmp/publisher.log" & publisher=$!
for _ in $(seq 100); do listing | grep -q "\"$clipname\"" && break; sleep 0.05; done
python3 "$here/bba_frames.py" stall 127.0.0.1 "$port" "/live/CesiumMan/$clipname" "$tmp/release" "$tmp/stalled.bba" &
stalled=$!
pids=()
for v in $(seq 50); do
    curl -sN -o "$tmp/v$v.bba" "$L" & pids+=($!)
done
for _ in $(seq 300); do viewers_are 51 && break; sleep 0.1; done
t_check "51 viewers joined while the publisher runs" viewers_are 51
# The stalled viewer reads nothing while 2000 frames are published (about
# 8 s at 250 frames/s; longer on a busy machine): many times what its
# socket buffers and the 16-frame window hold, so it must be skipped.
stream_frames() { listing | python3 -c 'import json,sys; print(sum(s["frames"] for s in json.load(sys.stdin)["streams"] if s["clip"] == sys.argv[1]))' "$clipname"; }
f0=$(stream_frames)
for _ in $(seq 600); do [ "$(stream_frames)" -ge $((f0 + 2000)) ] && break; sleep 0.1; done
touch "$tmp/release"
sleep 1
kill -TERM "$publisher"  # it ends the stream (DELETE) and exits
wait "$publisher"
rc=$?
t_check "w3dc live: every frame taken ($(tail -n 1 "$tmp/publisher.log"))" test $rc = 0
t_check "the publisher's end finished the 50 responses" t_wait_all "${pids[@]}"
wait "$stalled"
rc=$?
t_check "the stalled viewer's response finished" test $rc = 0
if $frames_py check "$clip" "$tmp"/v*.bba "$tmp/stalled.bba" >"$tmp/check.log"; then
    t_pass "every viewer received the header and frames in order, from an I-frame on"
else
    t_fail "viewers' frames: $(grep -v frames= "$tmp/check.log" | head -n 3)"
fi
ok=1
for f in "$tmp"/v[0-9].bba "$tmp/stalled.bba"; do decodes "$f" || ok=0; done
t_check "nine captures and the stalled one decode with the C decoder" test $ok = 1
runs=$(grep stalled.bba "$tmp/check.log" | grep -oE 'runs=[0-9]+' | cut -d= -f2)
got=$(grep stalled.bba "$tmp/check.log" | grep -oE 'frames=[0-9]+' | cut -d= -f2)
sent=$(grep -oE '[0-9]+ frames sent' "$tmp/publisher.log" | cut -d' ' -f1)
# Skipped: a second run from an I-frame, or, when the skip lands where the
# looped clip happens to continue (or before the first frame reached it),
# fewer frames than were sent after it stalled (it joined before f0).
t_check "the stalled viewer was skipped to an I-frame (runs=${runs:-?}, ${got:-?} frames of the $((${sent:-0} - f0)) sent after it stalled)" \
    test "${runs:-0}" -ge 2 -o "${got:-999999999}" -lt $((${sent:-0} - f0))
mkdir -p "$tmp/r"; recorded=$($frames_py split "$rec" "$tmp/r" >/dev/null && ls "$tmp/r" | grep -c "^[0-9]")
t_check "the recording holds the $sent frames sent" test "${recorded:-0}" = "${sent:-x}"

for _ in $(seq 150); do kill -0 "$silent" 2>/dev/null || break; sleep 0.1; done
kill "$silent" 2>/dev/null  # still open 15 s on: the stream did not end
wait "$silent"
t_check "a silent publisher's stream ends: the viewer's response finished cleanly" test $? = 0
t_check "... after the header and the frames it sent" \
    cmp -s "$tmp/silent.bba" <(cat "$tmp/f/header" "$tmp/f/000" "$tmp/f/001" "$tmp/f/002")
t_check "... it is no longer listed" test -z "$(listing | grep '"silent"')"
t_check "... and its recording is in place" cmp -s "$recs/silent-live.bba" "$tmp/silent.bba"

metrics=$(curl -s "$B/metrics")
drops=$(grep -E '^w3dc_live_drops_total ' <<<"$metrics" | cut -d' ' -f2)
t_check "/metrics: live frames, viewers and drops ($(grep -E '^w3dc_live_(viewers|drops_total) ' <<<"$metrics" | tr '\n' ' '))" \
    test -n "$(grep -E '^w3dc_live_frames_total [1-9]' <<<"$metrics")" -a \
         -n "$(grep -E '^w3dc_live_viewers 0$' <<<"$metrics")" -a "${drops:-0}" -ge 1

# ---- a new token on SIGHUP (live.token of the reloaded configuration)
sed -i "s/$TOKEN/rotated-$TOKEN/" "$tmp/w3dc.json"
kill -HUP "$server_pid"
for _ in $(seq 100); do grep -q 'SIGHUP: configuration' "$tmp/server.log" && break; sleep 0.05; done
t_check "SIGHUP: the old token is 401" test "$(post "$tmp/f/header" $TOKEN)" = 401
TOKEN=rotated-$TOKEN

# ---- SIGTERM while live
t_check "SIGHUP: the new token starts a stream (201)" test "$(post "$tmp/f/header" $TOKEN)" = 201
post "$tmp/f/000" $TOKEN >/dev/null
curl -sN -o "$tmp/term.bba" "$L" & viewer=$!
for _ in $(seq 100); do viewers_are 1 && break; sleep 0.05; done
t_stop "$server_pid"
t_check "SIGTERM: the server stops (exit $t_rc)" test "$t_rc" = 0
wait "$viewer"
t_check "SIGTERM: the live viewer's response ended cleanly" \
    cmp -s "$tmp/term.bba" <(cat "$tmp/f/header" "$tmp/f/000")
if grep -E 'ERROR|Sanitizer|runtime error' "$tmp/server.log" >/dev/null; then
    t_fail "server log: $(grep -E 'ERROR|Sanitizer|runtime error' "$tmp/server.log" | head -n 2)"
fi

t_summary live
