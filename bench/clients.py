"""The clients the reliability benchmark (and deploy/check_nginx.py) load a server with:
a keep-alive HTTP client, an API load loop, a live view dragging in a circle, a live view
that only presses keys. Each is small and speaks only the public protocols (HTTP, the
view's WebSocket messages of docs/view-protocol.md): nothing reaches into the server.
"""

from __future__ import annotations

import asyncio
import json
import math
import random
import time

from bench._common import http_once

VIEW = "/api/v1/view"
RATE_HZ = 60  # a browser's pointermove rate
MULTIPLY = {"a": [0.5, 0.5, 0.5, 0.5], "b": [0.0, 1.0, 0.0, 0.0]}


def warm_render(port: int, times: int = 4) -> None:
    """A few renders (one per worker process, with luck) so the GL contexts exist before timing."""
    from quat_core import scene

    body = {"state": scene.state_to_dict(scene.default_state()), "width": 64, "height": 64, "format": "jpeg"}
    for _ in range(times):
        status, text = http_once(port, "POST", "/api/v1/render", body)
        if status != 200:
            raise RuntimeError(f"the server cannot render ({status}): {text[:300]!r}")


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

        self.stop_at = stop_at
        self._sent: dict[int, float] = {}  # drag id -> when it was sent
        self._last_frame = None
        try:
            async with connect(self.url, compression=None, max_size=None, proxy=None, open_timeout=30,
                               ping_interval=None) as ws:
                hello = json.loads(await ws.recv())
                if hello.get("type") != "hello":
                    self.errors.append(f"no hello: {hello}")
                    return
                w, h = self.size
                await ws.send(json.dumps({"type": "viewport", "width": w, "height": h, "dpr": 1}))
                read = asyncio.create_task(self._read(ws, max_frames))
                await self._drag(ws, read)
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

    async def _drag(self, ws, read: asyncio.Task) -> None:
        """A drag in a circle, one message per tick of ``hz``, until stop_at or the reader ends."""
        loop = asyncio.get_running_loop()
        w, h = self.size
        cx, cy = w / 2, h / 2
        x, y = cx + 100, cy
        await ws.send(json.dumps({"type": "down", "button": "left", "at": [x, y]}))
        phase, ident, step = random.random() * 6.28, 0, 1 / self.hz
        next_at = loop.time()
        while loop.time() < self.stop_at and not read.done() and self.close is None:
            ident += 1
            angle = phase + ident * 0.05
            nx, ny = cx + 100 * math.cos(angle), cy + 80 * math.sin(angle)
            self._sent[ident] = time.perf_counter()
            await ws.send(json.dumps({"type": "drag", "button": "left", "from": [x, y], "to": [nx, ny],
                                      "id": ident}))
            x, y = nx, ny
            if len(self._sent) > 10_000:
                self._sent.clear()
            # Like a browser: a late tick is not made up for with a burst.
            next_at = max(next_at + step, loop.time())
            await asyncio.sleep(max(0.0, next_at - loop.time()))

    async def _read(self, ws, max_frames: int | None) -> None:
        """Every message until the server closes (recorded in ``close``) or ``max_frames``."""
        from websockets.exceptions import ConnectionClosed

        pending = None  # the state message that announces the next image
        try:
            async for message in ws:
                if isinstance(message, str):
                    pending = self._on_text(json.loads(message))
                    continue
                self._on_image(pending)
                pending = None
                if max_frames is not None and self.frames >= max_frames:
                    return
        except ConnectionClosed as e:
            self.close = (e.rcvd.code, e.rcvd.reason) if e.rcvd else (1006, "no close frame")

    def _on_text(self, reply: dict):
        """Record an error or a render error; a state message with an image is returned (pending)."""
        kind = reply.get("type")
        if kind == "error":
            self.errors.append(json.dumps(reply["error"])[:200])
        elif kind == "state":
            if reply.get("render_error"):
                self.render_errors.append(reply["render_error"]["type"])
            return reply if reply.get("image") else None
        return None

    def _on_image(self, state) -> None:
        """Count a frame (moving or still), its gap since the last, and its drag-to-frame latency."""
        now = time.perf_counter()
        if self._last_frame is not None:
            self.gaps.append(now - self._last_frame)
        self._last_frame = now
        if state is None:
            self.errors.append("an image without its state message")
            return
        if state["image"]["still"]:
            self.stills += 1
        else:
            self.frames += 1
        ident = state.get("input")
        if ident in self._sent:
            self.latencies.append((now - self._sent.pop(ident)) * 1000)
        for old in [k for k in self._sent if k < (ident or 0)]:
            del self._sent[old]  # merged into this frame


async def request_loop(port: int, stop_at: float, method: str, path: str, body=None, *,
                       statuses: dict, latencies: list | None = None, every_s: float = 0.0) -> None:
    """Send one request after another (``every_s`` apart at most) until ``stop_at`` (loop time),
    counting statuses and recording latencies (ms). ``body``: JSON bytes or an object."""
    loop = asyncio.get_running_loop()
    conn = HTTPConnection(port)
    data = body if body is None or isinstance(body, bytes) else json.dumps(body).encode()
    try:
        while loop.time() < stop_at:
            t0 = time.perf_counter()
            try:
                status, _ = await conn.request(method, path, data)
            except (OSError, asyncio.IncompleteReadError) as e:
                status = type(e).__name__
                conn.close()
            statuses[status] = statuses.get(status, 0) + 1
            took = time.perf_counter() - t0
            if latencies is not None:
                latencies.append(took * 1000)
            if every_s:
                await asyncio.sleep(max(0.0, every_s - took))
    finally:
        conn.close()


class KeyPresser:
    """A live view that asks for a huge viewport and presses keys ``hz`` times a second,
    reading (and dropping) whatever comes back: a student trying to make the server render
    big stills as fast as it can."""

    def __init__(self, ws_url: str, size=(16384, 16384), hz: float = 30, keys="vo"):
        self.url, self.size, self.hz, self.keys = ws_url + VIEW, size, hz, keys
        self.received = 0
        self.close = None

    async def run(self, stop_at: float) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed

        loop = asyncio.get_running_loop()
        try:
            async with connect(self.url, compression=None, max_size=None, proxy=None, open_timeout=30,
                               ping_interval=None) as ws:
                await ws.recv()  # hello
                w, h = self.size
                await ws.send(json.dumps({"type": "viewport", "width": w, "height": h, "dpr": 1}))

                async def drain():
                    async for _ in ws:
                        self.received += 1

                reader = asyncio.create_task(drain())
                i = 0
                while loop.time() < stop_at and not reader.done():
                    await ws.send(json.dumps({"type": "key", "key": self.keys[i % len(self.keys)]}))
                    i += 1
                    await asyncio.sleep(1 / self.hz)
                reader.cancel()
        except ConnectionClosed as e:
            self.close = (e.rcvd.code, e.rcvd.reason) if e.rcvd else (1006, "no close frame")
        except OSError as e:
            self.close = (None, f"{type(e).__name__}: {e}")
