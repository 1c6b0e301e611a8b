#!/usr/bin/env python3
"""16 posters at once (tests/integration/run.sh): posters.py BASE-URL OBJECT

Asks for 16 posters of OBJECT at once, each of another size (so that none is
cached), and meanwhile asks for /healthz and a raw file (OBJECT's FILE,
the third argument) one after the other until the last poster is done.
Passes (exit 0) when every poster is a 200 PNG whose IHDR has the size asked
for, every other request is a 200, and both kinds of other request were
answered while posters were still being rendered.  Prints the latencies of
the other requests and when the posters finished: figures, not assertions
(no timed assertions in tests)."""
import struct
import sys
import threading
import time
import urllib.error
import urllib.request

base, obj, raw = sys.argv[1], sys.argv[2], sys.argv[3]
# Posters come in power-of-two sides (server/poster.h): 16 of those.
SIZES = [(w, h) for w in (32, 64, 128, 256) for h in (32, 64, 128, 256)]
SIDE = ("/healthz", f"/objects/{obj}/{raw}")
lock = threading.Lock()
finished = []  # seconds from the start at which each poster was answered
problems = []
start = time.monotonic()


def get(path):
    t = time.monotonic()
    try:
        with urllib.request.urlopen(base + path, timeout=600) as r:
            return r.status, r.read(), time.monotonic() - t
    except urllib.error.HTTPError as e:
        return e.code, e.read(), time.monotonic() - t


def poster(w, h):
    status, body, _ = get(f"/objects/{obj}/poster.png?w={w}&h={h}")
    size = struct.unpack(">II", body[16:24]) if len(body) >= 24 and body[12:16] == b"IHDR" else None
    with lock:
        if status != 200 or body[:8] != b"\x89PNG\r\n\x1a\n" or size != (w, h):
            problems.append(f"{w}x{h}: status {status}, IHDR size {size}")
        finished.append(time.monotonic() - start)


threads = [threading.Thread(target=poster, args=wh) for wh in SIZES]
for t in threads:
    t.start()
during = {path: [] for path in SIDE}  # latencies (ms) of answers while posters ran
while True:
    for path in SIDE:
        status, _, seconds = get(path)
        with lock:
            running = len(finished) < len(SIZES)
        if status != 200:
            problems.append(f"{path}: status {status}")
        elif running:
            during[path].append(seconds * 1000)
    with lock:
        if len(finished) == len(SIZES):
            break
for t in threads:
    t.join()

print(f"16 posters: first answered after {min(finished):.2f} s, last after {max(finished):.2f} s")
for path, ms in during.items():
    ms.sort()
    if ms:
        print(f"{path}: {len(ms)} answered (200) while posters were rendering; "
              f"latency median {ms[len(ms) // 2]:.1f} ms, max {ms[-1]:.1f} ms")
    else:
        problems.append(f"{path}: never answered while posters were rendering")
for p in problems:
    print("problem: " + p)
sys.exit(1 if problems else 0)
