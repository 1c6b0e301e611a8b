# Shared helpers for the shell test suites (integration, nginx, conformance).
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
t_summary() { echo "$1: $t__p passed, $t__f failed, $t__s skipped"; [ "$t__f" -eq 0 ]; }
# t_wait_up URL PID: true once URL answers (within 10 s), false when PID
# exits first or it never does.
t_wait_up() {
    local i
    for i in $(seq 1 100); do
        curl -fsS "$1" >/dev/null 2>&1 && return 0
        kill -0 "$2" 2>/dev/null || return 1
        sleep 0.1
    done
    return 1
}
# A free TCP port on the loopback.
t_free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])' 2>/dev/null || echo $((20000 + RANDOM % 20000)); }
