# Sourced by tests/load/run.sh, tests/load/soak.sh and tests/faults/run.sh:
# a small content folder made by `w3dc encode`, a configuration, and the
# real w3dc-server on a free loopback port, started and stopped by pid.
# Needs tests/lib.sh sourced first; sets tmp, port, B, pid.
: "${W3DC_BIN:=$root/build/bin}"
SERVER=${W3DC_SERVER:-$W3DC_BIN/w3dc-server}
W3DC=$W3DC_BIN/w3dc
. "$root/tests/integration/content.sh"

# True when the binaries and tools are there; else says what is missing.
srv_have() {
    local t
    for t in "$SERVER" "$W3DC"; do [ -x "$t" ] || { echo "needs $t"; return 1; }; done
    for t in curl python3 "$@"; do command -v "$t" >/dev/null || { echo "needs $t"; return 1; }; done
}

t_tmpdir srv
tmp=$t_tmp
pid=""

# srv_grid N OUT.s3d: an N x N grid of quads ((N+1)^2 vertices), encoded.
srv_grid() {
    grid_raw "$1" >"$tmp/grid.raw.txt"
    "$W3DC" encode "$tmp/grid.raw.txt" -o "$2" >/dev/null
}

# srv_package DIR ID MESH: a package naming one mesh, no texture.
srv_package() {
    cat >"$1/$2.json" <<JSON
{"object": {"name": "$2", "shapes": [{"filename": "$3",
  "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
  "materials": [{"texture": null, "diffuse": [0.5, 0.5, 0.5]}]}]}}
JSON
}

# srv_content: content/grid (a 60x60 grid) and a viewer folder.
srv_content() {
    mkdir -p "$tmp/content/grid" "$tmp/www" "$tmp/cache"
    srv_grid 60 "$tmp/content/grid/grid.s3d"
    srv_package "$tmp/content/grid" grid grid.s3d
    echo '<!doctype html><title>w3dc</title>' >"$tmp/www/index.html"
}

# srv_config [EXTRA-JSON-FIELDS]: the configuration file.
srv_config() {
    cat >"$tmp/w3dc.json" <<JSON
{"www": "$tmp/www", "access_log": "", "log_level": "warn",
 "threads": 3, "decode_jobs": 2, "watch_debounce_ms": 50 ${1:+, $1}}
JSON
}

port=$(t_free_port)
B=http://127.0.0.1:$port
# srv_start [CACHE-DIR]: starts the server, waits for /healthz.
srv_start() {
    t_spawn "$SERVER" --config "$tmp/w3dc.json" --content "$tmp/content" \
        --cache "${1:-$tmp/cache}" --listen "127.0.0.1:$port" 2>>"$tmp/server.err"
    pid=$t_pid
    t_wait_healthz "$B" "$pid" && return 0
    echo "server did not start:"; tail -5 "$tmp/server.err"; return 1
}
# srv_stop: SIGTERM and wait; the exit status in $stop_rc.
srv_stop() { t_stop "$pid"; stop_rc=$t_rc; pid=""; }
# srv_alive: the server process is still running (else its last words).
srv_alive() {
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && return 0
    echo "     server gone; its stderr ends with:"; tail -5 "$tmp/server.err" | sed 's/^/     | /'
    return 1
}
# srv_rss_kb: the server's resident set in KiB.
srv_rss_kb() { awk '/^VmRSS:/{print $2}' "/proc/$pid/status"; }
