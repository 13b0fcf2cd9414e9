"""Reliability under a classroom's load, faults and scale-out, with figures.

    .venv/bin/python bench/reliability.py                    # every part, full length
    .venv/bin/python bench/reliability.py --quick            # every part, short
    .venv/bin/python bench/reliability.py --part load --part soak
    .venv/bin/python bench/reliability.py --part scale --json /tmp/scale.json

Parts (each starts its own server on a free loopback port and stops by itself):

load      50 view clients dragging at 60 Hz (one of them "furious": 600 messages
          a second) plus an HTTP client sending API requests, for 60 s (--quick:
          10 s), against ``quatlab serve`` in its own process. Pass: no errors,
          no client below half its fair share of frames (fair share: the frames
          of all clients but the furious one, divided equally), the furious one
          not above twice its share. Reports frames per client (min/median/max),
          drag-to-frame latency and the API's p50/p99 latency.
soak      20,000 frames (--quick: 3,000) in one server process, clients
          reconnecting every 400 frames; the server's resident memory (VmRSS)
          sampled throughout. Pass: growth < 5% from the end of warm-up (the
          first 15% of the frames) to the end.
faults    The server in this process (so the bench can reach its renderer),
          under load from a bystander view client and an HTTP /render client:
          the render thread killed, the GL context broken, 100 clients that
          vanish mid-frame, 20 that send half a message, 5 that stop reading,
          oversized, malformed, binary and invalid-UTF-8 messages. Pass: every
          in-flight request answered (200 or 503, none slower than 5 s), the
          renderer back within 2 s, the bystander served throughout, and
          connection counts, render queue, tasks and threads back to where
          they were.
scale     ``/quat/multiply`` requests per second and view frames per second,
          with ``--workers 1`` and ``--workers 2``, as a ratio. The load
          generators run in separate processes.
capacity  How many dragging viewers one core holds: the server pinned to one
          CPU (taskset), N clients dragging at 60 Hz, N doubling until the
          median client gets fewer than 20 frames a second.

Figures depend on the machine and on what else runs on it (on a shared
2-core machine: a lot); each part prints the machine and its load.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import gc
import json
import math
import multiprocessing
import os
import random
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import free_port, machine, percentile, ws_frame  # noqa: E402

VIEW = "/api/v1/view"
RATE_HZ = 60  # a browser's pointermove rate
FURIOUS_HZ = 600  # a client dragging as fast as it may (the default limit is 1000/s)
MULTIPLY = {"a": [0.5, 0.5, 0.5, 0.5], "b": [0.0, 1.0, 0.0, 0.0]}


# ---------------------------------------------------------------- small helpers

def rss_kib(pid: int) -> int:
    """Resident memory of a process in KiB (VmRSS)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for {pid}")


def open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def thread_count(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


def tree_rss_kib(pid: int) -> int:
    """VmRSS of a process and its children (uvicorn's workers)."""
    total = rss_kib(pid)
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        children = []
    return total + sum(tree_rss_kib(int(c)) for c in children)


class Server:
    """``quatlab serve`` (the real command line) on a free loopback port, in its own process."""

    def __init__(self, *flags: str, workers: int = 1, cpus: str | None = None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"
        self.flags, self.workers, self.cpus = list(flags), workers, cpus

    def __enter__(self):
        code = ("import sys; from server.cli import main; "
                f"sys.exit(main({['serve', '--port', str(self.port), '--workers', str(self.workers)] + self.flags!r}))")
        cmd = [sys.executable, "-c", code]
        if self.cpus is not None:
            cmd = ["taskset", "-c", self.cpus] + cmd
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 60
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError("the server did not start: " + self.proc.stderr.read().decode()[-2000:])
            try:
                status, _ = http_once(self.port, "GET", "/api/v1/version")
                if status == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("the server did not start in 60 s")
            time.sleep(0.1)
        self.warm()
        return self

    def warm(self):
        """One render per worker (or several tries) so the GL contexts exist before timing."""
        from quat_core import scene

        body = {"state": scene.state_to_dict(scene.default_state()), "width": 64, "height": 64, "format": "jpeg"}
        for _ in range(4 * self.workers):
            status, text = http_once(self.port, "POST", "/api/v1/render", body)
            if status != 200:
                raise RuntimeError(f"the server cannot render ({status}): {text[:300]!r}")

    def __exit__(self, *exc):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stderr.close()


def http_once(port: int, method: str, path: str, body=None, timeout=30) -> tuple[int, bytes]:
    """One HTTP/1.1 request on a fresh connection (blocking)."""
    data = b"" if body is None else json.dumps(body).encode()
    head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\nConnection: close\r\n\r\n").encode()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(head + data)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    return int(reply[9:12]), reply.partition(b"\r\n\r\n")[2]


class HTTPConnection:
    """A keep-alive HTTP/1.1 client on asyncio streams: cheap enough to load a server with."""

    def __init__(self, port: int):
        self.port = port
        self.reader = self.writer = None

    async def request(self, method: str, path: str, body=None) -> tuple[int, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection("127.0.0.1", self.port)
        data = b"" if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
        self.writer.write((f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\n"
                           f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n\r\n").encode() + data)
        head = await self.reader.readuntil(b"\r\n\r\n")
        length, close = 0, False
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            name = name.strip().lower()
            if name == b"content-length":
                length = int(value)
            elif name == b"connection" and value.strip().lower() == b"close":
                close = True
        payload = await self.reader.readexactly(length)
        if close:
            self.close()
        return int(head[9:12]), payload

    def close(self):
        if self.writer is not None:
            self.writer.close()
        self.reader = self.writer = None


async def api_client(port: int, stop_at: float, bodies, latencies: list, errors: list, connections=1):
    """Send API requests back to back until ``stop_at`` (loop time), recording latency (ms)."""
    loop = asyncio.get_running_loop()

    async def one():
        conn = HTTPConnection(port)
        i = 0
        try:
            while loop.time() < stop_at:
                path, body = bodies[i % len(bodies)]
                i += 1
                t0 = time.perf_counter()
                try:
                    status, payload = await conn.request("POST", path, body)
                except (OSError, asyncio.IncompleteReadError) as e:
                    errors.append(f"{path}: {type(e).__name__}")
                    conn.close()
                    continue
                latencies.append((time.perf_counter() - t0) * 1000)
                if status != 200:
                    errors.append(f"{path}: {status} {payload[:120]!r}")
        finally:
            conn.close()

    await asyncio.gather(*(one() for _ in range(connections)))


def api_mix():
    """What an autograder sends: quaternion algebra, a slerp, an RBT product."""
    return [
        ("/api/v1/quat/multiply", MULTIPLY),
        ("/api/v1/quat/slerp", {"q0": [1, 0, 0, 0], "q1": [0, 0, 0, 1], "alpha": 0.25}),
        ("/api/v1/quat/inverse", {"q": [1, 2, 3, 4]}),
        ("/api/v1/rbt/multiply", {"a": {"t": [1, 2, 3], "r": [1, 0, 0, 0]},
                                  "b": {"t": [0, 0, 1], "r": [0.5, 0.5, 0.5, 0.5]}}),
    ]


# ---------------------------------------------------------------- a view client

class ViewClient:
    """One live-view connection dragging in a circle at ``hz`` (docs/view-protocol.md)."""

    def __init__(self, ws_url: str, hz: float = RATE_HZ, size=(480, 360), name="client"):
        self.url, self.hz, self.size, self.name = ws_url + VIEW, hz, size, name
        self.frames = 0  # images received
        self.stills = 0
        self.latencies: list[float] = []  # ms from a drag to the frame that includes it
        self.errors: list[str] = []
        self.render_errors: list[str] = []
        self.gaps: list[float] = []  # seconds between frames
        self.close = None  # (code, reason) when the server closed us

    async def run(self, stop_at: float, max_frames: int | None = None):
        """Drag until ``self.stop_at`` (loop time; may be moved earlier meanwhile) or ``max_frames``."""
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed

        loop = asyncio.get_running_loop()
        self.stop_at = stop_at
        sent: dict[int, float] = {}
        last_frame = None
        try:
            async with connect(self.url, compression=None, max_size=None, proxy=None, open_timeout=30,
                               ping_interval=None) as ws:
                hello = json.loads(await ws.recv())
                if hello.get("type") != "hello":
                    self.errors.append(f"no hello: {hello}")
                    return
                w, h = self.size
                await ws.send(json.dumps({"type": "viewport", "width": w, "height": h, "dpr": 1}))

                async def reader():
                    try:
                        await read_frames()
                    except ConnectionClosed as e:
                        self.close = (e.rcvd.code, e.rcvd.reason) if e.rcvd else (1006, "no close frame")

                async def read_frames():
                    nonlocal last_frame
                    pending = None
                    async for message in ws:
                        if isinstance(message, str):
                            reply = json.loads(message)
                            kind = reply.get("type")
                            if kind == "error":
                                self.errors.append(json.dumps(reply["error"])[:200])
                            elif kind == "state":
                                if reply.get("render_error"):
                                    self.render_errors.append(reply["render_error"]["type"])
                                pending = reply if reply.get("image") else None
                            continue
                        reply, pending = pending, None
                        now = time.perf_counter()
                        if last_frame is not None:
                            self.gaps.append(now - last_frame)
                        last_frame = now
                        if reply is None:
                            self.errors.append("an image without its state message")
                            continue
                        if reply["image"]["still"]:
                            self.stills += 1
                        else:
                            self.frames += 1
                        ident = reply.get("input")
                        if ident in sent:
                            self.latencies.append((now - sent.pop(ident)) * 1000)
                        for old in [k for k in sent if k < (ident or 0)]:
                            del sent[old]  # merged into this frame
                        if max_frames is not None and self.frames >= max_frames:
                            return

                read = asyncio.create_task(reader())
                cx, cy = w / 2, h / 2
                x, y = cx + 100, cy
                await ws.send(json.dumps({"type": "down", "button": "left", "at": [x, y]}))
                phase, ident, step = random.random() * 6.28, 0, 1 / self.hz
                next_at = loop.time()
                while loop.time() < self.stop_at and not read.done() and self.close is None:
                    ident += 1
                    angle = phase + ident * 0.05
                    nx, ny = cx + 100 * math.cos(angle), cy + 80 * math.sin(angle)
                    sent[ident] = time.perf_counter()
                    await ws.send(json.dumps({"type": "drag", "button": "left", "from": [x, y],
                                              "to": [nx, ny], "id": ident}))
                    x, y = nx, ny
                    if len(sent) > 10_000:
                        sent.clear()
                    # Like a browser: a late tick is not made up for with a burst.
                    next_at = max(next_at + step, loop.time())
                    await asyncio.sleep(max(0.0, next_at - loop.time()))
                if not read.done():
                    await ws.send(json.dumps({"type": "up"}))
                    await asyncio.sleep(0.1)
                    read.cancel()
                try:
                    await read
                except (asyncio.CancelledError, ConnectionClosed):
                    pass
                if self.close is not None:
                    self.errors.append(f"closed by the server: {self.close}")
        except ConnectionClosed as e:
            self.close = (e.rcvd.code, e.rcvd.reason) if e.rcvd else (1006, "no close frame")
            self.errors.append(f"closed by the server: {self.close}")
        except OSError as e:
            self.errors.append(f"{type(e).__name__}: {e}")


def report(title: str, rows: dict) -> None:
    print(f"\n== {title}")
    for key, value in rows.items():
        if isinstance(value, float):
            value = f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
        print(f"  {key:38s} {value}")


# ---------------------------------------------------------------- load

def part_load(args) -> dict:
    seconds = 10 if args.quick else 60
    clients = args.clients
    with Server() as server:
        async def alone():  # the API's latency with no view clients: the baseline
            latencies, errors = [], []
            await api_client(server.port, asyncio.get_running_loop().time() + (3 if args.quick else 5),
                             api_mix(), latencies, errors)
            return latencies

        baseline = asyncio.run(alone())

        async def main():
            loop = asyncio.get_running_loop()
            stop = loop.time() + seconds
            views = [ViewClient(server.ws_url, name=f"v{i}") for i in range(clients - 1)]
            furious = ViewClient(server.ws_url, hz=FURIOUS_HZ, name="furious")
            latencies, errors = [], []
            await asyncio.gather(*(v.run(stop) for v in views + [furious]),
                                 api_client(server.port, stop, api_mix(), latencies, errors))
            return views, furious, latencies, errors

        views, furious, latencies, api_errors = asyncio.run(main())
    frames = [v.frames / seconds for v in views]
    share = statistics.mean(frames)
    view_errors = [e for v in views + [furious] for e in v.errors]
    lat = [x for v in views for x in v.latencies]
    out = {
        "machine": machine(), "seconds": seconds, "view_clients": clients,
        "frames_per_s_total": sum(frames) + furious.frames / seconds,
        "frames_per_s_per_client_min": min(frames), "frames_per_s_per_client_median": statistics.median(frames),
        "frames_per_s_per_client_max": max(frames), "furious_frames_per_s": furious.frames / seconds,
        "lowest_client_share": min(frames) / share if share else 0.0,
        "furious_share": (furious.frames / seconds) / share if share else 0.0,
        "drag_to_frame_ms_median": percentile(lat, 50), "drag_to_frame_ms_p99": percentile(lat, 99),
        "render_busy_replies": sum(len(v.render_errors) for v in views + [furious]),
        "view_errors": len(view_errors), "api_requests": len(latencies),
        "api_requests_per_s": len(latencies) / seconds,
        "api_ms_p50": percentile(latencies, 50), "api_ms_p99": percentile(latencies, 99), "api_ms_max": max(latencies or [0]),
        "api_alone_ms_p50": percentile(baseline, 50), "api_alone_ms_p99": percentile(baseline, 99),
        "api_errors": len(api_errors),
    }
    out["pass"] = (not view_errors and not api_errors and out["lowest_client_share"] >= 0.5
                   and out["furious_share"] <= 2.0)
    report("load: %d view clients (one furious) + an API client, %d s" % (clients, seconds), out)
    for e in (view_errors + api_errors)[:10]:
        print("  error:", e)
    return out


# ---------------------------------------------------------------- soak

def part_soak(args) -> dict:
    target = 3000 if args.quick else 20_000
    clients, per_connection = 6, 400
    warm_up = int(target * 0.15)
    with Server() as server:
        pid = server.proc.pid
        samples: list[tuple[int, int]] = []  # (frames so far, RSS KiB)
        handles: list[tuple[int, int, int]] = []  # (frames so far, open fds, threads)
        counted = {"frames": 0, "connections": 0}
        errors: list[str] = []

        async def sampler(done: asyncio.Event):
            while not done.is_set():
                samples.append((counted["frames"], tree_rss_kib(pid)))
                handles.append((counted["frames"], open_fds(pid), thread_count(pid)))
                try:
                    await asyncio.wait_for(done.wait(), 0.5)
                except asyncio.TimeoutError:
                    pass
            samples.append((counted["frames"], tree_rss_kib(pid)))
            handles.append((counted["frames"], open_fds(pid), thread_count(pid)))

        async def worker(i):
            while counted["frames"] < target:
                v = ViewClient(server.ws_url, name=f"s{i}")
                await v.run(asyncio.get_running_loop().time() + 600, max_frames=per_connection)
                counted["frames"] += v.frames + v.stills
                counted["connections"] += 1
                errors.extend(v.errors)
                if v.errors:
                    return

        async def main():
            done = asyncio.Event()
            t = asyncio.create_task(sampler(done))
            t0 = time.perf_counter()
            await asyncio.gather(*(worker(i) for i in range(clients)))
            elapsed = time.perf_counter() - t0
            await asyncio.sleep(1.0)  # let the server settle after the last connection
            gc.collect()
            done.set()
            await t
            return elapsed

        elapsed = asyncio.run(main())
    after_warm = next(rss for frames, rss in samples if frames >= warm_up)
    peak = max(rss for frames, rss in samples if frames >= warm_up)
    final = samples[-1][1]
    out = {
        "machine": machine(), "frames": counted["frames"], "seconds": elapsed,
        "connections": counted["connections"], "frames_per_s": counted["frames"] / elapsed,
        "rss_start_mib": samples[0][1] / 1024, "rss_after_warm_up_mib": after_warm / 1024,
        "rss_peak_mib": peak / 1024, "rss_end_mib": final / 1024,
        "growth_after_warm_up_pct": 100 * (final - after_warm) / after_warm, "errors": len(errors),
        "open_fds_after_warm_up_max_end": "%d / %d / %d" % (
            next(f for n, f, _ in handles if n >= warm_up), max(f for _, f, _ in handles), handles[-1][1]),
        "threads_after_warm_up_max_end": "%d / %d / %d" % (
            next(t for n, _, t in handles if n >= warm_up), max(t for _, _, t in handles), handles[-1][2]),
    }
    out["pass"] = out["growth_after_warm_up_pct"] < 5 and not errors
    report(f"soak: {out['frames']} frames in one process", out)
    for e in errors[:5]:
        print("  error:", e)
    return out


# ---------------------------------------------------------------- faults

class InProcessServer:
    """uvicorn in a thread of this process (the production WebSocket protocol), to reach its renderer."""

    def __init__(self, settings):
        import uvicorn

        from server.app import create_app

        self.port = free_port()
        self.url, self.ws_url = f"http://127.0.0.1:{self.port}", f"ws://127.0.0.1:{self.port}"
        self.app = create_app(settings)
        from server.settings import uvicorn_options

        self.server = uvicorn.Server(uvicorn.Config(self.app, host="127.0.0.1", port=self.port,
                                                    log_level="error", **uvicorn_options(settings)))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.loop = None

    def __enter__(self):
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline:
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        self.loop = self.server.servers[0].get_loop() if self.server.servers else None
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(timeout=15)

    def guard(self):
        from server.security import WebSocketGuard

        node = self.app.middleware_stack
        while node is not None and not isinstance(node, WebSocketGuard):
            node = getattr(node, "app", None)
        return node

    def census(self) -> dict:
        """What must come back to its idle value after the faults."""
        tasks = None
        if self.loop is not None:
            tasks = len(asyncio.all_tasks(self.loop))
        return {"ws_connections": self.guard().active,
                "render_queue": len(self.app.state.renderer.queue),
                "server_tasks": tasks, "threads": threading.active_count()}


class RawWebSocket:
    """A WebSocket client that can do what a real one will not: half messages, invalid UTF-8."""

    def __init__(self, port: int):
        self.port = port

    async def open(self):
        self.reader, self.writer = await asyncio.open_connection("127.0.0.1", self.port)
        key = base64.b64encode(os.urandom(16)).decode()
        self.writer.write((f"GET {VIEW} HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           f"Sec-WebSocket-Version: 13\r\n\r\n").encode())
        head = await self.reader.readuntil(b"\r\n\r\n")
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise RuntimeError(f"handshake refused: {head[:80]!r}")
        return self

    async def read(self) -> tuple[int, bytes]:
        b0, b1 = await self.reader.readexactly(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack("!H", await self.reader.readexactly(2))[0]
        elif n == 127:
            n = struct.unpack("!Q", await self.reader.readexactly(8))[0]
        return b0 & 0x0F, await self.reader.readexactly(n)

    async def answer(self, timeout=5.0):
        """The first error reply or close after what we sent: ('error', type) or ('close', code, reason)."""
        deadline = asyncio.get_running_loop().time() + timeout
        while True:
            opcode, payload = await asyncio.wait_for(self.read(), deadline - asyncio.get_running_loop().time())
            if opcode == 8:
                code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
                return ("close", code, payload[2:].decode("utf-8", "replace"))
            if opcode == 1:
                reply = json.loads(payload)
                if reply.get("type") == "error":
                    return ("error", reply["error"]["type"])

    def abort(self):
        self.writer.transport.abort()


def part_faults(args) -> dict:
    from server.render import gl
    from server.settings import Settings

    settings = Settings(ws_max_message_bytes=64 * 1024)
    out: dict = {"machine": machine()}
    failures: list[str] = []
    with InProcessServer(settings) as srv:
        renderer = srv.app.state.renderer
        from quat_core import scene

        render_body = {"state": scene.state_to_dict(scene.default_state()), "width": 320, "height": 240,
                       "format": "jpeg"}
        status, _ = http_once(srv.port, "POST", "/api/v1/render", render_body)
        assert status == 200, status
        idle = srv.census()

        async def main():
            loop = asyncio.get_running_loop()
            phase_len = 1.5 if args.quick else 3.0
            stop_all = loop.time() + 100 * phase_len
            bystander = ViewClient(srv.ws_url, name="bystander")
            by_task = asyncio.create_task(bystander.run(stop_all))
            renders: list[tuple[float, int, float]] = []  # (started, status, seconds)
            render_stop = {"at": stop_all}

            async def render_client():
                conn = HTTPConnection(srv.port)
                while loop.time() < render_stop["at"]:
                    t0 = time.perf_counter()
                    status, _ = await conn.request("POST", "/api/v1/render", render_body)
                    renders.append((t0, status, time.perf_counter() - t0))
                conn.close()

            rc = [asyncio.create_task(render_client()) for _ in range(3)]
            await asyncio.sleep(phase_len)

            # 1. kill the render thread (an exception no handler expects, raised on it)
            class Killed(BaseException):
                pass

            original = renderer._take_buffer
            old_thread = renderer._thread

            def killer(*a, **k):
                renderer._take_buffer = original
                raise Killed("killed by bench/reliability.py")

            t_kill = time.perf_counter()
            renderer._take_buffer = killer
            await asyncio.sleep(phase_len)
            out["render_thread_replaced"] = renderer._thread is not old_thread and renderer._thread.is_alive()
            out["kill_recovery_s"] = _recovery(renders, t_kill)

            # 2. break the GL context: release it on its own thread, then let the frame use it
            cls_render = gl.GLRenderer.render

            def broken(self, *a, **k):
                gl.GLRenderer.render = cls_render
                self.ctx.release()
                return cls_render(self, *a, **k)

            t_break = time.perf_counter()
            gl.GLRenderer.render = broken
            await asyncio.sleep(phase_len)
            out["context_recovery_s"] = _recovery(renders, t_break)

            # 3. clients that vanish mid-frame: a drag, then the TCP connection dropped
            vanished = 0
            for i in range(100):
                raw = await RawWebSocket(srv.port).open()
                raw.writer.write(ws_frame(1, json.dumps({"type": "drag", "button": "left", "from": [10, 10],
                                                          "to": [40 + i, 30]}).encode()))
                await raw.writer.drain()
                await asyncio.sleep(0.002 * (i % 10))  # some before the frame, some during
                raw.abort()
                vanished += 1
            out["clients_vanished_mid_frame"] = vanished

            # 4. half a message, then gone
            for _ in range(20):
                raw = await RawWebSocket(srv.port).open()
                whole = ws_frame(1, b'{"type": "key", "key": "v"}' + b" " * 1000)
                raw.writer.write(whole[: len(whole) // 3])
                await raw.writer.drain()
                raw.abort()
            out["half_messages"] = 20

            # 5. clients that stop reading: they drag and never read a frame, then vanish
            stuck = []
            for _ in range(5):
                raw = await RawWebSocket(srv.port).open()
                stuck.append(raw)
            for k in range(int(phase_len * RATE_HZ)):
                for j, raw in enumerate(stuck):
                    raw.writer.write(ws_frame(1, json.dumps({"type": "drag", "button": "left",
                                                              "from": [100, 100], "to": [100 + k % 50, 90 + j]}).encode()))
                await asyncio.sleep(1 / RATE_HZ)
            for raw in stuck:
                raw.abort()
            out["clients_stopped_reading"] = len(stuck)

            # 6. oversized, malformed, binary, invalid UTF-8: each answered or closed with a reason
            answers: dict[str, int] = {}
            cases = [("oversized", 1, b'{"type":"key","key":"' + b"v" * (settings.ws_max_message_bytes + 10) + b'"}'),
                     ("invalid_json", 1, b'{"type": "drag", '),
                     ("not_an_object", 1, b"[1, 2, 3]"),
                     ("unknown_type", 1, b'{"type": "explode"}'),
                     ("nan", 1, b'{"type": "drag", "button": "left", "from": [NaN, 0], "to": [1, 1]}'),
                     ("binary", 2, os.urandom(300)),
                     ("invalid_utf8", 1, b'{"type": "\xff\xfe"}')]
            for _ in range(10 if args.quick else 30):
                for name, opcode, payload in cases:
                    raw = await RawWebSocket(srv.port).open()
                    raw.writer.write(ws_frame(opcode, payload))
                    try:
                        answer = await raw.answer()
                    except (asyncio.TimeoutError, asyncio.IncompleteReadError) as e:
                        answer = ("nothing", type(e).__name__)
                    except ConnectionResetError:
                        answer = ("reset", "")
                    key = f"{name} -> {' '.join(map(str, answer[:2]))}".strip()
                    answers[key] = answers.get(key, 0) + 1
                    # uvicorn itself answers invalid UTF-8 with close 1007 (no reason) and drops the
                    # connection, which the client may see as a reset; everything else must be an
                    # error reply or a close that says why.
                    # Likewise a message over the limit: the protocol layer closes 1009 as soon as it
                    # reads the frame's length, without reading the rest, so the client's unsent
                    # bytes may turn the close into a reset.
                    expected_bare = ((name == "invalid_utf8" and (answer[0] == "reset" or answer[:2] == ("close", 1007)))
                                     or (name == "oversized" and (answer[0] == "reset" or answer[:2] == ("close", 1009))))
                    if not expected_bare and (answer[0] in ("nothing", "reset")
                                              or (answer[0] == "close" and (answer[1] == 1011 or not answer[2]))):
                        failures.append(f"{name}: {answer}")
                    raw.abort()
            out["bad_messages"] = answers

            await asyncio.sleep(phase_len)
            render_stop["at"] = loop.time()
            await asyncio.gather(*rc)
            bystander.stop_at = loop.time()
            await by_task
            return bystander, renders

        bystander, renders = asyncio.run(main())
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (srv.census()["ws_connections"] or srv.census()["render_queue"]):
            time.sleep(0.1)
        time.sleep(0.5)
        after = srv.census()
    statuses = {}
    for _, status, _ in renders:
        statuses[status] = statuses.get(status, 0) + 1
    slowest = max(s for _, _, s in renders)
    out.update({
        "render_requests": statuses, "render_slowest_s": slowest,
        "bystander_frames": bystander.frames + bystander.stills,
        "bystander_longest_gap_s": max(bystander.gaps or [0]),
        "bystander_errors": bystander.errors, "idle_before": idle, "idle_after": after,
    })
    if set(statuses) - {200, 503}:
        failures.append(f"render statuses {statuses}")
    if slowest > 5:
        failures.append(f"a render took {slowest:.1f} s")
    for key in ("kill_recovery_s", "context_recovery_s"):
        if out[key] is None or out[key] > 2:
            failures.append(f"{key} = {out[key]}")
    if not out["render_thread_replaced"]:
        failures.append("the render thread was not replaced")
    if bystander.errors or bystander.frames == 0:
        failures.append(f"bystander: {bystander.errors[:3]}")
    for key in ("ws_connections", "render_queue"):
        if after[key] != idle[key]:
            failures.append(f"{key}: {idle[key]} before, {after[key]} after")
    if after["server_tasks"] is not None and idle["server_tasks"] is not None \
            and after["server_tasks"] > idle["server_tasks"] + 2:
        failures.append(f"server tasks {idle['server_tasks']} -> {after['server_tasks']}")
    out["failures"] = failures
    out["pass"] = not failures
    report("faults", {k: v for k, v in out.items() if k not in ("bad_messages",)})
    for key, n in sorted(out["bad_messages"].items()):
        print(f"    {key:44s} x{n}")
    return out


def _recovery(renders, since: float):
    """Seconds from ``since`` to the first 200 after the first failure (0 if nothing failed)."""
    after = sorted(r for r in renders if r[0] >= since - 1)
    failed = [r for r in after if r[1] != 200]
    if not failed:
        return 0.0
    ok = [r for r in after if r[1] == 200 and r[0] >= failed[0][0]]
    return (ok[0][0] + ok[0][2] - since) if ok else None


# ---------------------------------------------------------------- scale

def _http_load_process(port, seconds, connections, queue):
    async def main():
        loop = asyncio.get_running_loop()
        latencies, errors = [], []
        await api_client(port, loop.time() + seconds, [("/api/v1/quat/multiply", MULTIPLY)], latencies,
                         errors, connections)
        return len(latencies), len(errors)

    queue.put(asyncio.run(main()))


def _view_load_process(ws_url, seconds, clients, queue):
    async def main():
        loop = asyncio.get_running_loop()
        views = [ViewClient(ws_url) for _ in range(clients)]
        stop = loop.time() + 0.5 + seconds
        await asyncio.gather(*(v.run(stop) for v in views))
        return sum(v.frames for v in views), sum(len(v.errors) for v in views)

    queue.put(asyncio.run(main()))


def _in_processes(target, arguments, processes):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [ctx.Process(target=target, args=(*arguments, queue)) for _ in range(processes)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=600) for _ in procs]
    for p in procs:
        p.join(timeout=30)
    return [sum(r[0] for r in results), sum(r[1] for r in results)]


def part_scale(args) -> dict:
    seconds = 5 if args.quick else 15
    out: dict = {"machine": machine(), "seconds": seconds}
    for workers in (1, 2):
        with Server(workers=workers) as server:
            n, errors = _in_processes(_http_load_process, (server.port, seconds, 16), args.load_processes)
            out[f"multiply_per_s_{workers}w"] = n / seconds
            out[f"multiply_errors_{workers}w"] = errors
            frames, errors = _in_processes(_view_load_process, (server.ws_url, seconds, 8), args.load_processes)
            out[f"view_frames_per_s_{workers}w"] = frames / seconds
            out[f"view_errors_{workers}w"] = errors
    out["multiply_ratio_2w_over_1w"] = out["multiply_per_s_2w"] / out["multiply_per_s_1w"]
    out["view_ratio_2w_over_1w"] = out["view_frames_per_s_2w"] / out["view_frames_per_s_1w"]
    out["pass"] = not any(out[k] for k in out if "errors" in k)
    report("scale: 1 vs 2 workers (%d load processes)" % args.load_processes, out)
    return out


# ---------------------------------------------------------------- capacity

def part_capacity(args) -> dict:
    seconds = 4 if args.quick else 8
    out: dict = {"machine": machine(), "seconds": seconds, "server_cpus": "0 (taskset)", "steps": []}
    pinned = "0" if shutil.which("taskset") and (os.cpu_count() or 1) > 1 else None
    if pinned is not None:  # the clients keep off the server's core
        os.sched_setaffinity(0, set(range(1, os.cpu_count())))
    else:
        out["server_cpus"] = "all (no taskset)"
    with Server(cpus=pinned) as server:
        held = 0
        n = 1
        while n <= args.max_viewers:
            async def main():
                loop = asyncio.get_running_loop()
                views = [ViewClient(server.ws_url, size=(640, 480)) for _ in range(n)]
                await asyncio.gather(*(v.run(loop.time() + seconds) for v in views))
                return views

            views = asyncio.run(main())
            fps = [v.frames / seconds for v in views]
            lat = [x for v in views for x in v.latencies]
            step = {"viewers": n, "fps_median": statistics.median(fps), "fps_min": min(fps),
                    "latency_ms_p95": percentile(lat, 95), "errors": sum(len(v.errors) for v in views)}
            out["steps"].append(step)
            print("  capacity: %(viewers)3d dragging viewers: median %(fps_median).1f fps, min %(fps_min).1f fps, "
                  "p95 drag-to-frame %(latency_ms_p95).0f ms, %(errors)d errors" % step)
            if step["fps_median"] < 20 or step["errors"]:
                break
            held = n
            n *= 2
        out["dragging_viewers_per_core_at_20fps"] = held
        out["frames_per_s_one_core_max"] = max(st["fps_median"] * st["viewers"] for st in out["steps"])
        # Viewers who watch and drag now and then: what each costs while connected.
        idle = args.idle_viewers

        async def connected():
            from websockets.asyncio.client import connect

            before = rss_kib(server.proc.pid)
            t0 = time.perf_counter()
            sockets = []
            for _ in range(idle):
                ws = await connect(server.ws_url + VIEW, compression=None, max_size=None, proxy=None)
                await ws.recv()  # hello
                sockets.append(ws)

            async def first_still(ws):
                while not isinstance(await ws.recv(), bytes):
                    pass

            await asyncio.gather(*(first_still(ws) for ws in sockets))
            served = time.perf_counter() - t0
            await asyncio.sleep(0.5)
            after = rss_kib(server.proc.pid)
            await asyncio.gather(*(ws.close() for ws in sockets))
            return served, (after - before) / idle

        served, per_viewer = asyncio.run(connected())
        out["idle_viewers"] = idle
        out["idle_viewers_first_frames_s"] = served
        out["rss_kib_per_connected_viewer"] = per_viewer
    out["pass"] = held > 0
    report("capacity: one core", {k: v for k, v in out.items() if k != "steps"})
    return out


PARTS = {"load": part_load, "soak": part_soak, "faults": part_faults, "scale": part_scale,
         "capacity": part_capacity}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--part", action="append", choices=list(PARTS), help="run only this part (repeatable)")
    parser.add_argument("--quick", action="store_true", help="short durations (minutes, not a quarter hour)")
    parser.add_argument("--clients", type=int, default=50, help="view clients of the load part (default 50)")
    parser.add_argument("--load-processes", type=int, default=2, help="load generator processes (scale part)")
    parser.add_argument("--max-viewers", type=int, default=128, help="capacity: stop the doubling here")
    parser.add_argument("--idle-viewers", type=int, default=200, help="capacity: connected viewers not dragging")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    # SIGTERM ends the bench like Ctrl-C: the servers it started are stopped on the way out.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    print("machine:", machine())
    results, ok = {}, True
    for name in args.part or list(PARTS):
        results[name] = PARTS[name](args)
        ok = ok and results[name].get("pass", False)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, default=str))
    print("\nall passed" if ok else "\nSOME PART FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
