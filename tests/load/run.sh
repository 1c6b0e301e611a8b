#!/usr/bin/env bash
# Load suite: the real w3dc-server on the loopback under wrk and the slow
# client tool.  Every run is bounded in connections and seconds.  Passing
# means zero errors and the server still up and answering; the figures
# (requests, p99, RSS) are printed for docs/RELIABILITY.md, not judged.
#
#   tests/load/run.sh                   the short version (make test)
#   tests/load/soak.sh                  the long one (make soak)
# Sizes: LOAD_CONNS (1000), LOAD_SECONDS per route (10), SLOW_N (100),
# SLOW_SECONDS (15), SLOW_TIMEOUT_S (the server's idle timeout, 5),
# SLOW_HEADER_S (its header_timeout_s, 10 as by default; under
# SLOW_SECONDS - 2 so that the slow clients meet it), SOAK_SECONDS (0: no
# RSS soak).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
. "$root/tests/lib.sh"
. "$here/serve.sh"

LOAD_CONNS=${LOAD_CONNS:-1000}
LOAD_SECONDS=${LOAD_SECONDS:-10}
SLOW_N=${SLOW_N:-100}
SLOW_SECONDS=${SLOW_SECONDS:-15}
SLOW_TIMEOUT_S=${SLOW_TIMEOUT_S:-5}
SLOW_HEADER_S=${SLOW_HEADER_S:-10}
SOAK_SECONDS=${SOAK_SECONDS:-0}

if ! why=$(srv_have wrk); then
    t_skip "load: $why"
    t_summary load
    exit 0
fi
# wrk holds one descriptor per connection, the server as many.
ulimit -n $((LOAD_CONNS * 2 + 256)) 2>/dev/null || ulimit -n "$(ulimit -Hn)"
if [ "$(ulimit -n)" != unlimited ] && [ "$(ulimit -n)" -lt $((LOAD_CONNS + 64)) ]; then
    LOAD_CONNS=$(($(ulimit -n) - 64))
    echo "note: ulimit -n $(ulimit -n): $LOAD_CONNS connections"
fi

srv_content
srv_config "\"limits\": {\"connections\": $((LOAD_CONNS + SLOW_N + 64)), \"timeout_s\": $SLOW_TIMEOUT_S, \"header_timeout_s\": $SLOW_HEADER_S}"
srv_start || { t_fail "server starts"; t_summary load; exit 1; }
t_pass "server starts"

# wrk_case NAME PATH SECONDS: LOAD_CONNS keep-alive connections on one URL;
# passes with no socket error and no non-2xx/3xx answer.
wrk_case() {
    local out=$tmp/wrk.$1
    wrk -t2 -c"$LOAD_CONNS" -d"$3"s --timeout 10s --latency "$B$2" >"$out" 2>&1
    local reqs errs bad p99
    reqs=$(awk '/requests in/{print $1}' "$out")
    errs=$(awk -F'[ ,]+' '/Socket errors/{print $4 + $6 + $8 + $10}' "$out")
    bad=$(awk -F': *' '/Non-2xx/{print $2}' "$out")
    p99=$(awk '$1 == "99%"{print $2}' "$out")
    echo "     $1: $LOAD_CONNS connections, $3 s: ${reqs:-?} requests, ${errs:-0} socket errors, ${bad:-0} non-2xx, p99 ${p99:-?}"
    t_check "load $1: $LOAD_CONNS connections, zero errors" \
        test -n "$reqs" -a "${errs:-0}" = 0 -a "${bad:-0}" = 0
}

curl -sf -o /dev/null "$B/objects/grid/grid.s3d?repr=decoded"  # decoded once, then cached
rss0=$(srv_rss_kb)
wrk_case raw /objects/grid/grid.s3d "$LOAD_SECONDS"
wrk_case decoded "/objects/grid/grid.s3d?repr=decoded" "$LOAD_SECONDS"
wrk_case api /api/objects "$LOAD_SECONDS"
t_check "load: server up and answering after the load" curl -sf -m 10 -o /dev/null "$B/healthz"
echo "     RSS: ${rss0} KiB before the load, $(srv_rss_kb) KiB after"

# Slow loris: SLOW_N connections dribble headers a byte a second while a
# normal client fetches /healthz on fresh connections.  The normal client
# must be served without error, and the server must end every slow one
# (their headers are not in after SLOW_HEADER_S).
out=$(python3 "$here/slowclient.py" --port "$port" --slow "$SLOW_N" --seconds "$SLOW_SECONDS" --interval 1)
echo "     slow clients: $out"
field() { python3 -c "import json,sys; print(json.loads(sys.argv[1])['$1'])" "$out"; }
t_check "slow loris: normal clients served, none failed" \
    test "$(field normal)" -gt 0 -a "$(field normal_errors)" = 0
t_check "slow loris: the server ended all $SLOW_N (header_timeout_s $SLOW_HEADER_S)" \
    test "$(field closed_by_server)" = "$SLOW_N"
t_check "slow loris: server up and answering" curl -sf -m 10 -o /dev/null "$B/healthz"

# The soak: one keep-alive load for SOAK_SECONDS; RSS sampled every 10 s
# after a 30 s warm-up must stay within 10% of its first sample.
if [ "$SOAK_SECONDS" -gt 0 ]; then
    wrk -t2 -c100 -d"$SOAK_SECONDS"s --timeout 10s "$B/objects/grid/grid.s3d?repr=decoded" >"$tmp/wrk.soak" 2>&1 &
    wrk_pid=$!
    sleep 30
    first=$(srv_rss_kb) hi=$first lo=$first
    while kill -0 "$wrk_pid" 2>/dev/null; do
        sleep 10
        srv_alive || break
        r=$(srv_rss_kb)
        [ "$r" -gt "$hi" ] && hi=$r
        [ "$r" -lt "$lo" ] && lo=$r
    done
    wait "$wrk_pid"
    reqs=$(awk '/requests in/{print $1}' "$tmp/wrk.soak")
    errs=$(awk -F'[ ,]+' '/Socket errors/{print $4 + $6 + $8 + $10}' "$tmp/wrk.soak")
    bad=$(awk -F': *' '/Non-2xx/{print $2}' "$tmp/wrk.soak")
    echo "     soak: $SOAK_SECONDS s, ${reqs:-?} requests, ${errs:-0} socket errors, ${bad:-0} non-2xx; RSS $first KiB at 30 s, $lo..$hi KiB after"
    t_check "soak: zero errors" test -n "$reqs" -a "${errs:-0}" = 0 -a "${bad:-0}" = 0
    t_check "soak: RSS within 10% of its value at 30 s" test $((hi * 10)) -le $((first * 11)) -a $((lo * 10)) -ge $((first * 9))
fi

srv_stop
t_check "server stops cleanly on SIGTERM" test "$stop_rc" = 0
t_summary load
