#!/usr/bin/env bash
# make bench: every bench/*.sh in turn (or the ones named), each printing its
# own table of figures and ratios to the baseline its issue names.  Output is
# also kept in build/bench/<name>.txt.  Benchmarks report; they never fail a
# build on a figure.
#
#   bench/run.sh [NAME...]      names: sc3dmc bba js pack render server browser live
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
: "${W3DC_BIN:=$root/build/bin}"
export W3DC_BIN
mkdir -p "$root/build/bench"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
    for f in "$here"/*.sh; do
        n=$(basename "$f" .sh)
        [ "$n" = run ] || names+=("$n")
    done
fi
status=0
for n in "${names[@]}"; do
    echo "=== bench $n"
    if [ ! -x "$here/$n.sh" ]; then
        echo "bench $n: no bench/$n.sh"
        status=1
        continue
    fi
    "$here/$n.sh" 2>&1 | tee "$root/build/bench/$n.txt"
    [ "${PIPESTATUS[0]}" -eq 0 ] || { echo "bench $n: exited with an error"; status=1; }
done
exit $status
