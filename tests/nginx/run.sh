#!/usr/bin/env bash
# w3dc behind a real nginx: config/nginx/w3dc.conf (ports and paths
# replaced) in front of two w3dc-server instances that share a disk cache
# and, through a redis-server of their own, live streams (live.sh).
# nginx runs in the foreground with its own prefix, pid, logs and temp
# folders in a temporary directory.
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
NGINX=${NGINX:-/usr/sbin/nginx}

if [ ! -x "$NGINX" ] || [ ! -x "$SERVER" ] || [ ! -x "$W3DC" ] || ! command -v curl >/dev/null; then
    t_skip "nginx: needs $NGINX, $SERVER, $W3DC and curl"
    t_summary nginx
    exit 0
fi

t_tmpdir nginx
tmp=$t_tmp
. "$root/tests/integration/content.sh"

content=$tmp/content
make_mesh_package "$content" cube cube_raw
make_mesh_package "$content" grid grid_raw 60
# A large raw file (a texture nobody decodes) for the Range case.
mkdir -p "$content/big"
cp "$content/cube/cube.s3d" "$content/big/big.s3d"
head -c $((64 << 20)) /dev/urandom >"$content/big/big.png"
package "$content/big" big big.s3d big.png
mkdir -p "$tmp/cache" "$tmp/nginx/cache" "$tmp/nginx/logs" "$tmp/nginx/temp"
p1=$(t_free_port) p2=$(t_free_port) port=$(t_free_port)

# Live streams across the two instances need Redis and an animated package.
gltf=${W3DC_SHARED:-}/content/CesiumMan/glTF/CesiumMan.gltf
live_json=""
if command -v redis-server >/dev/null && [ -f "$gltf" ] &&
    "$W3DC" pack "$gltf" -o "$content/CesiumMan" --name CesiumMan >"$tmp/pack.log" 2>&1; then
    rport=$(t_free_port)
    redis_up() {
        t_spawn redis-server --port "$rport" --bind 127.0.0.1 --save '' --appendonly no \
            --dir "$tmp" >>"$tmp/redis.log" 2>&1
        redis_pid=$t_pid
    }
    redis_up
    LIVE_TOKEN=nginx-live-token
    live_json=', "live": {"token": "'$LIVE_TOKEN'", "redis": "redis://127.0.0.1:'$rport'", "record_dir": "'$tmp/recordings'"}'
fi
echo '{"access_log": "'"$tmp"'/w3dc-access.log"'"$live_json"'}' >"$tmp/w3dc.json"

# instance N: starts instance N (1 or 2) on port pN, its pid in srvN.
instance() {
    local p=p$1
    t_spawn "$SERVER" --config "$tmp/w3dc.json" --content "$content" --cache "$tmp/cache" \
        --listen "127.0.0.1:${!p}" 2>>"$tmp/w3dc$1.err"
    eval "srv$1=$t_pid"
}
instance 1
instance 2

# The example, with this run's ports and folders.
sed -e "s|127.0.0.1:8081|127.0.0.1:$p1|; s|127.0.0.1:8082|127.0.0.1:$p2|" \
    -e "s|listen 80;|listen 127.0.0.1:$port;|" \
    -e "s|/var/cache/nginx/w3dc|$tmp/nginx/cache|" \
    "$root/config/nginx/w3dc.conf" >"$tmp/nginx/w3dc.conf"
user=""
[ "$(id -u)" -eq 0 ] && user="user root;"  # workers need the temporary folders
cat >"$tmp/nginx/nginx.conf" <<EOF
$user
daemon off;
master_process on;
worker_processes 1;
pid $tmp/nginx/nginx.pid;
error_log $tmp/nginx/logs/error.log warn;
events { worker_connections 256; }
http {
    # What each request moved: to the client and from w3dc.
    log_format moved '\$request_uri \$status \$body_bytes_sent \$upstream_bytes_received';
    access_log $tmp/nginx/logs/access.log moved;
    client_body_temp_path $tmp/nginx/temp/body;
    proxy_temp_path $tmp/nginx/temp/proxy;
    fastcgi_temp_path $tmp/nginx/temp/fastcgi;
    uwsgi_temp_path $tmp/nginx/temp/uwsgi;
    scgi_temp_path $tmp/nginx/temp/scgi;
    include $tmp/nginx/w3dc.conf;
}
EOF
t_spawn "$NGINX" -p "$tmp/nginx" -c "$tmp/nginx/nginx.conf" -e "$tmp/nginx/logs/error.log"

B=http://127.0.0.1:$port
if ! t_wait_healthz "http://127.0.0.1:$p1" || ! t_wait_healthz "http://127.0.0.1:$p2" ||
    ! t_wait_healthz "$B"; then
    t_fail "nginx and two w3dc-server instances start"
    cat "$tmp/nginx/logs/error.log" "$tmp"/w3dc*.err
    t_summary nginx
    exit 1
fi
t_pass "nginx and two w3dc-server instances start"

fetch() {
    rm -f "$tmp/b"
    code=$(curl -s -o "$tmp/b" -D "$tmp/h" -w '%{http_code}' "$@")
    touch "$tmp/b"
}
hdr() { grep -i "^$1:" "$tmp/h" | head -n 1 | cut -d' ' -f2- | tr -d '\r'; }
size() { wc -c <"$1" | tr -d ' '; }

fetch "$B/api/objects"
t_check "catalog through nginx" bash -c "[ $code = 200 ] && grep -q '\"grid\"' '$tmp/b'"
fetch "$B/objects/cube/cube.s3d"
etag=$(hdr ETag) len=$(size "$content/cube/cube.s3d")
t_check "raw: the file's bytes" cmp -s "$tmp/b" "$content/cube/cube.s3d"
t_check "raw: ETag and Last-Modified pass" test -n "$etag" -a -n "$(hdr Last-Modified)"
t_check "raw: not cached by nginx (no cache in its location)" test -z "$(hdr X-Cache-Status)"
fetch -H "If-None-Match: $etag" "$B/objects/cube/cube.s3d"
t_check "raw: 304 passes through" test "$code" = 304 -a "$(hdr ETag)" = "$etag"
fetch -H "Range: bytes=2-5" "$B/objects/cube/cube.s3d"
t_check "raw: Range 206 passes through" test "$code" = 206 -a "$(hdr Content-Range)" = "bytes 2-5/$len" -a "$(size "$tmp/b")" = 4
fetch -H "Range: bytes=99999-" "$B/objects/cube/cube.s3d"
t_check "raw: 416 passes through" test "$code" = 416
# moved URI: "client-bytes upstream-bytes" of the last request for URI
# (nginx writes its log line once the request is done).
moved() { awk -v u="$1" '$1 == u {c = $3; up = $4} END {print c, up}' "$tmp/nginx/logs/access.log"; }
fetch -H "Range: bytes=1000-1000" "$B/objects/big/big.png?r=1"
set -- $(moved "/objects/big/big.png?r=1")
echo "     1-byte range of a 64 MiB file: $1 bytes to the client, $2 from w3dc (headers included)"
t_check "raw: a 1-byte range of a 64 MiB file is a 206 of 1 byte" test "$code" = 206 -a "$(size "$tmp/b")" = 1
t_check "raw: that range moves 1 byte from w3dc, not the file (${2:-?} bytes with headers)" test "${2:-99999}" -lt 2000
bigtag=$(curl -s -o /dev/null -D - "$B/objects/big/big.png" | grep -i '^etag:' | cut -d' ' -f2- | tr -d '\r')
fetch -H "If-None-Match: $bigtag" "$B/objects/big/big.png?r=2"
set -- $(moved "/objects/big/big.png?r=2")
t_check "raw: If-None-Match of a 64 MiB file is a 304 from w3dc (${2:-?} bytes)" test "$code" = 304 -a "${2:-99999}" -lt 2000
fetch --head "$B/objects/cube/cube.s3d"
t_check "raw: HEAD" test "$code" = 200 -a "$(hdr Content-Length)" = "$len"
fetch -X POST "$B/objects/cube/cube.s3d"
t_check "405 with Allow through nginx" test "$code" = 405 -a "$(hdr Allow)" = "GET, HEAD, OPTIONS"
fetch "$B/objects/none/x.s3d"
t_check "404 JSON through nginx" bash -c "[ $code = 404 ] && grep -q \"no object 'none'\" '$tmp/b'"
fetch --path-as-is "$B/objects/cube/%2e%2e/%2e%2e/etc/passwd"
t_check "traversal refused through nginx" bash -c "[ $code -ge 400 ] && ! grep -q root: '$tmp/b'"

fetch "$B/objects/grid/grid.s3d?repr=decoded"
cp "$tmp/b" "$tmp/grid.w3dv"
t_check "decoded: first fetch is a MISS" test "$code" = 200 -a "$(hdr X-Cache-Status)" = MISS
fetch "$B/objects/grid/grid.s3d?repr=decoded"
t_check "decoded: second fetch is a HIT with the same bytes" bash -c "[ '$(hdr X-Cache-Status)' = HIT ] && cmp -s '$tmp/b' '$tmp/grid.w3dv'"
detag=$(hdr ETag)
fetch -H "If-None-Match: $detag" "$B/objects/grid/grid.s3d?repr=decoded"
t_check "decoded: 304 from the cache" test "$code" = 304
fetch -H "Range: bytes=0-3" "$B/objects/grid/grid.s3d?repr=decoded"
t_check "decoded: Range from the cache" test "$code" = 206 -a "$(cat "$tmp/b")" = W3DV
fetch -H "Accept-Encoding: gzip" "$B/objects/grid/grid.s3d?repr=decoded"
t_check "decoded: gzip variant, exact length" bash -c "[ '$(hdr Content-Encoding)' = gzip ] && [ '$(hdr Content-Length)' = $(size "$tmp/b") ] && gunzip -c '$tmp/b' | cmp -s - '$tmp/grid.w3dv'"

# The cache key is the path and the normalised repr alone.
entries() { find "$tmp/nginx/cache" -type f | wc -l; }
before=$(entries)
for i in 1 2 3 4 5; do fetch "$B/objects/grid/grid.s3d?repr=decoded&x=$i"; done
t_check "decoded: ?repr=decoded&x=N served from the one entry (last: $(hdr X-Cache-Status))" test "$(hdr X-Cache-Status)" = HIT
t_check "decoded: ?repr=decoded&x=N makes no new cache entry ($before, then $(entries))" test "$(entries)" = "$before"
fetch "$B/objects/grid/grid.s3d?REPR=decoded"
t_check "decoded: ?REPR=decoded is the cached decoded form (nginx and w3dc agree)" \
    bash -c "[ '$(hdr X-Cache-Status)' = HIT ] && cmp -s '$tmp/b' '$tmp/grid.w3dv'"
fetch "$B/objects/grid/grid.s3d?rep%72=decoded"
t_check "decoded: ?rep%72=decoded is the raw file, not a decode past the cache" \
    bash -c "[ $code = 200 ] && cmp -s '$tmp/b' '$content/grid/grid.s3d' && [ -z '$(hdr X-Cache-Status)' ]"
fetch "$B/objects/grid/grid.s3d?repr=%64ecoded"
t_check "decoded: ?repr=%64ecoded is refused (400), not decoded past the cache ($code)" test "$code" = 400
t_check "decoded: the variants made no new cache entry ($(entries))" test "$(entries)" = "$before"

# Posters are cached, keyed on their size and time.
fetch "$B/objects/cube/poster.png?w=32"
t_check "poster: first fetch is a MISS" test "$code" = 200 -a "$(hdr X-Cache-Status)" = MISS
cp "$tmp/b" "$tmp/poster.png"
fetch "$B/objects/cube/poster.png?w=32&x=1"
t_check "poster: second fetch is a HIT with the same bytes" bash -c "[ '$(hdr X-Cache-Status)' = HIT ] && cmp -s '$tmp/b' '$tmp/poster.png'"
fetch "$B/objects/cube/poster.png?w=3%32"
t_check "poster: an escaped size is refused (400), not rendered past the cache ($code)" test "$code" = 400

# The two instances share the disk cache: the second decodes nothing.
fetch "http://127.0.0.1:$p1/objects/cube/cube.s3d?repr=decoded"
fetch "http://127.0.0.1:$p2/objects/cube/cube.s3d?repr=decoded"
hits=$(curl -s "http://127.0.0.1:$p2/metrics" | awk '/^w3dc_disk_cache_hits_total/{print $2}')
hits1=$(curl -s "http://127.0.0.1:$p1/metrics" | awk '/^w3dc_disk_cache_hits_total/{print $2}')
t_check "shared disk cache: one instance decodes, the other reads" test $((hits + hits1)) -ge 1

if [ -n "$live_json" ]; then
    . "$here/live.sh"
else
    t_skip "live streams through nginx: needs redis-server and ../shared/content/CesiumMan"
fi

# One instance stops: nginx keeps serving from the other.
t_stop "$srv1"
for i in 1 2 3 4; do
    fetch "$B/objects/cube/cube.json?i=$i"
    [ "$code" = 200 ] || break
done
t_check "one instance down: still served" test "$code" = 200

if cat "$tmp"/w3dc*.err | grep -q 'runtime error\|AddressSanitizer\|LeakSanitizer'; then
    t_fail "no sanitizer report"
    cat "$tmp"/w3dc*.err | grep -A 24 'runtime error\|AddressSanitizer\|LeakSanitizer' | head -n 40
else
    t_pass "no sanitizer report"
fi
t_summary nginx
