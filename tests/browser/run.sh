#!/usr/bin/env bash
# Suite "browser": the viewer in headless Chromium (SwiftShader GPU) against
# the real w3dc-server, with packages built by `w3dc pack` from
# ../shared/content in a temporary folder.  Cases: tests/browser/viewer.mjs,
# W3DCLoader in a three.js page: tests/browser/three.mjs,
# live clips (a `w3dc live` publisher): tests/browser/live.mjs,
# progressive playback of a large clip: tests/browser/progressive.mjs, and
# <w3dc-model> in a page of another origin: tests/browser/embed.mjs.
# Screenshots go to build/test-logs/browser/.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
. "$root/tests/lib.sh"
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
: "${CHROMIUM:=/usr/bin/chromium}"
export CHROMIUM

finish() { t_summary browser; exit $?; }
skip_all() { t_skip "browser: $*"; finish; }

[ -x "$CHROMIUM" ] || skip_all "no Chromium at $CHROMIUM"
command -v node >/dev/null || skip_all "no node"
[ -d "$here/node_modules/playwright-core" ] || skip_all "no playwright-core (run: make deps)"
[ -x "$W3DC_BIN/w3dc-server" ] || skip_all "no $W3DC_BIN/w3dc-server"
t_have_shared || skip_all "no ../shared (W3DC_SHARED=$W3DC_SHARED): nothing to pack"

t_tmpdir browser
work=$t_tmp
shots=$root/build/test-logs/browser
mkdir -p "$shots" "$work/content" "$work/cache"

# The objects: a skinned, animated character and a static multi-material
# model, packed now (the browser tests need real packages).
objects=
pack() {  # pack ID KIND SOURCE
    if [ ! -f "$W3DC_SHARED/$3" ]; then
        t_skip "pack $1: no $W3DC_SHARED/$3"
    elif "$W3DC_BIN/w3dc" pack "$W3DC_SHARED/$3" -o "$work/content/$1" --name "$1" >"$work/pack-$1.log" 2>&1; then
        objects="$objects $1:$2"
    else
        t_fail "pack $1: $(tail -n 1 "$work/pack-$1.log")"
    fi
}
if "$W3DC_BIN/w3dc" pack --help >/dev/null 2>&1; then
    pack CesiumMan skinned content/CesiumMan/glTF/CesiumMan.gltf
    pack CesiumMilkTruck static content/static/CesiumMilkTruck/CesiumMilkTruck.gltf
else
    t_skip "browser objects: no 'w3dc pack' in $W3DC_BIN"
fi
[ -n "$objects" ] || finish
# A large packaged animation for progressive.mjs: CesiumMan's clip 100 times
# over (4900 frames, 421 KiB).
long=
if [ -f "$work/content/CesiumMan/CesiumMan.json" ]; then
    if node "$here/longclip.mjs" "$work/content/CesiumMan" "$work/content/CesiumManLong" 100 >"$work/longclip.log" 2>&1; then
        long=CesiumManLong
    else
        t_fail "browser: longclip.mjs: $(tail -n 1 "$work/longclip.log")"
    fi
fi

port=$(t_free_port)
live_token=browser-live-token
# three.mjs and embed.mjs serve their pages, one after the other, on
# page_port: the origin cors.origins grants.
page_port=$(t_free_port)
while [ "$page_port" = "$port" ]; do page_port=$(t_free_port); done
echo "{\"live\": {\"token\": \"$live_token\", \"record_dir\": \"$work/recordings\"}, \"cors\": {\"origins\": [\"http://127.0.0.1:$page_port\"]}}" >"$work/w3dc.json"
# From the project's folder: the viewer is its www/.
t_spawn env -C "$root" "$W3DC_BIN/w3dc-server" --config "$work/w3dc.json" \
    --listen "127.0.0.1:$port" --content "$work/content" --cache "$work/cache" --log-level warn \
    >"$work/server.log" 2>&1
server_pid=$t_pid
if ! t_wait_healthz "http://127.0.0.1:$port" "$server_pid"; then
    t_fail "browser: w3dc-server did not start: $(tail -n 3 "$work/server.log")"
    finish
fi

# `w3dc pose PACKAGE --time T` prints the skinned positions the tests
# compare with the viewer's CPU mirror; without it those cases skip.
pose=
if "$W3DC_BIN/w3dc" pose --help >/dev/null 2>&1; then
    pose="\"$W3DC_BIN/w3dc\" pose \"$work/content/\$1/\$1.json\" --time \"\$2\""
fi

# cases SCRIPT [ENV=VALUE...]: runs node SCRIPT and counts its ok/FAIL/skip lines.
cases() {
    local script=$1
    shift
    t_cases "browser: $script" "$work/$script.out" env "$@" node "$here/$script"
}
cases viewer.mjs W3DC_URL="http://127.0.0.1:$port" W3DC_SHOTS="$shots" W3DC_OBJECTS="$objects" W3DC_POSE="$pose"
# W3DCLoader in a three.js r170 page (three.mjs).
if [ -d "$here/node_modules/three" ]; then
    cases three.mjs W3DC_URL="http://127.0.0.1:$port" W3DC_PAGE_PORT=$page_port W3DC_SHOTS="$shots" \
        W3DC_OBJECTS="$objects" W3DC_POSE="$pose"
else
    t_skip "browser three: no three.js in tests/browser/node_modules (run: make deps)"
fi
# Live clips (live.mjs): a `w3dc live` publisher on this server.
if [ -f "$work/content/CesiumMan/CesiumMan.json" ]; then
    cases live.mjs W3DC_URL="http://127.0.0.1:$port" W3DC="$W3DC_BIN/w3dc" W3DC_LIVE_TOKEN=$live_token \
        W3DC_PACKAGE="$work/content/CesiumMan/CesiumMan.json"
else
    t_skip "browser live: no CesiumMan package"
fi
# Progressive playback (progressive.mjs): the long clip through a slow proxy.
if [ -n "$long" ]; then
    cases progressive.mjs W3DC_URL="http://127.0.0.1:$port" W3DC_OBJECT=$long W3DC_DECODE=client
    cases progressive.mjs W3DC_URL="http://127.0.0.1:$port" W3DC_OBJECT=$long W3DC_DECODE=server
else
    t_skip "browser progressive: no CesiumMan package"
fi
# <w3dc-model> (embed.mjs): a skinned and a static object in someone's page.
skinned_id=$(echo "$objects" | tr ' ' '\n' | sed -n 's/:skinned$//p' | head -n 1)
static_id=$(echo "$objects" | tr ' ' '\n' | sed -n 's/:static$//p' | head -n 1)
if [ -n "$skinned_id" ] && [ -n "$static_id" ]; then
    cases embed.mjs W3DC_URL="http://127.0.0.1:$port" W3DC_PAGE_PORT=$page_port W3DC_SHOTS="$shots" \
        W3DC_SKINNED=$skinned_id W3DC_STATIC=$static_id
else
    t_skip "browser embed: needs a skinned and a static object (packed:$objects)"
fi
if grep -qiE 'AddressSanitizer|runtime error' "$work/server.log"; then
    t_fail "browser: the server log shows a sanitizer report"
fi
finish
