#!/usr/bin/env python3
"""Slow clients against a server on the loopback, bounded in count and time.

Opens N connections that dribble a request's headers one byte every
INTERVAL seconds (slow loris), and meanwhile times ordinary GET requests on
fresh connections.  With --after-request, each slow connection first makes
one whole request and reads its answer, then dribbles its next request
(keep-alive).  With --post PATH, each sends a POST's headers whole (a
1 MiB Content-Length, the --header lines) and --burst bytes of its body at
once, then dribbles the rest of the body (slow body).  Prints one JSON line:
  {"slow": N, "closed_by_server": K, "refused": R, "closed_after_max_s": T,
   "normal": M, "normal_errors": E, "normal_p50_ms": .., "normal_p99_ms": ..,
   "normal_max_ms": .., "seconds": S}
closed_by_server counts the slow connections the server ended (EOF or
reset) before the run's end, T is when the last of them was ended.
Only 127.0.0.0/8 and ::1 are accepted as targets.
"""
import argparse
import asyncio
import ipaddress
import json
import statistics
import time


async def whole_request(reader, writer):
    writer.write(b"GET /healthz HTTP/1.1\r\nHost: slow\r\n\r\n")
    await writer.drain()
    head = await reader.readuntil(b"\r\n\r\n")
    length = [int(line.split(b":", 1)[1]) for line in head.split(b"\r\n")
              if line.lower().startswith(b"content-length:")]
    await reader.readexactly(length[0] if length else 0)


def post_request(path, headers, burst):
    """(what goes at once, what is dribbled) of a slow POST."""
    head = ("POST %s HTTP/1.1\r\nHost: slow\r\nContent-Length: %d\r\n%s\r\n"
            % (path, BODY_BYTES, "".join(h + "\r\n" for h in headers))).encode()
    return head + b"a" * burst, b"a" * (BODY_BYTES - burst)


BODY_BYTES = 1 << 20


async def slow_client(host, port, interval, deadline, after_request, post, closed, refused):
    try:
        reader, writer = await asyncio.open_connection(host, port)
    except OSError:
        refused.append(1)
        return
    request = b"GET /healthz HTTP/1.1\r\nHost: slow\r\nX-Slow: " + b"a" * 4096
    start = time.monotonic()
    try:
        if after_request:
            await whole_request(reader, writer)
        if post:
            first, request = post_request(*post)
            writer.write(first)
            await writer.drain()
        start = time.monotonic()
        for byte in request:
            if time.monotonic() > deadline:
                break
            writer.write(bytes([byte]))
            await writer.drain()
            try:
                # A closed connection shows as EOF on read.
                data = await asyncio.wait_for(reader.read(1), timeout=interval)
                if data == b"":
                    closed.append(time.monotonic() - start)
                    return
            except asyncio.TimeoutError:
                pass
    except (ConnectionError, OSError, asyncio.IncompleteReadError):
        closed.append(time.monotonic() - start)
        return
    finally:
        writer.close()


async def normal_client(host, port, path, deadline, latencies, errors):
    while time.monotonic() < deadline:
        start = time.monotonic()
        try:
            reader, writer = await asyncio.wait_for(asyncio.open_connection(host, port), 5)
            writer.write(f"GET {path} HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n".encode())
            await writer.drain()
            status = await asyncio.wait_for(reader.readline(), 5)
            await asyncio.wait_for(reader.read(), 5)
            writer.close()
            if b" 200 " not in status:
                errors.append(status.decode(errors="replace").strip())
            else:
                latencies.append((time.monotonic() - start) * 1000)
        except (OSError, asyncio.TimeoutError) as e:
            errors.append(type(e).__name__)
        await asyncio.sleep(0.05)


async def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--slow", type=int, default=500)
    ap.add_argument("--interval", type=float, default=1.0)
    ap.add_argument("--seconds", type=float, default=20)
    ap.add_argument("--path", default="/healthz")
    ap.add_argument("--after-request", action="store_true",
                    help="each slow connection first makes one whole request")
    ap.add_argument("--post", metavar="PATH", help="dribble a POST body to PATH")
    ap.add_argument("--header", action="append", default=[], help="a header line of the POST")
    ap.add_argument("--burst", type=int, default=0, help="body bytes sent at once")
    args = ap.parse_args()
    if not ipaddress.ip_address(args.host).is_loopback:
        raise SystemExit("slowclient: only loopback targets")
    deadline = time.monotonic() + min(args.seconds, 600)
    closed, refused, latencies, errors = [], [], [], []
    post = (args.post, args.header, min(args.burst, BODY_BYTES - 1)) if args.post else None
    slow = [slow_client(args.host, args.port, args.interval, deadline, args.after_request, post,
                        closed, refused)
            for _ in range(args.slow)]
    await asyncio.sleep(0)
    normal = normal_client(args.host, args.port, args.path, deadline, latencies, errors)
    await asyncio.gather(*slow, normal)
    latencies.sort()
    print(json.dumps({
        "slow": args.slow, "closed_by_server": len(closed), "refused": len(refused),
        "closed_after_max_s": round(max(closed), 1) if closed else None,
        "normal": len(latencies), "normal_errors": len(errors),
        "normal_p50_ms": round(statistics.median(latencies), 2) if latencies else None,
        "normal_p99_ms": round(latencies[int(0.99 * (len(latencies) - 1))], 2) if latencies else None,
        "normal_max_ms": round(max(latencies), 2) if latencies else None,
        "seconds": args.seconds}))


if __name__ == "__main__":
    asyncio.run(main())
