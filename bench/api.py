"""API benchmark: throughput and latency of one uvicorn worker, against the framework's floor.

    .venv/bin/python bench/api.py            # 3 rounds of 3 s per endpoint (about 40 s)
    .venv/bin/python bench/api.py --quick    # 1 round of 1 s

One uvicorn worker serves the real app (``create_app()``) plus a bench-only
route ``POST /bench/bare`` that returns a constant without reading the body:
the cost of FastAPI and uvicorn themselves. The client sends the very same
``/quat/multiply`` body to it, so the bytes on the wire are alike. The
endpoints are measured in interleaved rounds (bare, multiply, slerp, bare,
...) so that a noisy neighbour hurts them alike; each figure is the median
over the rounds.

The client is a minimal HTTP/1.1 keep-alive client on asyncio (pre-built
request bytes, Content-Length framing), several connections at once: httpx
costs more CPU per request than the server does, and it would measure itself.
The client still shares the machine's cores with the server -- on a 2-core
machine that caps every figure alike, which the ratio to bare cancels out
to first order. Also printed: the time of one 10,000-op POST /batch, over
HTTP (wall time at the client) and in-process (no HTTP: ops parsed, run and
rendered).

Targets: /quat/multiply and /quat/slerp at >= 90% of the bare endpoint's
requests per second; a 10,000-op batch under 100 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import free_port, machine, percentile, wait_listening  # noqa: E402

MULTIPLY = {"a": [0.9659258262890683, 0.25881904510252074, 0.0, 0.0],
            "b": [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]}
SLERP = {"q0": [1.0, 0.0, 0.0, 0.0], "q1": [0.7071067811865476, 0.0, 0.7071067811865476, 0.0], "alpha": 0.3}


def bench_app():
    """The real app plus the bench-only bare endpoint (uvicorn factory)."""
    from server.app import create_app

    app = create_app()

    async def bare():
        return {"result": [1.0, 0.0, 0.0, 0.0]}

    app.add_api_route("/bench/bare", bare, methods=["POST"])
    app.router.routes.insert(0, app.router.routes.pop())  # ahead of the pages' catch-all mount
    return app


# ---------------------------------------------------------------- the client

def request_bytes(path: str, body: dict, host: str) -> bytes:
    data = json.dumps(body).encode()
    head = (f"POST {path} HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\n\r\n").encode()
    return head + data


async def read_response(reader) -> tuple[int, bytes]:
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head[9:12])
    length = 0
    for line in head.split(b"\r\n"):
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
    body = await reader.readexactly(length)
    return status, body


async def one_connection(port, payload, stop_at, latencies, errors):
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        while True:
            t0 = time.perf_counter()
            if t0 >= stop_at:
                break
            writer.write(payload)
            status, _ = await read_response(reader)
            latencies.append(time.perf_counter() - t0)
            if status != 200:
                errors.append(status)
    finally:
        writer.close()


async def load(port, path, body, seconds, connections) -> dict:
    payload = request_bytes(path, body, f"127.0.0.1:{port}")
    latencies, errors = [], []
    start = time.perf_counter()
    stop_at = start + seconds
    await asyncio.gather(*(one_connection(port, payload, stop_at, latencies, errors)
                           for _ in range(connections)))
    elapsed = time.perf_counter() - start
    if errors:
        raise SystemExit(f"{path}: {len(errors)} non-200 replies (first {errors[0]})")
    return {"rps": len(latencies) / elapsed, "p50": percentile(latencies, 50), "p99": percentile(latencies, 99)}


async def timed_post(port, path, body, repeats) -> list[float]:
    payload = request_bytes(path, body, f"127.0.0.1:{port}")
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    times = []
    try:
        for _ in range(repeats):
            t0 = time.perf_counter()
            writer.write(payload)
            status, reply = await read_response(reader)
            times.append(time.perf_counter() - t0)
            assert status == 200, reply[:200]
    finally:
        writer.close()
    return times


# ---------------------------------------------------------------- the run

def batch_body(n=10_000) -> dict:
    ops = []
    for i in range(n):
        if i % 2:
            ops.append({"op": "quat.multiply", "args": MULTIPLY})
        else:
            ops.append({"op": "quat.slerp", "args": {**SLERP, "alpha": (i % 100) / 100}})
    return {"ops": ops}


def in_process_batch_ms(body, repeats=5) -> float:
    import pydantic_core

    from server.api.batch import render, run_one

    best = float("inf")
    text = json.dumps(body).encode()
    for _ in range(repeats):
        t0 = time.perf_counter()
        ops = pydantic_core.from_json(text)["ops"]  # as the endpoint parses it
        render([run_one(o) for o in ops])
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 round of 1 s per endpoint")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--connections", type=int, default=4)
    args = ap.parse_args(argv)
    if args.quick:
        args.seconds, args.rounds = 1.0, 1

    port = free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "bench.api:bench_app", "--factory", "--port", str(port),
         "--workers", "1", "--log-level", "warning", "--no-access-log"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_listening(server, port)
        print("machine:", machine())
        print(f"one uvicorn worker; client: {args.connections} keep-alive connections on the same machine "
              f"(it competes with the server for the cores: compare ratios, not absolute figures)")
        endpoints = [("bare (constant)", "/bench/bare", MULTIPLY),
                     ("/quat/multiply", "/api/v1/quat/multiply", MULTIPLY),
                     ("/quat/slerp", "/api/v1/quat/slerp", SLERP)]
        for _, path, body in endpoints:  # warm up
            asyncio.run(load(port, path, body, 0.3, args.connections))
        runs = {name: [] for name, _, _ in endpoints}
        for _ in range(args.rounds):
            for name, path, body in endpoints:
                runs[name].append(asyncio.run(load(port, path, body, args.seconds, args.connections)))

        def med(name, key):
            return statistics.median(r[key] for r in runs[name])

        bare = med("bare (constant)", "rps")
        print(f"\n{'endpoint':<18}{'req/s':>10}{'p50 ms':>9}{'p99 ms':>9}{'vs bare':>9}")
        for name, _, _ in endpoints:
            rps = med(name, "rps")
            print(f"{name:<18}{rps:>10.0f}{med(name, 'p50') * 1e3:>9.2f}{med(name, 'p99') * 1e3:>9.2f}"
                  f"{rps / bare:>8.0%}")

        body = batch_body()
        times = asyncio.run(timed_post(port, "/api/v1/batch", body, 5))
        size = len(json.dumps(body))
        print(f"\nPOST /batch, 10,000 ops (half multiply, half slerp; {size / 1e6:.1f} MB), over HTTP: "
              f"best {min(times) * 1e3:.1f} ms, median {statistics.median(times) * 1e3:.1f} ms (target < 100 ms)")
        print(f"the same batch in-process (parse, run, render; no HTTP): best {in_process_batch_ms(body):.1f} ms")
    finally:
        server.terminate()
        server.wait(timeout=10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
