#!/usr/bin/env bash
# Runs every test suite and adds up their summaries.  Each suite prints, as
# its last summary line, "NAME: N passed, N failed, N skipped"; a suite that
# exits non-zero without such a line counts as one failure.  The last line
# printed here is the project's summary "N passed, N failed, N skipped".
#
#   tests/run.sh [SUITE...]     suites: unit conformance pack check anim js render integration
#                               load faults live docker nginx browser fuzz
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
: "${W3DC_SHARED:=$root/../shared}"
export W3DC_BIN W3DC_SHARED
cd "$root" || exit 2
logs=$root/build/test-logs
mkdir -p "$logs"

suites=("$@")
[ ${#suites[@]} -gt 0 ] || suites=(unit conformance pack check anim js render integration load faults live docker nginx browser fuzz)

run_suite() {
    case $1 in
        unit) "$W3DC_BIN/unit-tests" ;;
        *) if [ -x "$here/$1/run.sh" ]; then "$here/$1/run.sh"; else echo "$1: 0 passed, 0 failed, 0 skipped"; fi ;;
    esac
}

total_p=0 total_f=0 total_s=0
for suite in "${suites[@]}"; do
    echo "=== $suite"
    run_suite "$suite" 2>&1 | tee "$logs/$suite.log"
    rc=${PIPESTATUS[0]}
    line=$(grep -E '^([A-Za-z0-9_-]+: )?[0-9]+ passed, [0-9]+ failed' "$logs/$suite.log" | tail -n 1)
    if [ -z "$line" ]; then
        echo "$suite: no summary line (exit $rc): counted as 1 failure"
        total_f=$((total_f + 1))
        continue
    fi
    p=$(grep -oE '[0-9]+ passed' <<<"$line" | grep -oE '[0-9]+')
    f=$(grep -oE '[0-9]+ failed' <<<"$line" | grep -oE '[0-9]+')
    s=$(grep -oE '[0-9]+ skipped' <<<"$line" | grep -oE '[0-9]+' || echo 0)
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
        echo "$suite: exit $rc with no failure counted: counted as 1 failure"
        f=1
    fi
    total_p=$((total_p + p)) total_f=$((total_f + f)) total_s=$((total_s + s))
done
echo "$total_p passed, $total_f failed, $total_s skipped"
[ "$total_f" -eq 0 ]
