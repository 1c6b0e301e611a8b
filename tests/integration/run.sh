#!/usr/bin/env bash
# Integration tests of w3dc-server: the real binary on a free port, driven
# with curl.  Builds its own small content (meshes encoded by `w3dc encode`)
# in a temporary folder; starts and stops the server by pid.
#
#   W3DC_BIN=build/server/bin tests/integration/run.sh
#   W3DC_SERVER=path/to/w3dc-server overrides the server binary (sanitizers).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
. "$root/tests/lib.sh"
# Under the sanitizer build: Mesa (the poster renderer) keeps a few records
# until exit, which are not our leaks (tests/render/lsan.supp says which).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/render/lsan.supp}
: "${W3DC_BIN:=$root/build/bin}"
SERVER=${W3DC_SERVER:-$W3DC_BIN/w3dc-server}
W3DC=$W3DC_BIN/w3dc

if [ ! -x "$SERVER" ] || [ ! -x "$W3DC" ] || ! command -v curl >/dev/null || ! command -v python3 >/dev/null; then
    t_skip "integration: needs $SERVER, $W3DC, curl and python3"
    t_summary integration
    exit 0
fi

t_tmpdir integration
tmp=$t_tmp
pid=""

# ---- content ---------------------------------------------------------------

. "$here/content.sh"

content=$tmp/content
mkdir -p "$content/cube" "$content/grid" "$content/huge" "$content/broken" "$content/badstream" \
    "$content/corrupt" "$content/escape" "$tmp/www/js" "$tmp/cache" "$tmp/spare"
cube_raw >"$tmp/cube.raw.txt"
grid_raw 120 >"$tmp/grid.raw.txt"
grid_raw 150 >"$tmp/huge.raw.txt"
"$W3DC" encode "$tmp/cube.raw.txt" -o "$content/cube/cube.s3d" >/dev/null
"$W3DC" encode "$tmp/grid.raw.txt" -o "$content/grid/grid.s3d" >/dev/null
"$W3DC" encode "$tmp/huge.raw.txt" -o "$content/huge/huge.s3d" >/dev/null
head -c 5000 /dev/urandom >"$content/cube/skin.png"
echo "not named by the package" >"$content/cube/secret.txt"
package "$content/cube" cube cube.s3d skin.png
package "$content/grid" grid grid.s3d
package "$content/huge" huge huge.s3d
echo '{"object": {"name": "broken", "shapes": [' >"$content/broken/broken.json"
head -c 300 /dev/urandom >"$content/badstream/bad.s3d"
package "$content/badstream" badstream bad.s3d
# A stream whose header is sound and whose connectivity is garbage: the
# catalog accepts it (only headers are probed), the decode refuses it.
python3 - "$content/cube/cube.s3d" "$content/corrupt/corrupt.s3d" <<'EOF'
import sys
d = bytearray(open(sys.argv[1], "rb").read())
for i in range(100, 110):
    d[i] ^= 0x5a
open(sys.argv[2], "wb").write(d)
EOF
package "$content/corrupt" corrupt corrupt.s3d
cp "$content/cube/cube.s3d" "$content/escape/escape.s3d"
ln -s /etc/hostname "$content/escape/outside.png"
package "$content/escape" escape escape.s3d outside.png
ln -s /etc/hostname "$content/cube/link.txt"
echo '<!doctype html><title>w3dc</title>' >"$tmp/www/index.html"
echo 'export const x = 1;' >"$tmp/www/js/app.js"
for i in $(seq 200); do echo "export const line$i = 'the same words on every line';"; done >"$tmp/www/js/big.js"
printf '\0asm\1\0\0\0' >"$tmp/www/js/w3dc.0123456789abcdef.wasm"

config() {  # config EXTRA-JSON-FIELDS
    cat >"$tmp/w3dc.json" <<EOF
{"www": "$tmp/www", "access_log": "$tmp/access.log", "log_level": "info",
 "threads": 3, "decode_jobs": 2,
 "limits": {"decode_vertices": 20000, "shutdown_s": 10},
 "policy": {"weak_cores": 2, "weak_memory_gb": 2},
 "watch_debounce_ms": 50 ${1:+, $1}}
EOF
}

port=$(t_free_port)
B=http://127.0.0.1:$port
start() {  # start [LISTEN]
    t_spawn "$SERVER" --config "$tmp/w3dc.json" --content "$content" --cache "$tmp/cache" \
        --listen "${1:-127.0.0.1:$port}" 2>>"$tmp/server.err"
    pid=$t_pid
    if [ -z "${1:-}" ]; then
        t_wait_healthz "$B" "$pid" && return 0
    else
        for _ in $(seq 100); do
            [ -S "${1#unix:}" ] && return 0
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
    fi
    echo "server did not start:"; cat "$tmp/server.err"; return 1
}
stop() { t_stop "$pid"; stop_rc=$t_rc; pid=""; }  # SIGTERM; the exit status in $stop_rc

# fetch [CURL-ARGS...] URL: status in $code, headers in $tmp/h, body in $tmp/b
fetch() {
    rm -f "$tmp/b"  # curl does not create it for an empty body
    code=$(curl -s -o "$tmp/b" -D "$tmp/h" -w '%{http_code}' "$@")
    touch "$tmp/b"
}
hdr() { grep -i "^$1:" "$tmp/h" | head -n 1 | cut -d' ' -f2- | tr -d '\r'; }
has_hdr() { grep -qi "^$1:" "$tmp/h"; }
json() { python3 -c "import json,sys; d=json.load(open('$tmp/b')); print($1)"; }
size() { wc -c <"$1" | tr -d ' '; }

config
start || { t_fail "server starts"; t_summary integration; exit 1; }
t_pass "server starts"

# ---- routes ------------------------------------------------------------------

fetch "$B/healthz"
t_check "healthz: 200 JSON ok" test "$code" = 200 -a "$(json "d['status']")" = ok

fetch "$B/"
csp=$(hdr Content-Security-Policy)
t_check "viewer: / is index.html" test "$code" = 200 -a "$(hdr Content-Type)" = "text/html; charset=utf-8"
csp_ok() { [[ $csp == *"script-src 'self' 'wasm-unsafe-eval';"* && $csp != *"'unsafe-eval'"* && $csp != *blob:* ]]; }
t_check "viewer: CSP allows WebAssembly, not unsafe-eval or blob:" csp_ok
t_check "viewer: Referrer-Policy" test "$(hdr Referrer-Policy)" = no-referrer
fetch "$B/www/js/app.js"
t_check "viewer: /www/js/app.js as JavaScript" test "$code" = 200 -a "$(hdr Content-Type)" = "text/javascript; charset=utf-8"
t_check "viewer: /www/ files revalidate" test "$(hdr Cache-Control)" = no-cache
fetch "$B/www/js/w3dc.0123456789abcdef.wasm"
t_check "viewer: a content-named .wasm is immutable application/wasm" test "$code" = 200 -a \
    "$(hdr Content-Type)" = application/wasm -a "$(hdr Cache-Control)" = "public, max-age=31536000, immutable"
fetch -H "Accept-Encoding: gzip" "$B/www/js/big.js"
t_check "viewer: a script goes gzipped to a client that accepts it" bash -c "[ '$code' = 200 ] && [ '$(hdr Content-Encoding)' = gzip ] &&
    [ '$(hdr Vary)' = Accept-Encoding ] && gunzip -c '$tmp/b' | cmp -s - '$tmp/www/js/big.js'"
sed -i 's/same words/other words/' "$tmp/www/js/big.js"
fetch -H "Accept-Encoding: gzip" "$B/www/js/big.js"
t_check "viewer: a script changed on disk goes gzipped as it is now" bash -c "[ '$(hdr Content-Encoding)' = gzip ] &&
    gunzip -c '$tmp/b' | cmp -s - '$tmp/www/js/big.js'"
fetch "$B/www/js/big.js"
t_check "viewer: and as it is to a client without gzip" bash -c "[ -z '$(hdr Content-Encoding)' ] && cmp -s '$tmp/b' '$tmp/www/js/big.js'"
fetch "$B/www/nothing.js"
t_check "viewer: missing file is a 404 JSON" test "$code" = 404 -a "$(hdr Content-Type)" = application/json

fetch "$B/api/objects"
ids=$(json "' '.join(o['id'] for o in d['objects'])")
t_check "catalog: valid packages only" test "$ids" = "corrupt cube grid huge"
t_check "catalog: no invalid list without all=1" test "$(json "'invalid' in d")" = False
obj() { json "[o for o in d['objects'] if o['id'] == '$1'][0]['$2']"; }
t_check "catalog: raw_bytes of cube" test "$(obj cube raw_bytes)" = \
    "$(($(size "$content/cube/cube.s3d") + 5000))"
t_check "catalog: counts of grid" test "$(obj grid vertices) $(obj grid triangles)" = "14641 28800"
fetch "$B/api/objects?all=1"
t_check "catalog: all=1 lists the invalid packages" test "$(json "' '.join(o['id'] for o in d['invalid'])")" = "badstream broken escape"
t_check "catalog: broken JSON is named" bash -c "grep -q 'broken.json' '$tmp/b'"
t_check "catalog: bad stream error names the file" test "$(json "[o['error'] for o in d['invalid'] if o['id']=='badstream'][0].startswith('badstream.json: bad.s3d: not an SC3DMC stream')")" = True
t_check "catalog: symlink out of the folder refused" bash -c "grep -q 'leaves the object' '$tmp/b'"
t_check "catalog: errors hold no paths" bash -c "! grep -q '$tmp' '$tmp/b'"

# ---- raw files and HTTP semantics ------------------------------------------------

fetch "$B/objects/cube/cube.s3d"
etag=$(hdr ETag) lastmod=$(hdr Last-Modified) len=$(size "$content/cube/cube.s3d")
t_check "raw: 200 with the file's bytes" cmp -s "$tmp/b" "$content/cube/cube.s3d"
t_check "raw: strong ETag" bash -c "[[ '$etag' == '\"'*'\"' && '$etag' != W/* ]]"
t_check "raw: Content-Length" test "$(hdr Content-Length)" = "$len"
t_check "raw: nosniff" test "$(hdr X-Content-Type-Options)" = nosniff
t_check "raw: Cache-Control from the config" test "$(hdr Cache-Control)" = "public, max-age=3600"
t_check "raw: CORS off by default" bash -c "! grep -qi '^Access-Control' '$tmp/h'"

fetch -H "If-None-Match: $etag" "$B/objects/cube/cube.s3d"
t_check "304: If-None-Match" test "$code" = 304
t_check "304: the real headers" test "$(hdr ETag)" = "$etag" -a "$(hdr Last-Modified)" = "$lastmod" -a "$(hdr Cache-Control)" = "public, max-age=3600"
t_check "304: no Content-Length: 0" test "$(hdr Content-Length)" != 0 -a "$(size "$tmp/b")" = 0
fetch -H "If-None-Match: \"other\", $etag" "$B/objects/cube/cube.s3d"
t_check "304: If-None-Match list" test "$code" = 304
fetch -H "If-Modified-Since: $lastmod" "$B/objects/cube/cube.s3d"
t_check "304: If-Modified-Since" test "$code" = 304
fetch -H "If-Modified-Since: Sat, 01 Jan 2000 00:00:00 GMT" "$B/objects/cube/cube.s3d"
t_check "200: older If-Modified-Since" test "$code" = 200
fetch -H 'If-None-Match: "nope"' -H "If-Modified-Since: $lastmod" "$B/objects/cube/cube.s3d"
t_check "200: If-None-Match wins over If-Modified-Since" test "$code" = 200

fetch -H "Range: bytes=0-9" "$B/objects/cube/cube.s3d"
t_check "206: first bytes" test "$code" = 206 -a "$(hdr Content-Range)" = "bytes 0-9/$len" -a "$(hdr Content-Length)" = 10
t_check "206: the bytes" bash -c "head -c 10 '$content/cube/cube.s3d' | cmp -s - '$tmp/b'"
fetch -H "Range: bytes=-7" "$B/objects/cube/cube.s3d"
t_check "206: suffix range" test "$code" = 206 -a "$(hdr Content-Range)" = "bytes $((len - 7))-$((len - 1))/$len"
fetch -H "Range: bytes=100000-" "$B/objects/cube/cube.s3d"
t_check "416: unsatisfiable" test "$code" = 416 -a "$(hdr Content-Range)" = "bytes */$len"
fetch -H "Range: bytes=0-1,4-5" "$B/objects/cube/cube.s3d"
t_check "200: multi-range serves the whole file" test "$code" = 200 -a "$(size "$tmp/b")" = "$len"
fetch -H "Range: bytes=0-9" -H 'If-Range: "stale"' "$B/objects/cube/cube.s3d"
t_check "200: If-Range that does not match" test "$code" = 200
fetch --head "$B/objects/cube/cube.s3d"
t_check "HEAD: headers, no body" test "$code" = 200 -a "$(hdr Content-Length)" = "$len" -a "$(size "$tmp/b")" = "$(size "$tmp/h")"

fetch "$B/objects/cube/cube.json"
t_check "package JSON served" test "$code" = 200 -a "$(hdr Content-Type)" = application/json
ident=$(size "$tmp/b")
fetch -H "Accept-Encoding: gzip" "$B/objects/cube/cube.json"
t_check "gzip: package JSON, exact length" test "$(hdr Content-Encoding)" = gzip -a "$(hdr Content-Length)" = "$(size "$tmp/b")"
t_check "gzip: Vary and the same bytes" bash -c "[ '$(hdr Vary)' = Accept-Encoding ] && gunzip -c '$tmp/b' | cmp -s - '$content/cube/cube.json'"
fetch -H "Accept-Encoding: gzip" "$B/api/objects"
t_check "gzip: catalog" test "$(hdr Content-Encoding)" = gzip -a "$(hdr Content-Length)" = "$(size "$tmp/b")"
fetch -H "Accept-Encoding: gzip;q=0" "$B/objects/cube/cube.json"
t_check "gzip: q=0 refuses it" test "$(size "$tmp/b")" = "$ident" -a -z "$(hdr Content-Encoding)"

for m in POST PUT DELETE PATCH; do
    fetch -X $m "$B/objects/cube/cube.s3d"
    t_check "405: $m with Allow" test "$code" = 405 -a "$(hdr Allow)" = "GET, HEAD, OPTIONS"
done
fetch "$B/objects/nothing/a.s3d"
t_check "404: unknown object, JSON message" test "$code" = 404 -a "$(json "d['error']['message']")" = "no object 'nothing'"
fetch "$B/objects/cube/secret.txt"
t_check "404: a file the package does not name" test "$code" = 404
fetch "$B/objects/cube/link.txt"
t_check "404: a symlink the package does not name" test "$code" = 404
fetch "$B/nowhere"
t_check "404: unknown route" test "$code" = 404 -a "$(json "d['error']['status']")" = 404
fetch "$B/objects/cube/"
t_check "objects: no listing" test "$code" != 200

# ---- path traversal ---------------------------------------------------------------

for p in "/objects/cube/../cube/cube.json" "/objects/cube/%2e%2e/cube/cube.json" \
    "/objects/cube/..%2fcube.json" "/objects/cube%2fcube.json" "/objects/cube/cube.json%00" \
    "/objects/cube/.%2e/.%2e/etc/passwd" "/www/..%2f..%2fetc%2fpasswd" "/www/%2e%2e/%2e%2e/etc/passwd" \
    "/objects/cube/%5c..%5cetc" "//etc/passwd" "/objects/cube//etc/passwd" "/objects/escape/outside.png" \
    "/www/../../../etc/passwd" "/objects/cube/%c0%ae%c0%ae/x"; do
    code=$(curl -s --path-as-is -o "$tmp/b" -w '%{http_code}' "$B$p")
    t_check "traversal refused: $p ($code)" bash -c "[ '$code' -ge 400 ] && ! grep -q root: '$tmp/b'"
done
long=$(head -c 3000 /dev/zero | tr '\0' a)
fetch "$B/objects/$long"
t_check "414: overlong target" test "$code" = 414
fetch -H "X-Big: $(head -c 40000 /dev/zero | tr '\0' b)" "$B/healthz"
t_check "431: headers over the limit" test "$code" = 431

# ---- decoded representations ---------------------------------------------------------

# The W3DV container as the text of `w3dc decode` (positions, triangles).
w3dv_dump() {
    python3 - "$1" <<'EOF'
import struct, sys
d = open(sys.argv[1], "rb").read()
assert d[:4] == b"W3DV", "magic"
nv, ni, isz, na = struct.unpack_from("<IIBB", d, 12)
atab, _, ioff, _ = struct.unpack_from("<IIII", d, 24)
for a in range(na):
    sem, comp, _, off, ln, _ = struct.unpack_from("<BBHIII", d, atab + 16 * a)
    if sem == 1:
        print("positions %d" % nv)
        for i in range(nv):
            x, y, z = struct.unpack_from("<fff", d, off + 12 * i)
            print("%d %.9g %.9g %.9g" % (i, x, y, z))
fmt = "<H" if isz == 2 else "<I"
print("triangles %d" % (ni // 3))
for t in range(ni // 3):
    v = [struct.unpack_from(fmt, d, ioff + isz * (3 * t + k))[0] for k in range(3)]
    print("%d %d %d %d" % (t, v[0], v[1], v[2]))
EOF
}
sections() {  # the positions and triangles sections of a decoder dump
    awk '/^positions /{p=1} /^normals /{p=0} /^triangles /{p=2} /^end$/{p=0} p' "$1"
}

fetch "$B/objects/cube/cube.s3d?repr=decoded"
cp "$tmp/b" "$tmp/cube.w3dv"
t_check "decoded: 200 W3DV" test "$code" = 200 -a "$(hdr Content-Type)" = application/vnd.w3dc.vbuf
t_check "decoded: the decode's time in Server-Timing" bash -c "[[ '$(hdr Server-Timing)' =~ ^decode\;dur=[0-9]+\.[0-9]$ ]]"
"$W3DC" decode "$content/cube/cube.s3d" >"$tmp/cube.dump"
sections "$tmp/cube.dump" >"$tmp/cube.expected"
w3dv_dump "$tmp/cube.w3dv" >"$tmp/cube.got" 2>&1
t_check "decoded: equal to w3dc decode (cube)" cmp -s "$tmp/cube.expected" "$tmp/cube.got"
detag=$(hdr ETag)
t_check "decoded: its own ETag" test -n "$detag" -a "$detag" != "$etag"
fetch -H "If-None-Match: $detag" "$B/objects/cube/cube.s3d?repr=decoded"
t_check "decoded: 304" test "$code" = 304
fetch -H "Range: bytes=0-3" "$B/objects/cube/cube.s3d?repr=decoded"
t_check "decoded: Range 206" test "$code" = 206 -a "$(cat "$tmp/b")" = W3DV
fetch -H "Accept-Encoding: gzip" "$B/objects/cube/cube.s3d?repr=decoded"
t_check "decoded: gzip, exact length, same bytes" bash -c "[ '$(hdr Content-Encoding)' = gzip ] && [ '$(hdr Content-Length)' = $(size "$tmp/b") ] && gunzip -c '$tmp/b' | cmp -s - '$tmp/cube.w3dv'"
t_check "decoded: no Server-Timing from the memory cache" bash -c "! grep -qi '^server-timing' '$tmp/h'"

fetch "$B/objects/huge/huge.s3d?repr=decoded"
t_check "decoded: 422 over the vertex limit" test "$code" = 422
t_check "decoded: 422 says why" bash -c "grep -q '22801 vertices, over the server' '$tmp/b'"
fetch "$B/objects/corrupt/corrupt.s3d?repr=decoded"
t_check "decoded: corrupt stream is a 422 with the decoder's message" test "$code" = 422 -a "$(json "d['error']['message'].startswith('corrupt.s3d: mesh:')")" = True
fetch "$B/objects/corrupt/corrupt.s3d"
t_check "decoded: the corrupt stream is still served raw" test "$code" = 200
fetch "$B/objects/cube/skin.png?repr=decoded"
t_check "decoded: a texture has none (400)" test "$code" = 400
fetch "$B/objects/cube/cube.s3d?repr=other"
t_check "decoded: unknown repr (400)" test "$code" = 400
fetch "$B/healthz"
t_check "still serving after the bad streams" test "$code" = 200

# Concurrent requests for one representation share one job: fetch a fresh
# one from 8 clients at once and count the decode jobs.
jobs() { curl -s "$B/metrics" | awk '/^w3dc_decode_seconds_count/{print $2}'; }
jobs_before=$(jobs)
clients=""
for i in 1 2 3 4 5 6 7 8; do
    curl -s -o "$tmp/par$i" "$B/objects/grid/grid.s3d?repr=decoded&n=$i" &
    clients="$clients $!"
done
wait $clients
t_check "decoded: 8 concurrent requests, one decode job" test "$(jobs)" = $((jobs_before + 1))
t_check "decoded: and 8 equal answers" bash -c "for i in 2 3 4 5 6 7 8; do cmp -s '$tmp/par1' '$tmp/par'\$i || exit 1; done; head -c 4 '$tmp/par1' | grep -q W3DV"
jobs_before=$(jobs)
fetch "$B/objects/corrupt/corrupt.s3d?repr=decoded"
t_check "decoded: a known failure is not decoded again" test "$code" = 422 -a "$(jobs)" = "$jobs_before"

# Posters: rendered on the pool, then cached like the decoded forms.
png_size() { python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(); print(d[:8] == b'\x89PNG\r\n\x1a\n', *struct.unpack('>II', d[16:24]))" "$tmp/b"; }
fetch "$B/objects/cube/poster.png?w=64&h=32"
t_check "poster: a PNG of the asked size" test "$code $(hdr Content-Type) $(png_size)" = "200 image/png True 64 32"
fetch "$B/objects/cube/poster.png?w=50&h=33"
t_check "poster: the long side rounds up to a power of two, the aspect stays in sixteenths (50x33 -> 64x44)" \
    test "$code $(png_size)" = "200 True 64 44"
petag=$(hdr ETag)
fetch -H "If-None-Match: $petag" "$B/objects/cube/poster.png?w=64&h=44"
t_check "poster: 304 (another request of that poster)" test "$code" = 304
fetch "$B/objects/cube/poster.png?w=600&h=800"
t_check "poster: a 3:4 request gets a 3:4 poster (600x800 -> 768x1024)" test "$code $(png_size)" = "200 True 768 1024"
fetch "$B/objects/cube/poster.png?w=5000"
t_check "poster: sizes are bounded (400)" test "$code" = 400 -a "$(json "d['error']['message']")" = "w: expected an integer in 16..2048"
fetch "$B/objects/cube/poster.png?w=64&h=48&t=abc"
t_check "poster: a bad time is a 400" test "$code" = 400
# The cube names skin.png, which is random bytes: the poster above was drawn
# without it, and the server says why.
t_check "poster: a corrupt texture is a logged warning, not a failure" \
    grep -q "warn: poster of .*cube.json: texture skin.png: .*drawn without it" "$tmp/server.err"
# 16 posters of 16 sizes at once, with /healthz and a raw file answered
# meanwhile (tests/integration/posters.py; it prints the latencies).
python3 "$here/posters.py" "$B" grid grid.s3d >"$tmp/posters.out" 2>&1
posters_rc=$?
sed 's/^/    /' "$tmp/posters.out"
t_check "poster: 16 at once, each a PNG of its size, /healthz and a raw file answered meanwhile" \
    test "$posters_rc" = 0

# ---- the capability choice ---------------------------------------------------------------

manifest() {  # manifest OBJECT QUERY -> decode in $decision
    fetch "$B/api/objects/$1/manifest?$2"
    decision=$(json "d['decode']" 2>/dev/null)
}
manifest cube ""
t_check "manifest: no profile -> server" test "$decision" = server -a "$(json "d['shapes'][0]['mesh']['format']")" = w3dv
murl=$(json "d['shapes'][0]['mesh']['url']") mbytes=$(json "d['shapes'][0]['mesh']['bytes']") metag=$(json "d['shapes'][0]['mesh']['etag']")
fetch "$B$murl"
t_check "manifest: decoded URL, exact bytes and ETag" test "$(size "$tmp/b")" = "$mbytes" -a "$(hdr ETag)" = "$metag"
manifest cube "decoders=sc3dmc,anm,bba&webgl=2&cores=8&memory=8"
t_check "manifest: capable client -> client" test "$decision" = client -a "$(json "d['shapes'][0]['mesh']['format']")" = sc3dmc
t_check "manifest: raw bytes and ETag" test "$(json "d['shapes'][0]['mesh']['bytes']")" = "$len" -a "$(json "d['shapes'][0]['mesh']['etag']")" = "$etag"
t_check "manifest: texture with bytes" test "$(json "d['shapes'][0]['materials'][0]['texture']['bytes']")" = 5000
manifest cube "decoders=sc3dmc&webgl=0"
t_check "manifest: no WebGL -> poster" test "$decision" = poster -a "$(json "d['poster']['type']")" = image/png
manifest cube "decoders=&webgl=2&cores=8"
t_check "manifest: no decoders -> server" test "$decision" = server
manifest grid "decoders=sc3dmc&webgl=1&cores=2&memory=1&downlink=100"
t_check "manifest: weak client, JS decoders, fast network -> server" test "$decision" = server -a "$(json "d['shapes'][0]['mesh']['format']")" = w3dv
manifest huge "decoders=sc3dmc&webgl=1&cores=2&memory=1&downlink=100"
t_check "manifest: too large for the server -> client" test "$decision" = client -a "$(json "d['reason'].startswith('the server cannot decode huge.s3d')")" = True
manifest huge "webgl=2"
t_check "manifest: too large, no decoders -> poster" test "$decision" = poster
manifest cube "decoders=sc3dmc&webgl=1&cores=2&memory=1"
t_check "manifest: weak client, small mesh -> client" test "$decision" = client
manifest grid "decoders=sc3dmc&webgl=2&cores=2&memory=1&save_data=1"
t_check "manifest: weak, large, Save-Data -> client (fewer bytes)" test "$decision" = client
manifest grid "decoders=sc3dmc&webgl=2&cores=16&memory=16&downlink=100"
t_check "manifest: strong client, fast network -> client" test "$decision" = client
manifest grid "decoders=sc3dmc&engine=wasm&webgl=2&cores=2&memory=1&downlink=100"
t_check "manifest: weak client, WebAssembly, fast network -> client" test "$decision" = client
manifest grid "decoders=sc3dmc&webgl=2&cores=2&memory=1"
t_check "manifest: weak client, default downlink -> client" test "$decision" = client
manifest cube "cores=lots"
t_check "manifest: bad profile is a 400 naming it" test "$code" = 400 -a "$(json "d['error']['message'].startswith('cores')")" = True
manifest nothing ""
t_check "manifest: unknown object 404" test "$code" = 404

# ---- metrics and logs -----------------------------------------------------------------------

fetch "$B/metrics"
t_check "metrics: requests by route and status" grep -q 'w3dc_requests_total{route="raw",status="200"}' "$tmp/b"
t_check "metrics: decoded requests" grep -q 'w3dc_requests_total{route="decoded",status="422"}' "$tmp/b"
t_check "metrics: cache, jobs, connections, bytes" bash -c "grep -q '^w3dc_cache_hits_total [1-9]' '$tmp/b' && grep -q '^w3dc_decode_seconds_count [1-9]' '$tmp/b' && grep -q '^w3dc_connections ' '$tmp/b' && grep -q '^w3dc_response_bytes_total [1-9]' '$tmp/b'"
curl -s -H "X-Forwarded-For: 203.0.113.9" -A "probe/1.0" -o /dev/null "$B/healthz?xff"
sleep 0.2
t_check "access log: combined format with request time" \
    grep -qE '^203\.0\.113\.9 - - \[[0-9]{2}/[A-Z][a-z]{2}/[0-9]{4}:[0-9:]{8} \+0000\] "GET /healthz\?xff HTTP/1\.1" 200 [0-9]+ "-" "probe/1\.0" [0-9]+\.[0-9]{3}$' "$tmp/access.log"
# A trusted proxy's X-Forwarded-For is text: it must not add a quote or a
# field to the line (escaped as nginx does).
curl -s -H $'X-Forwarded-For: 198.51.100.7"\x7f\\' -o /dev/null "$B/healthz?xff2"
sleep 0.2
t_check "access log: a forwarded address is escaped" \
    grep -qF '198.51.100.7\x22\x7F\x5C - - [' "$tmp/access.log"

# ---- hot reload -------------------------------------------------------------------------------

wait_for() {  # wait_for CMD...: retries for up to 5 s (the watch answers within a second)
    for _ in $(seq 50); do "$@" && return 0; sleep 0.1; done
    return 1
}
listed() { curl -s "$B/api/objects" | python3 -c "import json,sys; print(' '.join(o['id'] for o in json.load(sys.stdin)['objects']))"; }
mkdir -p "$tmp/spare/added"
cp "$content/cube/cube.s3d" "$tmp/spare/added/added.s3d"
package "$tmp/spare/added" added added.s3d
mv "$tmp/spare/added" "$content/added"
t_check "reload: an added package appears" wait_for bash -c "[ \"\$(curl -s $B/api/objects | grep -c '\"added\"')\" = 1 ]"
# A manifest made just before the reload (the server keeps it), asked
# again after it, names the new file.
manifest cube "decoders=sc3dmc,anm,bba&webgl=2&cores=8&memory=8"
cube_raw 2 >"$tmp/cube2.raw.txt"
"$W3DC" encode "$tmp/cube2.raw.txt" -o "$tmp/spare/cube.s3d" >/dev/null
mv "$tmp/spare/cube.s3d" "$content/cube/cube.s3d"
# (an answer without an ETag, the 503 of the moment between the rename and
# the rescan, is not the new state)
t_check "reload: a replaced file gets a new ETag" wait_for bash -c "e=\$(curl -sI $B/objects/cube/cube.s3d | grep -i '^etag' | tr -d '\r' | cut -d' ' -f2); [ -n \"\$e\" ] && [ \"\$e\" != '$etag' ]"
fetch "$B/objects/cube/cube.s3d"
t_check "reload: the new bytes" cmp -s "$tmp/b" "$content/cube/cube.s3d"
fetch -I "$B/objects/cube/cube.s3d"
etag2=$(hdr ETag)
manifest cube "decoders=sc3dmc,anm,bba&webgl=2&cores=8&memory=8"
t_check "reload: the manifest kept before it names the new file" test "$decision" = client -a \
    "$(json "d['shapes'][0]['mesh']['etag']")" = "$etag2" -a "$etag2" != "$etag"
fetch "$B/objects/cube/cube.s3d?repr=decoded"
"$W3DC" decode "$content/cube/cube.s3d" >"$tmp/cube2.dump"
sections "$tmp/cube2.dump" >"$tmp/cube2.expected"
cp "$tmp/b" "$tmp/cube2.w3dv"
w3dv_dump "$tmp/cube2.w3dv" >"$tmp/cube2.got" 2>&1
t_check "reload: decoded form of the new file" cmp -s "$tmp/cube2.expected" "$tmp/cube2.got"
rm -rf "$content/added"
t_check "reload: a deleted package disappears" wait_for bash -c "[ \"\$(curl -s -o /dev/null -w '%{http_code}' $B/objects/added/added.s3d)\" = 404 ]"
echo '{"object": {"name": "fixed", "shapes": [{"filename": "x.s3d", "transform": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1], "materials": [{}]}]}}' >"$content/broken/broken.json"
t_check "reload: a package that stays invalid stays listed invalid" wait_for bash -c "curl -s '$B/api/objects?all=1' | grep -q 'broken.json: x.s3d: no such file'"

# Streaming (docs/HTTP.md): a long clip (CesiumMan's, 200 times over) is
# sent while its W3DA is made.  Its frames must be the short clip's, over
# and over (each copy starts with an I-frame at keyFrameIndex 0), whoever
# reads it and however: three readers at once on the cold server, one of
# them a range, one accepting gzip, one reading slowly, and a HEAD.
streaming_checks() {
    local long=$tmp/spare/CesiumManLong u
    if ! command -v node >/dev/null || ! node "$root/tests/browser/longclip.mjs" "$content/CesiumMan" "$long" 200 >"$tmp/longclip.log" 2>&1; then
        t_fail "streaming: longclip.mjs: $(tail -n 1 "$tmp/longclip.log" 2>/dev/null)"
        return
    fi
    head -c 30000 "$long/long.bba" >"$long/cut.bba"  # a clip cut in the middle of a frame
    python3 - "$long/CesiumManLong.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
p['object']['shapes'][0]['animation']['bba_streams'].append({'name': 'cut', 'fileName': 'cut.bba'})
json.dump(p, open(sys.argv[1], 'w'))
PY
    mv "$long" "$content/CesiumManLong"
    t_check "streaming: the long clip's package appears" wait_for bash -c "curl -s $B/api/objects | grep -q '\"CesiumManLong\"'"
    local streamed0
    streamed0=$(curl -s "$B/metrics" | awk '/^w3dc_streamed_responses_total/{print $2}')
    u="$B/objects/CesiumManLong/long.bba?repr=decoded"
    curl -s -o "$tmp/long.whole" "$u" &
    local p1=$!
    curl -s -o "$tmp/long.range" -D "$tmp/long.rh" -H "Range: bytes=1000000-2999999" "$u" &
    local p2=$!
    curl -s -o "$tmp/long.gz" -D "$tmp/long.gh" -H "Accept-Encoding: gzip" --limit-rate 8M "$u" &
    local p3=$!
    curl -s -I "$u" >"$tmp/long.head"
    wait $p1 $p2 $p3
    fetch "$B/objects/CesiumMan/CesiumMan_0_0.bba?repr=decoded"
    t_check "streaming: every reader got the short clip's frames, 200 times over" python3 - "$tmp/b" "$tmp/long.whole" "$tmp/long.range" "$tmp/long.gz" "$tmp/long.gh" <<'PY'
import gzip, struct, sys
def frames(d):
    magic, total, nf, nb, at = d[:4], *struct.unpack_from('<I', d, 8), *struct.unpack_from('<II', d, 12), struct.unpack_from('<I', d, 28)[0]
    assert magic == b'W3DA' and total == len(d), (magic, total, len(d))
    return nf, nb, d[at:at + nf * nb * 64]
short, whole, rng, gz = (open(f, 'rb').read() for f in sys.argv[1:5])
if b'content-encoding: gzip' in open(sys.argv[5], 'rb').read().lower():
    gz = gzip.decompress(gz)
nf, nb, body = frames(short)
lnf, lnb, lbody = frames(whole)
assert (lnf, lnb) == (200 * nf, nb) and lbody == body * 200, (lnf, lnb, nf, nb)
assert rng == whole[1000000:3000000] and gz == whole
PY
    t_check "streaming: the range is a 206 of the whole" test "$(grep -i '^content-range' "$tmp/long.rh" | tr -d '\r')" = "Content-Range: bytes 1000000-2999999/$(size "$tmp/long.whole")"
    t_check "streaming: HEAD gives the whole length" test "$(grep -i '^content-length' "$tmp/long.head" | tr -d '\r' | cut -d' ' -f2)" = "$(size "$tmp/long.whole")"
    t_check "streaming: the W3DA was sent while it was made" test "$(curl -s "$B/metrics" | awk '/^w3dc_streamed_responses_total/{print $2}')" -gt "$streamed0"
    fetch "$B/objects/CesiumManLong/cut.bba?repr=decoded"
    t_check "streaming: a clip cut short is a 422 that names it, not a cut 200" \
        bash -c "[ $code = 422 ] && grep -q 'cut.bba: animation' '$tmp/b'"
}

# A real skinned model packed by `w3dc pack`, added while serving: the
# skeleton (W3DS) and the clip (W3DA) decoded on the server.
glb=${W3DC_SHARED:-$root/../shared}/content/CesiumMan/glTF-Binary/CesiumMan.glb
if [ -f "$glb" ] && "$W3DC" pack "$glb" -o "$tmp/spare/CesiumMan" >/dev/null 2>&1; then
    mv "$tmp/spare/CesiumMan" "$content/CesiumMan"
    t_check "skinned: a packed model appears" wait_for bash -c "curl -s $B/api/objects | grep -q '\"CesiumMan\"'"
    fetch "$B/api/objects"
    bones=$(obj CesiumMan bones)
    w3d_header() {  # w3d_header FILE: magic and the u32 fields 12.. of a W3DS/W3DA header
        python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(); print(d[:4].decode(), *struct.unpack_from('<II', d, 12), len(d) == struct.unpack_from('<I', d, 8)[0])" "$1"
    }
    fetch "$B/objects/CesiumMan/CesiumMan_0.anm?repr=decoded"
    t_check "skinned: W3DS with the skeleton's bones" test "$code $(hdr Content-Type) $(w3d_header "$tmp/b" | cut -d' ' -f1,2,4)" = "200 application/vnd.w3dc.skeleton W3DS $bones True"
    fetch "$B/objects/CesiumMan/CesiumMan_0_0.bba?repr=decoded"
    t_check "skinned: W3DA over the skeleton's bones" test "$code $(hdr Content-Type) $(w3d_header "$tmp/b" | cut -d' ' -f1,3,4)" = "200 application/vnd.w3dc.animation W3DA $bones True"
    manifest CesiumMan "decoders=sc3dmc&webgl=2&cores=8"
    t_check "skinned: no ANM/BBA decoders -> server, all three decoded" test "$decision $(json "' '.join([d['shapes'][0]['mesh']['format'], d['shapes'][0]['skeleton']['format'], d['shapes'][0]['clips'][0]['format']])")" = "server w3dv w3ds w3da"
    manifest CesiumMan "decoders=sc3dmc,anm,bba&webgl=2&cores=8"
    t_check "skinned: every decoder -> client streams" test "$decision $(json "d['shapes'][0]['clips'][0]['format']")" = "client bba"
    fetch "$B/api/objects"
    t_check "skinned: the catalog's decoded_bytes once decoded" test "$(obj CesiumMan decoded_bytes)" != None
    # The clip loops: a poster three loops later is the same poster (one
    # render, one cache entry), a poster a second later is another.
    loop_ms=$("$W3DC" decode "$content/CesiumMan/CesiumMan_0_0.bba" |
              awk '/^frame_rate/ { num = $2; den = $3 } /^output_frames/ { print 3000 * $2 * den / num }')
    fetch "$B/objects/CesiumMan/poster.png?w=32&t=100"
    first=$(hdr ETag) first_sum=$(md5sum <"$tmp/b")
    fetch "$B/objects/CesiumMan/poster.png?w=32&t=$(awk -v l="$loop_ms" 'BEGIN { printf "%d", l + 100 }')"
    looped=$(hdr ETag) looped_sum=$(md5sum <"$tmp/b")
    fetch "$B/objects/CesiumMan/poster.png?w=32&t=1100"
    t_check "skinned: a poster three loops of the clip later is the same poster, a second later another" \
        test "$first $first_sum" = "$looped $looped_sum" -a "$(hdr ETag)" != "$first" -a -n "$first"
    streaming_checks
else
    t_skip "skinned: ../shared/content or w3dc pack unavailable"
fi

# ---- SIGHUP ------------------------------------------------------------------------------------

config '"cors": {"origins": ["https://viewer.example"]}, "trusted_proxies": []'
hup_pid=$pid
kill -HUP "$pid"
t_check "SIGHUP: CORS switched on, same process" wait_for bash -c "curl -sI -H 'Origin: https://viewer.example' $B/objects/cube/cube.s3d | grep -qi '^access-control-allow-origin: https://viewer.example'"
t_check "SIGHUP: the process kept running" test "$pid" = "$hup_pid" -a -d "/proc/$pid"
fetch -H "Origin: https://viewer.example" "$B/objects/cube/cube.s3d"
t_check "CORS: Vary: Origin" bash -c "grep -qi '^vary: origin' '$tmp/h'"
t_check "CORS: the viewer's headers exposed, Server-Timing included" \
    bash -c "[[ '$(hdr Access-Control-Expose-Headers)' == *ETag*Content-Length*Server-Timing ]]"
fetch -H "Origin: https://evil.example" "$B/objects/cube/cube.s3d"
t_check "CORS: other origins get no grant" bash -c "! grep -qi '^access-control-allow-origin' '$tmp/h' && grep -qi '^vary: origin' '$tmp/h'"
fetch -X OPTIONS -H "Origin: https://viewer.example" -H "Access-Control-Request-Headers: range" "$B/objects/cube/cube.s3d"
t_check "CORS preflight: 204 granting GET, HEAD and Range" \
    test "$code" = 204 -a "$(hdr Access-Control-Allow-Methods)" = "GET, HEAD" -a -n "$(hdr Access-Control-Allow-Headers | grep -w Range)"
fetch -X OPTIONS -H "Origin: https://evil.example" "$B/objects/cube/cube.s3d"
t_check "CORS preflight from another origin: 204 without a grant" \
    bash -c "[ $code = 204 ] && ! grep -qi '^access-control-allow' '$tmp/h'"
curl -s -H "X-Forwarded-For: 203.0.113.10" -o /dev/null "$B/healthz?untrusted"
sleep 0.2
t_check "access log: X-Forwarded-For ignored from an untrusted peer" grep -q '^127\.0\.0\.1 - - .*"GET /healthz?untrusted ' "$tmp/access.log"
echo '{"limits": {"connections": "many"}}' >"$tmp/w3dc.json"
kill -HUP "$pid"
sleep 0.3
t_check "SIGHUP: a bad config names the option and keeps the old one" \
    bash -c "grep -q 'limits.connections: expected an integer' '$tmp/server.err' && curl -sf $B/healthz >/dev/null"
config

# ---- disk cache across restarts ------------------------------------------------------------------

stop
t_check "SIGTERM: exit 0" test "$stop_rc" = 0
start
fetch "$B/objects/cube/cube.s3d?repr=decoded"
t_check "disk cache: reused after a restart" bash -c "cmp -s '$tmp/b' '$tmp/cube2.w3dv' && curl -s $B/metrics | grep -q '^w3dc_disk_cache_hits_total 1'"
stop
for f in "$tmp"/cache/*-w3dv1; do
    python3 - "$f" <<'EOF'
import sys
p = sys.argv[1]
d = bytearray(open(p, "rb").read())
d[len(d) // 2] ^= 0xff
open(p, "wb").write(d)
EOF
done
start
fetch "$B/objects/cube/cube.s3d?repr=decoded"
t_check "disk cache: a corrupted entry is rebuilt, not served" bash -c "cmp -s '$tmp/b' '$tmp/cube2.w3dv' && curl -s $B/metrics | grep -q '^w3dc_disk_cache_hits_total 0'"
stop
for f in "$tmp"/cache/*-w3dv1; do truncate -s 20 "$f"; done
start
fetch "$B/objects/cube/cube.s3d?repr=decoded"
t_check "disk cache: a truncated entry is rebuilt" cmp -s "$tmp/b" "$tmp/cube2.w3dv"

# ---- SIGTERM lets a request in flight finish ---------------------------------------------------------

curl -s --limit-rate 40k -o "$tmp/slow" "$B/objects/grid/grid.s3d" &
slow=$!
sleep 0.5
stop
wait "$slow"
t_check "SIGTERM: the download in flight completed" cmp -s "$tmp/slow" "$content/grid/grid.s3d"
t_check "SIGTERM: exit 0 after draining" test "$stop_rc" = 0
t_check "SIGTERM: no longer listening" bash -c "! curl -s -o /dev/null $B/healthz"

# ---- Unix socket -----------------------------------------------------------------------------------

sock=$tmp/w3dc.sock
start "unix:$sock"
code=$(curl -s --unix-socket "$sock" -o "$tmp/b" -w '%{http_code}' http://localhost/objects/cube/cube.json)
t_check "unix socket: serves" test "$code" = 200
stop
t_check "unix socket: removed on exit" test ! -e "$sock"

if grep -q 'runtime error\|AddressSanitizer\|LeakSanitizer' "$tmp/server.err"; then
    t_fail "server log has no sanitizer report"
    grep -A 40 -m 1 'runtime error\|AddressSanitizer\|LeakSanitizer' "$tmp/server.err"
else
    t_pass "server log has no sanitizer report"
fi
t_summary integration
