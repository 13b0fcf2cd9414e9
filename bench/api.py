"""API benchmark: throughput and latency of one uvicorn worker, against the framework's floor.

    .venv/bin/python bench/api.py            # 3 rounds of 3 s per endpoint (about 40 s)
    .venv/bin/python bench/api.py --quick    # 1 round of 1 s

One uvicorn worker serves the real app (``create_app()``) plus a bench-only
route ``POST /bench/bare`` that returns a constant without reading the body:
the cost of FastAPI and uvicorn themselves. A second server runs the same app
without ``OpsRoute`` (``server/api/pipeline.py``), so every operation is found
by FastAPI's router route by route: the measurement behind keeping that router. The client sends the very same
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
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import ServeProcess, machine, percentile  # noqa: E402

MULTIPLY = {"a": [0.9659258262890683, 0.25881904510252074, 0.0, 0.0],
            "b": [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]}
SLERP = {"q0": [1.0, 0.0, 0.0, 0.0], "q1": [0.7071067811865476, 0.0, 0.7071067811865476, 0.0], "alpha": 0.3}


def bench_app(ops_router: bool = True):
    """The real app plus the bench-only bare endpoint (uvicorn factory)."""
    from quatlab.api.pipeline import OpsRoute
    from quatlab.app import create_app

    app = create_app()
    if not ops_router:  # every operation found by FastAPI's router, route by route
        app.router.routes = [r for r in app.router.routes if not isinstance(r, OpsRoute)]

    async def bare():
        return {"result": [1.0, 0.0, 0.0, 0.0]}

    app.add_api_route("/bench/bare", bare, methods=["POST"])
    app.router.routes.insert(0, app.router.routes.pop())  # ahead of the pages' catch-all mount
    return app


def bench_app_without_router():
    """The same, without ``OpsRoute`` in front: what the operations router saves."""
    return bench_app(ops_router=False)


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
    from quatlab.api.batch import batch_answer

    best = float("inf")
    text = json.dumps(body).encode()
    for _ in range(repeats):
        t0 = time.perf_counter()
        status, _ = batch_answer(text, 10_000)  # what the endpoint (or its worker process) runs
        assert status == 200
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

    print("machine:", machine())
    print(f"one uvicorn worker each; client: {args.connections} keep-alive connections on the same machine "
          f"(it competes with the server for the cores: compare ratios, not absolute figures)")
    with ServeProcess(app="bench.api:bench_app") as routed, \
            ServeProcess(app="bench.api:bench_app_without_router") as plain:
        endpoints = [("bare (constant)", routed.port, "/bench/bare", MULTIPLY),
                     ("/quat/multiply", routed.port, "/api/v1/quat/multiply", MULTIPLY),
                     ("/quat/slerp", routed.port, "/api/v1/quat/slerp", SLERP),
                     ("bare, 2nd server", plain.port, "/bench/bare", MULTIPLY),
                     ("multiply, no router", plain.port, "/api/v1/quat/multiply", MULTIPLY),
                     ("slerp, no router", plain.port, "/api/v1/quat/slerp", SLERP)]
        for _, port, path, body in endpoints:  # warm up
            asyncio.run(load(port, path, body, 0.3, args.connections))
        runs = {name: [] for name, *_ in endpoints}
        for _ in range(args.rounds):
            for name, port, path, body in endpoints:
                runs[name].append(asyncio.run(load(port, path, body, args.seconds, args.connections)))

        def med(name, key):
            return statistics.median(r[key] for r in runs[name])

        def spread(name):
            return f"{min(r['rps'] for r in runs[name]):.0f}-{max(r['rps'] for r in runs[name]):.0f}"

        print(f"\n{'endpoint':<22}{'req/s':>8}{'spread':>14}{'p50 ms':>9}{'p99 ms':>9}{'vs bare':>9}")
        for name, port, _, _ in endpoints:
            bare = med("bare (constant)" if port == routed.port else "bare, 2nd server", "rps")
            rps = med(name, "rps")
            print(f"{name:<22}{rps:>8.0f}{spread(name):>14}{med(name, 'p50') * 1e3:>9.2f}"
                  f"{med(name, 'p99') * 1e3:>9.2f}{rps / bare:>8.0%}")

        body = batch_body()
        times = asyncio.run(timed_post(routed.port, "/api/v1/batch", body, 5))
        size = len(json.dumps(body))
        print(f"\nPOST /batch, 10,000 ops (half multiply, half slerp; {size / 1e6:.1f} MB), over HTTP (a worker "
              f"process computes it): best {min(times) * 1e3:.1f} ms, median {statistics.median(times) * 1e3:.1f} ms "
              f"(target < 100 ms)")
        print(f"the same batch in-process (parse, run, encode; no HTTP): best {in_process_batch_ms(body):.1f} ms")
        print("machine afterwards:", machine())
    return 0


if __name__ == "__main__":
    sys.exit(main())
