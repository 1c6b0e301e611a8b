#!/usr/bin/env python3
"""Helpers of the live suite: W3DC-BBA v1 streams cut into header and frames
(../shared/spec/BBA.md §5.2-5.3: frames are length-prefixed, frameType is
the byte after frameSize), and a viewer that stalls.

  bba_frames.py split CLIP OUT      OUT/header (numOutputFrames = 0, as a live
                                    header has it) and OUT/NNN; prints the
                                    indices of the I-frames
  bba_frames.py check CLIP CAPTURE...
                                    each capture (what a viewer received) is
                                    the live header, then runs of consecutive
                                    frames of CLIP played in a loop, each run
                                    starting at an I-frame; prints
                                    'CAPTURE frames=N runs=R first=K last=L'
                                    per file (K, L: the clip's frame indices)
  bba_frames.py stall HOST PORT PATH RELEASE OUT
                                    GET PATH with a tiny receive buffer, read
                                    nothing until the file RELEASE exists (at
                                    most 120 s), then read to the end of the
                                    (chunked) response into OUT
"""
import os
import socket
import struct
import sys
import time


def split(data):
    """(header, [frames]) of a whole stream; the header's numOutputFrames is
    set to 0."""
    nbones = struct.unpack(">H", data[20:22])[0]
    size = 22 + 3 * nbones + (78 if data[5] == 1 else 0)  # BBA.md §5.2
    header = data[:16] + b"\0\0\0\0" + data[20:size]
    frames, off = [], size
    while off < len(data):
        if len(data) - off < 5:
            raise ValueError("a frame is cut at byte %d" % off)
        n = 4 + struct.unpack(">I", data[off:off + 4])[0]
        if off + n > len(data):
            raise ValueError("a frame is cut at byte %d" % off)
        frames.append(data[off:off + n])
        off += n
    return header, frames


def intra(frame):
    return frame[4] == 0


def check(clip, capture):
    """(frames, runs, first, last) of a capture.  A frame's bytes may stand
    at several places of the clip (a looping clip's last frame can repeat
    its first): every place a run could be at is followed, and a new run
    starts only where none of them goes on."""
    header, frames = split(clip)
    if capture[:len(header)] != header:
        raise ValueError("does not start with the live header")
    _, got = split(capture)
    if not got:
        return 0, 0, -1, -1
    where = {}
    for i, f in enumerate(frames):
        where.setdefault(f, []).append(i)
    runs, first = 0, None
    paths = []  # (the run's first place, its place now) of each reading
    for k, f in enumerate(got):
        nxt = [(start, (pos + 1) % len(frames)) for start, pos in paths
               if frames[(pos + 1) % len(frames)] == f]
        if nxt:
            paths = nxt
            continue
        if not intra(f) or f not in where:
            raise ValueError("frame %d is neither the next one nor an I-frame of the clip" % k)
        if runs == 1:
            first = paths[0][0]
        paths = [(pos, pos) for pos in where[f]]
        runs += 1
    if runs == 1:
        first = paths[0][0]
    return len(got), runs, first, paths[-1][1]


def dechunk(raw):
    head, _, body = raw.partition(b"\r\n\r\n")
    if not head.startswith(b"HTTP/1.1 200"):
        raise ValueError("answer: %r" % head[:40])
    out = bytearray()
    while True:
        line, _, body = body.partition(b"\r\n")
        n = int(line.split(b";")[0], 16)
        if n == 0:
            return bytes(out)
        out += body[:n]
        body = body[n + 2:]


def stall(host, port, path, release, out):
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    s.connect((host, int(port)))
    s.sendall(("GET %s HTTP/1.1\r\nHost: %s\r\nConnection: close\r\n\r\n" % (path, host)).encode())
    raw = s.recv(256)
    deadline = time.monotonic() + 120
    while not os.path.exists(release) and time.monotonic() < deadline:
        time.sleep(0.05)
    while True:
        b = s.recv(65536)
        if not b:
            break
        raw += b
    with open(out, "wb") as f:
        f.write(dechunk(raw))


def main(argv):
    if len(argv) == 4 and argv[1] == "split":
        header, frames = split(open(argv[2], "rb").read())
        open(argv[3] + "/header", "wb").write(header)
        for i, f in enumerate(frames):
            open("%s/%03d" % (argv[3], i), "wb").write(f)
        print(" ".join(str(i) for i, f in enumerate(frames) if intra(f)))
        return 0
    if len(argv) >= 4 and argv[1] == "check":
        clip, bad = open(argv[2], "rb").read(), 0
        for name in argv[3:]:
            try:
                n, runs, first, last = check(clip, open(name, "rb").read())
                print("%s frames=%d runs=%d first=%d last=%d" % (name, n, runs, first, last))
            except (ValueError, struct.error) as e:
                print("%s: %s" % (name, e))
                bad += 1
        return 1 if bad else 0
    if len(argv) == 7 and argv[1] == "stall":
        stall(*argv[2:])
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
