#!/usr/bin/env bash
# The fuzz suite of make test: replays every committed corpus file
# (tests/fuzz/corpus/<target>/*, regressions included) through its target,
# built without libFuzzer as $W3DC_BIN/replay_<target>.
#   tests/fuzz/run.sh                 replay (make test)
#   tests/fuzz/run.sh BINDIR SECONDS  run the libFuzzer builds (make fuzz)
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
if [ $# -eq 2 ]; then
    for bin in "$1"/fuzz_*; do
        t=${bin##*/fuzz_}
        mkdir -p "$here/corpus/$t" "$here/findings/$t"
        dict=(); [ -f "$here/$t.dict" ] && dict=(-dict="$here/$t.dict")
        echo "fuzzing $t for $2 s"
        "$bin" -max_total_time="$2" -artifact_prefix="$here/findings/$t/" "${dict[@]}" \
            "$here/findings/$t" "$here/corpus/$t" 2>&1 | grep -E '^(#[0-9]+.*DONE|==|SUMMARY|Done)' || true
    done
    exit 0
fi
for src in "$here"/fuzz_*.c; do
    [ -e "$src" ] || continue
    t=$(basename "$src" .c); t=${t#fuzz_}
    files=("$here/corpus/$t"/*)
    if [ ! -e "${files[0]}" ]; then t_fail "$t: no corpus in tests/fuzz/corpus/$t"; continue; fi
    if "$W3DC_BIN/replay_$t" "${files[@]}" >/dev/null 2>"$W3DC_BIN/../replay_$t.err"; then
        t_pass "$t: ${#files[@]} corpus files replayed"
    else
        t_fail "$t: replay failed"; tail -20 "$W3DC_BIN/../replay_$t.err"
    fi
done
t_summary fuzz
