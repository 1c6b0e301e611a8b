#!/usr/bin/env python3
"""Cross-check helper for the C BBA codec: runs the independent reference
codec $W3DC_SHARED/tools/bba_ref.py (BBA.md section 5).

  bba_ref_dump.py dump FILE...          decode each stream, print canonical text
  bba_ref_dump.py sets FILE             the 'set' lines of `w3dc decode FILE`
  bba_ref_dump.py gen SEED MODE FILE    write bba_ref's random test stream

Canonical text (tests/unit/test_bba.c prints the same from the C decoder):
  "F type keyFrameIndex numUpdatedBones" per frame, then per listed bone
  "B boneIndex" followed by " component:value" for each value sent (canonical
  component index 0..15, value as %.17g), then "E frames" at the end.
"""
import os, random, sys

sys.path.insert(0, os.path.join(os.environ.get('W3DC_SHARED', '../shared'), 'tools'))
import bba_ref  # noqa: E402


def dump(path):
    data = open(path, 'rb').read()
    h, pos = bba_ref.read_header(data)
    st = bba_ref.CodecState(len(h['bones']))
    out, n = [], 0
    while pos < len(data):
        ftype, kfi, ups, pos = bba_ref.decode_frame(h, st, data, pos)
        out.append('F %d %d %d' % (ftype, kfi, len(ups)))
        for bone, vals in ups:
            out.append('B %d' % bone + ''.join(' %d:%.17g' % (c, vals[c]) for c in sorted(vals)))
        n += 1
    out.append('E %d' % n)
    return '\n'.join(out) + '\n'


NAMES = [c[0] for c in bba_ref.COMPONENTS]


def sets(path):
    """One line per listed bone: 'set BONEID name=value...' (%.9g), as the
    frame part of the `w3dc decode` dump (docs/DUMPS.md)."""
    data = open(path, 'rb').read()
    h, pos = bba_ref.read_header(data)
    st = bba_ref.CodecState(len(h['bones']))
    out = []
    while pos < len(data):
        _, _, ups, pos = bba_ref.decode_frame(h, st, data, pos)
        for bone, vals in ups:
            out.append('set %d' % h['bones'][bone][0] +
                       ''.join(' %s=%.9g' % (NAMES[c], vals[c]) for c in sorted(vals)))
    return '\n'.join(out) + '\n'


def gen(seed, mode, path):
    h, frames = bba_ref._random_stream(random.Random(seed), mode)
    st = bba_ref.CodecState(len(h['bones']))
    blob = bba_ref.write_header(h) + b''.join(bba_ref.encode_frame(h, st, *fr) for fr in frames)
    open(path, 'wb').write(blob)


if __name__ == '__main__':
    if sys.argv[1] == 'dump':
        for p in sys.argv[2:]:
            sys.stdout.write(dump(p))
    elif sys.argv[1] == 'sets':
        sys.stdout.write(sets(sys.argv[2]))
    else:
        gen(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])
