#!/usr/bin/env python3
"""Samples the first animation of a glTF file at FPS for bench/bba_bench.c:
the skin's joints (in skin order) as bones, their rest pose, then every
joint's local TRS at t = k / FPS for k = 0 .. floor(duration * FPS).

  bba_samples.py FILE.gltf FPS > samples.txt

Output: "bones N frames F fps FPS", N lines "tx ty tz qx qy qz qw sx sy sz"
(rest pose), F*N such lines (frame after frame).  The glTF evaluation is
tests/pack/reference.py's."""
import os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests', 'pack'))
import reference  # noqa: E402


def line(trs):
    return ' '.join('%.9g' % v for part in trs for v in part)


def main():
    path, fps = sys.argv[1], int(sys.argv[2])
    g, bufs = reference.load(path)
    joints = g['skins'][0]['joints']
    an = g['animations'][0]
    duration = max(max(x[0] for x in reference.accessor(g, bufs, s['input'])) for s in an['samplers'])
    frames = int(duration * fps + 1e-6) + 1
    rest = reference.local_trs(g, bufs, None, 0)  # the rest pose, not the clip's first key
    out = ['bones %d frames %d fps %d' % (len(joints), frames, fps)]
    out += [line(rest[j]) for j in joints]
    for k in range(frames):
        trs = reference.local_trs(g, bufs, 0, k / fps)
        out += [line(trs[j]) for j in joints]
    print('\n'.join(out))


if __name__ == '__main__':
    main()
