# Shared helpers for the shell test suites (integration, nginx, conformance,
# the server suites).
# Source it; call t_pass/t_fail/t_skip per case and t_summary SUITE at the end.
# W3DC_BIN and W3DC_SHARED come from tests/run.sh.
t__p=0 t__f=0 t__s=0
t_pass() { t__p=$((t__p + 1)); echo "ok   $*"; }
t_fail() { t__f=$((t__f + 1)); echo "FAIL $*"; }
t_skip() { t__s=$((t__s + 1)); echo "skip $*"; }
# t_check NAME CMD...: passes when CMD succeeds.
t_check() { local name=$1; shift; if "$@"; then t_pass "$name"; else t_fail "$name"; fi; }
# True when ../shared is there; otherwise says why the caller skips.
t_have_shared() { [ -d "${W3DC_SHARED:-}" ]; }
# t_cases NAME OUT COMMAND...: runs COMMAND (a node script that prints
# ok/FAIL/skip lines, as tests/browser's do), its output also into OUT, and
# counts those lines; exiting abnormally with no FAIL line fails NAME.
t_cases() {
    local name=$1 out=$2 rc
    shift 2
    "$@" 2>&1 | tee "$out"
    rc=${PIPESTATUS[0]}
    t__p=$((t__p + $(grep -c '^ok ' "$out")))
    t__f=$((t__f + $(grep -c '^FAIL ' "$out")))
    t__s=$((t__s + $(grep -c '^skip ' "$out")))
    if [ "$rc" -ne 0 ] && ! grep -q '^FAIL ' "$out"; then
        t_fail "$name exited abnormally"
    fi
}
t_summary() { echo "$1: $t__p passed, $t__f failed, $t__s skipped"; [ "$t__f" -eq 0 ]; }
# A free TCP port on the loopback.
t_free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])' 2>/dev/null || echo $((20000 + RANDOM % 20000)); }

# ---- servers: start, wait, clean up ------------------------------------------------
# t_tmpdir NAME: a new temporary folder in $t_tmp; on exit every process
# that t_spawn started is killed (by its pid) and the folder removed
# (kept, and named, with W3DC_KEEP_TMP set).  Replaces any EXIT trap.
t__pids=()
t_tmpdir() {
    t_tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-$1.XXXXXX")
    trap t__cleanup EXIT
}
t__cleanup() {
    local p
    for p in "${t__pids[@]}"; do kill "$p" 2>/dev/null; done
    for p in "${t__pids[@]}"; do wait "$p" 2>/dev/null; done
    if [ -n "${W3DC_KEEP_TMP:-}" ]; then echo "kept $t_tmp"; else rm -rf "$t_tmp"; fi
}
# t_spawn CMD...: runs CMD in the background; its pid in $t_pid, killed on exit.
t_spawn() { "$@" & t_pid=$!; t__pids+=("$t_pid"); }
# t_wait_healthz URL [PID]: waits (10 s at most) until URL/healthz answers;
# fails sooner when process PID has ended.
t_wait_healthz() {
    local _
    for _ in $(seq 100); do
        curl -sf "$1/healthz" >/dev/null 2>&1 && return 0
        [ -n "${2:-}" ] && ! kill -0 "$2" 2>/dev/null && return 1
        sleep 0.1
    done
    return 1
}
# t_wait_all PID...: waits for each; true when every one exited 0.
t_wait_all() { local p ok=0; for p in "$@"; do wait "$p" || ok=1; done; return $ok; }
# t_stop PID: SIGTERM, then its exit status in $t_rc.
t_stop() { kill -TERM "$1" 2>/dev/null; wait "$1"; t_rc=$?; }
