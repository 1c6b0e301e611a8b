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
    t_summary findings
    exit 0
fi
srv_content
srv_config '"limits": {"timeout_s": 3}'
srv_start || { t_fail "server starts"; t_summary findings; exit 1; }

# F3: the idle timeout restarts with every byte, so a client that sends
# its headers a byte a second holds its connection as long as it likes;
# 1024 of them (limits.connections) lock everyone else out.
srv_start
out=$(python3 "$root/tests/load/slowclient.py" --port "$port" --slow 20 --seconds 12 --interval 1)
echo "     $out"
t_check "F3: 20 slow-loris connections ended by the server within 12 s (timeout_s 3)" \
    test "$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['closed_by_server'])" "$out")" = 20
srv_stop

t_summary findings
