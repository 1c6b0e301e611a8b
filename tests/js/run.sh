#!/usr/bin/env bash
# The JavaScript suite: node's built-in test runner on tests/js/*.test.mjs.
# Prints one "ok NAME" / "FAIL NAME" / "skip NAME: why" line per test and
# ends with "js: N passed, N failed, N skipped" (from node's TAP summary).
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
: "${W3DC_SHARED:=$root/../shared}"
: "${W3DC_BIN:=$root/build/bin}"
export W3DC_SHARED W3DC_BIN

if ! command -v node >/dev/null; then
    echo "skip js: node not found"
    echo "js: 0 passed, 0 failed, 1 skipped"
    exit 0
fi

log=$(mktemp)
trap 'rm -f "$log"' EXIT
cd "$root" || exit 2
node --test --test-reporter=tap tests/js/*.test.mjs >"$log" 2>&1
rc=$?

# "ok 3 - name # SKIP why" at any depth; failures keep their details.
awk '
    /^ *ok [0-9]+ - .* # SKIP/ { sub(/^ *ok [0-9]+ - /, ""); sub(/ # SKIP */, ": "); print "skip " $0; next }
    /^ *ok [0-9]+ - /          { sub(/^ *ok [0-9]+ - /, ""); print "ok   " $0; next }
    /^ *not ok [0-9]+ - /      { sub(/^ *not ok [0-9]+ - /, ""); print "FAIL " $0; fail = 1; next }
    fail && /^ *(error|expected|actual|location):/ { print "     " $0 }
    /^ *\.\.\.$/ { fail = 0 }
' "$log"

count() { sed -n "s/^# $1 \([0-9]*\)$/\1/p" "$log" | tail -n 1; }
pass=$(count pass) failed=$(count fail) skipped=$(count skipped)
if [ -z "$pass" ]; then
    cat "$log"
    echo "js: 0 passed, 1 failed, 0 skipped"
    exit 1
fi
echo "js: $pass passed, $failed failed, $skipped skipped"
[ "$rc" -eq 0 ] && [ "$failed" -eq 0 ]
