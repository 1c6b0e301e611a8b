#!/usr/bin/env bash
# The `w3dc check` and `w3dc decode FILE.anm` suite: a package made by
# `w3dc pack` from ../shared/content, then broken one way at a time (missing
# files, symlinks out of the folder, directories, truncated streams, bad
# URLs, the strict stream rule); exit codes and the exact problem lines.
# ANM dumps are cross-checked with ../shared/tools/anm_ref.py both ways.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../lib.sh"
w3dc=$W3DC_BIN/w3dc
tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-check.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

# expect NAME STATUS EXPECTED_OUTPUT CMD...: the exit status and stdout, exactly.
expect() {
    local name=$1 status=$2 want=$3 got rc
    shift 3
    got=$("$@" 2>/dev/null); rc=$?
    if [ "$rc" -eq "$status" ] && [ "$got" = "$want" ]; then
        t_pass "$name"
    else
        t_fail "$name: exit $rc (want $status)"
        diff <(echo "$want") <(echo "$got") | sed 's/^/    /'
    fi
}

# Usage.
expect check_usage_no_args 2 "" "$w3dc" check
expect check_usage_bad_option 2 "" "$w3dc" check --frobnicate x.json
t_check check_help "$w3dc" check --help >/dev/null
expect check_missing_package 1 "$tmp/none.json: No such file or directory" "$w3dc" check "$tmp/none.json"

if ! t_have_shared || ! command -v python3 >/dev/null; then
    t_skip "check_packages: ../shared or python3 is missing"
    t_summary check
    exit
fi

src=$W3DC_SHARED/content/CesiumMan/glTF/CesiumMan.gltf
good=$tmp/good
if ! "$w3dc" pack "$src" -o "$good" >/dev/null 2>&1; then
    t_fail "check_packages: w3dc pack $src failed"
    t_summary check
    exit
fi
pkg=CesiumMan.json
# fresh NAME: a copy of the good package in $tmp/NAME.
fresh() { rm -rf "${tmp:?}/$1"; cp -r "$good" "$tmp/$1"; echo "$tmp/$1"; }
# edit_json FILE PYTHON: runs PYTHON with `p` the parsed package, then saves it.
edit_json() {
    python3 -c 'import json, sys
p = json.load(open(sys.argv[1]))
exec(sys.argv[2])
json.dump(p, open(sys.argv[1], "w"))' "$1" "$2"
}
S='object.shapes[0]'

expect check_valid 0 "$good/$pkg: ok (4 files)" "$w3dc" check "$good/$pkg"
# A relative path and a folder with a trailing component work too.
expect check_relative_path 0 "$pkg: ok (4 files)" bash -c "cd '$good' && '$w3dc' check $pkg"

d=$(fresh missing); rm "$d/CesiumMan_0_0.bba"
expect check_missing_stream 1 \
    "$d/$pkg: $S.animation.bba_streams[0].fileName: CesiumMan_0_0.bba: No such file or directory" \
    "$w3dc" check "$d/$pkg"

d=$(fresh escape); echo outside >"$tmp/outside.jpg"; rm "$d/CesiumMan.jpg"
ln -s ../outside.jpg "$d/CesiumMan.jpg"
expect check_symlink_outside 1 \
    "$d/$pkg: $S.materials[0].texture: CesiumMan.jpg: resolves to $(realpath "$tmp")/outside.jpg, outside the package folder $(realpath "$d")" \
    "$w3dc" check "$d/$pkg"

d=$(fresh inside); mkdir "$d/tex"; mv "$d/CesiumMan.jpg" "$d/tex/"; ln -s tex/CesiumMan.jpg "$d/CesiumMan.jpg"
expect check_symlink_inside 0 "$d/$pkg: ok (4 files)" "$w3dc" check "$d/$pkg"

d=$(fresh directory); rm "$d/CesiumMan.jpg"; mkdir "$d/CesiumMan.jpg"
expect check_directory 1 "$d/$pkg: $S.materials[0].texture: CesiumMan.jpg: not a regular file" \
    "$w3dc" check "$d/$pkg"

d=$(fresh notimage); echo "not an image" >"$d/CesiumMan.jpg"
expect check_not_an_image 1 \
    "$d/$pkg: $S.materials[0].texture: CesiumMan.jpg: not a PNG, JPEG, GIF, BMP or WebP image" \
    "$w3dc" check "$d/$pkg"

d=$(fresh badanm); anm_size=$(stat -c %s "$d/CesiumMan_0.anm"); truncate -s 100 "$d/CesiumMan_0.anm"
expect check_truncated_anm 1 \
    "$d/$pkg: $S.animation.anm_filename: CesiumMan_0.anm: offset 7: AnimationAtom.size is $anm_size, the data has 100 bytes" \
    "$w3dc" check "$d/$pkg"

# A truncated mesh or stream: one line naming the field and the file.
d=$(fresh badmesh); truncate -s 1000 "$d/CesiumMan_0.s3d"
out=$("$w3dc" check "$d/$pkg"); rc=$?
if [ $rc -eq 1 ] && [ "$(wc -l <<<"$out")" -eq 1 ] && [[ $out == "$d/$pkg: $S.filename: CesiumMan_0.s3d: "* ]]; then
    t_pass check_truncated_mesh
else t_fail "check_truncated_mesh: exit $rc: $out"; fi
d=$(fresh badbba); truncate -s 200 "$d/CesiumMan_0_0.bba"
out=$("$w3dc" check "$d/$pkg"); rc=$?
if [ $rc -eq 1 ] && [ "$(wc -l <<<"$out")" -eq 1 ] &&
    [[ $out == "$d/$pkg: $S.animation.bba_streams[0].fileName: CesiumMan_0_0.bba: "* ]]; then
    t_pass check_truncated_bba
else t_fail "check_truncated_bba: exit $rc: $out"; fi

# Every problem, one line each (the files whose URLs are refused are not read).
d=$(fresh many)
edit_json "$d/$pkg" 's = p["object"]["shapes"][0]
s["filename"] = "../CesiumMan_0.s3d"
s["materials"][0]["diffuse"] = [1, 2, 1]
s["animation"]["bba_streams"][0]["fileName"] = "clips\\walk.bba"
del p["object"]["name"]'
expect check_all_problems 1 "$d/$pkg: object.name: missing (expected a string)
$d/$pkg: $S.filename: the URL has a '..' segment (it would leave the package folder)
$d/$pkg: $S.materials[0].diffuse[1]: expected a number in 0..1, got 2
$d/$pkg: $S.animation.bba_streams[0].fileName: the URL has a backslash (the separator is '/')" \
    "$w3dc" check "$d/$pkg"

# Two streams: fine by default, refused by --strict (the seed's one-stream rule).
d=$(fresh twoclips)
edit_json "$d/$pkg" 'a = p["object"]["shapes"][0]["animation"]
a["bba_streams"].append({"name": "again", "fileName": a["bba_streams"][0]["fileName"]})'
expect check_two_streams 0 "$d/$pkg: ok (5 files)" "$w3dc" check "$d/$pkg"
expect check_two_streams_strict 1 \
    "$d/$pkg: $S.animation.bba_streams: 2 streams: a strict package has one animation stream" \
    "$w3dc" check --strict "$d/$pkg"

# Several packages: the status covers all of them.
expect check_several 1 "$good/$pkg: ok (4 files)
$tmp/none.json: No such file or directory" "$w3dc" check "$good/$pkg" "$tmp/none.json"

# ---- w3dc decode FILE.anm against anm_ref.py ----
tools=$W3DC_SHARED/tools
# The 17 fields of each bone as "id parent f0 .. f16", from a w3dc dump.
fields_of_dump() {
    awk '/^bone /{if (line) print line; line = $4 " " $6; next}
         /^(rotation|scale_orientation|center|translation|scale) /{for (i = 2; i <= NF; i++) line = line " " $i}
         /^end/{print line}' "$1"
}
# The same from anm_ref.read_anm.
fields_of_python() {
    python3 -c 'import sys
sys.path.insert(0, sys.argv[1]); import anm_ref
for b in anm_ref.read_anm(open(sys.argv[2], "rb").read())["skeletons"][0]:
    v = list(b["rotation"]) + list(b["scaleOrientation"]) + list(b["center"]) + list(b["translation"]) + list(b["scale"])
    print(" ".join([str(b["boneID"]), str(b["parentID"])] + ["%.9g" % f for f in v]))' "$tools" "$1"
}
"$w3dc" decode "$good/CesiumMan_0.anm" -o "$tmp/c.dump"
if diff <(fields_of_dump "$tmp/c.dump") <(fields_of_python "$good/CesiumMan_0.anm") >/dev/null &&
    [ "$(grep -c '^bone ' "$tmp/c.dump")" -eq 19 ]; then
    t_pass anm_c_written_python_read
else t_fail anm_c_written_python_read; fi
python3 -c 'import sys
sys.path.insert(0, sys.argv[1]); import anm_ref
open(sys.argv[2], "wb").write(anm_ref.example())' "$tools" "$tmp/py.anm"
"$w3dc" decode "$tmp/py.anm" -o "$tmp/py.dump"
if diff <(fields_of_dump "$tmp/py.dump") <(fields_of_python "$tmp/py.anm") >/dev/null &&
    grep -qx 'global 1 0 0 0 0 1 0 0 0 0 1 0 0 1.5 0 1' "$tmp/py.dump"; then
    t_pass anm_python_written_c_read
else t_fail anm_python_written_c_read; fi

# A little-endian legacy file: strict refuses it, --lenient reads it.
python3 -c 'import struct, sys
d = bytearray(open(sys.argv[1], "rb").read())
def sw(o, n): d[o:o + n] = d[o:o + n][::-1]
def hdr(o): sw(o, 3); sw(o + 3, 4); sw(o + 7, 4)
hdr(0); sw(11, 4); hdr(16); sw(27, 4)
for b in range(2):
    r = 31 + 87 * b
    sw(r, 4); sw(r + 4, 4); hdr(r + 8)
    for k in range(17): sw(r + 19 + 4 * k, 4)
open(sys.argv[2], "wb").write(d)' "$tmp/py.anm" "$tmp/le.anm"
if ! "$w3dc" decode "$tmp/le.anm" >/dev/null 2>&1 &&
    "$w3dc" decode "$tmp/le.anm" --lenient -o "$tmp/le.dump" &&
    grep -qx 'byte_order little' "$tmp/le.dump" &&
    diff <(fields_of_dump "$tmp/le.dump") <(fields_of_dump "$tmp/py.dump") >/dev/null; then
    t_pass anm_lenient_little_endian
else t_fail anm_lenient_little_endian; fi
expect anm_decode_usage 2 "" "$w3dc" decode "$tmp/py.anm" --bogus

t_summary check
