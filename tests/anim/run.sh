#!/usr/bin/env bash
# The anim suite: the BBA and pose command lines against independent
# references.
#   - `w3dc decode` of streams written by ../shared/tools/bba_ref.py prints
#     the values bba_ref.py decodes (both coding modes);
#   - `w3dc decode` refuses corrupt streams with exit 1, a message and no dump;
#   - CesiumMan end to end: `w3dc pack` -> .s3d/.anm/.bba -> `w3dc pose`
#     matches an independent glTF skinning of the source (the pack suite's
#     tests/pack/reference.py) at several times, looping included; a wrong
#     time must not match.
# The C-level cross-checks (bit-exact values, both directions) are the unit
# tests bba_python_cross and pose_cesium_man_end_to_end.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
w3dc=$W3DC_BIN/w3dc
tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-anim.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

have_python() { command -v python3 >/dev/null 2>&1; }

# --- w3dc decode vs bba_ref.py
if ! have_python || ! t_have_shared || [ ! -r "$W3DC_SHARED/tools/bba_ref.py" ]; then
    t_skip "decode_bba_ref_streams: python3 or ../shared/tools/bba_ref.py missing"
else
    ok=1
    for seed in 1 2 3 4 5 6; do
        mode=$((seed % 2)) f=$tmp/ref$seed.bba
        python3 "$here/bba_ref_dump.py" gen "$seed" "$mode" "$f" &&
            "$w3dc" decode "$f" >"$f.dump" &&
            python3 "$here/bba_ref_dump.py" sets "$f" >"$f.sets" &&
            grep '^set ' "$f.dump" | cmp -s - "$f.sets" || { ok=0; echo "    stream $seed (mode $mode) differs"; }
    done
    [ $ok = 1 ] && t_pass "decode_bba_ref_streams: 6 streams, modes 0 and 1" || t_fail "decode_bba_ref_streams"
fi

# --- w3dc decode on corrupt input
if [ -e "$tmp/ref1.bba" ]; then
    size=$(stat -c %s "$tmp/ref1.bba")
    head -c $((size - 3)) "$tmp/ref1.bba" >"$tmp/cut.bba"
    "$w3dc" decode "$tmp/cut.bba" >"$tmp/cut.out" 2>"$tmp/cut.err"
    rc=$?
    [ $rc = 1 ] && [ ! -s "$tmp/cut.out" ] && grep -q 'runs past the end' "$tmp/cut.err" &&
        t_pass "decode_truncated: exit 1, $(cat "$tmp/cut.err")" || t_fail "decode_truncated (exit $rc)"
    printf 'BBA2' >"$tmp/magic.bba"
    "$w3dc" decode "$tmp/magic.bba" >/dev/null 2>"$tmp/magic.err"
    rc=$?
    [ $rc = 1 ] && grep -q "not a BBA stream" "$tmp/magic.err" &&
        t_pass "decode_bad_magic" || t_fail "decode_bad_magic (exit $rc)"
    "$w3dc" decode "$tmp/ref1.bba" --bogus >/dev/null 2>&1
    [ $? = 2 ] && t_pass "decode_usage" || t_fail "decode_usage"
else
    t_skip "decode_truncated: no stream to cut"
fi

# --- CesiumMan: pack, decode with the skeleton, pose vs glTF
gltf=${W3DC_SHARED:-}/content/CesiumMan/glTF/CesiumMan.gltf
if ! have_python || [ ! -r "$gltf" ]; then
    t_skip "cesium_man: python3 or ../shared/content/CesiumMan missing"
    t_summary anim
    exit
fi
if ! "$w3dc" pack "$gltf" -o "$tmp/cm" >"$tmp/pack.log" 2>&1; then
    t_fail "cesium_man_pack"; tail -5 "$tmp/pack.log"
    t_summary anim
    exit
fi
pkg=$tmp/cm/CesiumMan.json
bba=$(ls "$tmp"/cm/*.bba | head -1) anm=$(ls "$tmp"/cm/*.anm | head -1)
"$w3dc" decode "$bba" --anm "$anm" >"$tmp/cm.dump" 2>&1
frames=$(sed -n 's/^output_frames //p' "$tmp/cm.dump")
bones=$(sed -n 's/^bones //p' "$tmp/cm.dump")
read -r fps_num fps_den < <(sed -n 's/^frame_rate //p' "$tmp/cm.dump")
[ "$(grep -c '^pose ' "$tmp/cm.dump")" = "$frames" ] &&
    [ "$(grep -c '^global ' "$tmp/cm.dump")" = $((frames * bones)) ] && [ "$(tail -1 "$tmp/cm.dump")" = end ] &&
    t_pass "decode_cesium_man_with_anm: $frames poses x $bones global matrices" ||
    t_fail "decode_cesium_man_with_anm"

# 12-bit positions over the 1.8 m figure: 0.4 mm per axis; the animation
# adds well under 1 mm (pose_cesium_man_end_to_end bounds it).
tol=0.002
reference=$here/../pack/reference.py
# pose_matches NAME TIME GLTF_TIME [OPTIONS...]: `w3dc pose` at TIME and the
# glTF's first clip at GLTF_TIME are the same point set within tol (both ways:
# the orders differ); NAME.cmp says the largest distance.
pose_matches() {
    local name=$1 t=$2 ref=$3 worst diag; shift 3
    "$w3dc" pose "$pkg" --time "$t" "$@" >"$tmp/$name.txt" 2>"$tmp/$name.err" &&
        python3 "$reference" skin "$gltf" clip0 "$ref" >"$tmp/$name.ref" &&
        read -r worst diag < <(python3 "$reference" distance "$tmp/$name.txt" "$tmp/$name.ref") || return 2
    echo "$(wc -l <"$tmp/$name.txt") vertices, largest distance $worst (tolerance $tol)" >"$tmp/$name.cmp"
    python3 -c "import sys; sys.exit(0 if $worst <= $tol else 1)"
}
for t in 0 0.5 1.3 2.0; do
    if pose_matches "t$t" "$t" "$t" --clamp; then
        t_pass "pose_cesium_man t=$t: $(cat "$tmp/t$t.cmp")"
    else
        t_fail "pose_cesium_man t=$t"; cat "$tmp/t$t.cmp" "$tmp/t$t.err"
    fi
done
# looping: the clip repeats every output_frames / fps seconds (BBA.md §5.6)
period=$(python3 -c "print($frames * $fps_den / $fps_num)")
t=$(python3 -c "print($period + 0.5)")
pose_matches loop "$t" 0.5 && t_pass "pose_cesium_man_loop t=$t: $(cat "$tmp/loop.cmp")" ||
    t_fail "pose_cesium_man_loop t=$t"
# the comparison tells poses 40 ms apart from each other
pose_matches wrong 1.0 1.04 && t_fail "pose_cesium_man_wrong_time: matched" ||
    t_pass "pose_cesium_man_wrong_time: refused ($(cat "$tmp/wrong.cmp"))"
"$w3dc" pose "$pkg" >/dev/null 2>&1
[ $? = 2 ] && t_pass "pose_usage: no --time" || t_fail "pose_usage"
"$w3dc" pose "$pkg" --time 0 --shape 9 >/dev/null 2>&1
[ $? = 1 ] && t_pass "pose_bad_shape" || t_fail "pose_bad_shape"
t_summary anim
