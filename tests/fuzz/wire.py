#!/usr/bin/env python3
"""A mutation fuzzer of request heads against a running w3dc-server on the
loopback: the framing checks of server/loop.c (Host, Content-Length,
Transfer-Encoding, NUL in the target, header size) and libmicrohttpd's
parser before them, which libFuzzer cannot reach.

  wire.py --port PORT [--seconds S] [--seed N]

Each case is a seed request (framing cases and ordinary ones) mutated a few
times: bytes flipped, NUL/CR/LF/space/colon/comma inserted, a framing line
added or duplicated, the head cut.  A case fails when the answer is not an
HTTP/1.x status line with a status the server may give (no 500, and 501
only for a Transfer-Encoding), or when the server stops answering
/healthz.  A case that gets no answer within 0.3 s is counted as held (a
request whose body never comes is one).  Prints one JSON line of counts;
exits 1 on the first failure, with the case in hex.  Loopback targets only.
"""
import argparse
import json
import random
import socket
import sys
import time

SEEDS = [
    b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n",
    b"GET /objects/grid/grid.s3d?repr=decoded HTTP/1.1\r\nHost: x\r\nRange: bytes=0-9\r\n\r\n",
    b"HEAD /api/objects HTTP/1.1\r\nHost: x\r\nIf-None-Match: \"a\"\r\n\r\n",
    b"POST /live/grid/clip HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello",
    b"POST /healthz HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n",
    b"POST /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
    b"GET /healthz HTTP/1.0\r\n\r\n",
    b"OPTIONS * HTTP/1.1\r\nHost: x\r\n\r\n",
]
LINES = [b"Host: y", b"Content-Length: 0", b"Content-Length: 3", b"Transfer-Encoding: chunked",
         b"Transfer-Encoding: gzip", b"Transfer-Encoding: chunked, gzip", b"Content-Length: 1, 1",
         b"Host:", b"X: " + b"v" * 4000, b"Connection: close"]
INSERTS = [b"\0", b"\r", b"\n", b" ", b":", b",", b"\t", b"\x7f", b"\xff"]


def mutate(rng, data):
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(5)
        at = rng.randrange(len(b) + 1)
        if op == 0 and b:
            b[min(at, len(b) - 1)] ^= 1 << rng.randrange(8)
        elif op == 1:
            b[at:at] = rng.choice(INSERTS)
        elif op == 2:
            end = b.find(b"\r\n") + 2
            b[end:end] = rng.choice(LINES) + b"\r\n"
        elif op == 3:
            del b[at:]
        else:
            start = b.find(b"\r\n") + 2
            stop = b.find(b"\r\n", start) + 2
            if 2 <= start < stop:
                b[start:start] = b[start:stop]
    return bytes(b)


def answer(port, data, timeout=0.3):
    """The status line, b"" for a close without one, None when held."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    try:
        try:
            s.sendall(data)
        except OSError:
            pass
        got = b""
        while b"\r\n" not in got:
            chunk = s.recv(4096)
            if not chunk:
                break
            got += chunk
        return got.split(b"\r\n", 1)[0]
    except socket.timeout:
        return None
    except OSError:
        return b""
    finally:
        s.close()


def allowed(line, data):
    parts = line.split(b" ", 2)
    if len(parts) < 2 or parts[0] not in (b"HTTP/1.1", b"HTTP/1.0") or not parts[1].isdigit():
        return False
    status = int(parts[1])
    if status == 501:
        return b"transfer-encoding" in data.lower()
    return 100 <= status < 500 or status in (503, 505)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    counts = {"cases": 0, "closed": 0, "held": 0}
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        data = mutate(rng, rng.choice(SEEDS))
        line = answer(args.port, data)
        counts["cases"] += 1
        if line is None:
            counts["held"] += 1
        elif line == b"":
            counts["closed"] += 1
        elif not allowed(line, data):
            print(json.dumps(dict(counts, failure=data.hex(), answer=line.decode("latin-1"))))
            return 1
        else:
            key = line.split(b" ", 2)[1].decode()
            counts[key] = counts.get(key, 0) + 1
        if counts["cases"] % 200 == 0 and not answer(args.port, SEEDS[0], 10):
            print(json.dumps(dict(counts, failure="the server stopped answering /healthz")))
            return 1
    print(json.dumps(counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
