#!/usr/bin/env bash
# SC3DMC conformance against the reference vectors in ../shared:
#   decode/CASE  `w3dc decode CASE.s3d` equals the reference decoder's decoded.txt
#                (apart from '#' comment lines);
#   encode/CASE  `w3dc encode input.raw.txt` with the case's parameters (log.txt,
#                first line) is byte-identical to the reference CASE.s3d.
# Where the reference encoder fails (README of the vectors) the better behaviour is
# tested instead: h4a (a triangle repeating a vertex) must encode, with a warning,
# to a stream that decodes to the input minus that triangle; h5 (a 300-triangle fan
# that the reference corrupts) must encode to a stream that the reference decoder
# decodes (decoded_validfan_pymodel.txt) and equal the model's valid stream.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
w3dc=$W3DC_BIN/w3dc
if ! t_have_shared || [ ! -d "$W3DC_SHARED/vectors/sc3dmc" ]; then
    t_skip "sc3dmc vectors: ../shared is absent (set W3DC_SHARED)"
    t_summary conformance
    exit
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# same_dump GOT EXPECTED: equal apart from '#' lines
same_dump() { cmp -s <(grep -v '^#' "$1") <(grep -v '^#' "$2"); }

for dir in "$W3DC_SHARED"/vectors/sc3dmc/*/ "$W3DC_SHARED"/vectors/sc3dmc-real/*/; do
    case=$(basename "$dir")
    s3d=$dir/$case.s3d
    args=$(head -n 1 "$dir/log.txt" | sed 's/^encoder args: //')
    if [ -f "$dir/decoded.txt" ]; then
        if "$w3dc" decode "$s3d" -o "$tmp/dump.txt" 2>"$tmp/err" &&
            same_dump "$tmp/dump.txt" "$dir/decoded.txt"; then
            t_pass "decode/$case"
        else
            t_fail "decode/$case: $(head -c 300 "$tmp/err")"
        fi
        # shellcheck disable=SC2086 # args holds several options
        if "$w3dc" encode "$dir/input.raw.txt" -o "$tmp/out.s3d" $args 2>"$tmp/err" &&
            cmp -s "$tmp/out.s3d" "$s3d"; then
            t_pass "encode/$case"
        else
            t_fail "encode/$case: $(head -c 300 "$tmp/err") $(cmp "$tmp/out.s3d" "$s3d" 2>&1 | head -n 1)"
        fi
        continue
    fi
    case $case in
    h4a_*)
        # shellcheck disable=SC2086
        if "$w3dc" encode "$dir/input.raw.txt" -o "$tmp/out.s3d" $args 2>"$tmp/err" &&
            grep -q 'warning: triangle .* repeats vertex' "$tmp/err" &&
            "$w3dc" decode "$tmp/out.s3d" -o "$tmp/dump.txt" &&
            python3 "$here/same_mesh.py" "$dir/input.raw.txt" "$tmp/dump.txt" 2>>"$tmp/err"; then
            t_pass "encode/$case: degenerate triangle dropped, the rest decodes to the input"
        else
            t_fail "encode/$case: $(head -c 300 "$tmp/err")"
        fi
        ;;
    h5_*)
        if "$w3dc" decode "$dir/${case}_validfan_pymodel.s3d" -o "$tmp/dump.txt" 2>"$tmp/err" &&
            same_dump "$tmp/dump.txt" "$dir/decoded_validfan_pymodel.txt"; then
            t_pass "decode/$case (valid large fan)"
        else
            t_fail "decode/$case (valid large fan): $(head -c 300 "$tmp/err")"
        fi
        # shellcheck disable=SC2086
        if "$w3dc" encode "$dir/input.raw.txt" -o "$tmp/out.s3d" $args 2>"$tmp/err" &&
            cmp -s "$tmp/out.s3d" "$dir/${case}_validfan_pymodel.s3d"; then
            t_pass "encode/$case: fan of 300 triangles coded correctly"
        else
            t_fail "encode/$case: $(head -c 300 "$tmp/err")"
        fi
        ;;
    *) t_skip "$case: no decoded.txt" ;;
    esac
done
t_summary conformance
