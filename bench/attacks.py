"""A hostile class below the request, for ``bench/reliability.py --part attacks``.

Each attack runs from other loopback addresses (127.0.0.2 and up: to the server, other
machines), in a process and session of its own, for a bounded time with a bounded
number of connections, and stops by itself; it returns what it saw (counts by outcome).
The attacks are the classes of issue 25: connections that never speak (up to the
connection budget, then far past the file descriptor limit), WebSockets flooding pings
without reading, costly operations in a loop, rooms squatted and churned, hostile Host
headers.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import struct

#: Addresses the attackers use (the bystander is 127.0.0.1).
SOURCES = [f"127.0.0.{i}" for i in range(2, 18)]


async def _open(port: int, source: str):
    return await asyncio.open_connection("127.0.0.1", port, local_addr=(source, 0))


def _count(seen: dict, what) -> None:
    seen[what] = seen.get(what, 0) + 1


async def _http(reader, writer, method: str, path: str, body: bytes = b"", host: bytes = b"x") -> int:
    """One keep-alive request on an open connection: its status."""
    writer.write(f"{method} {path} HTTP/1.1\r\n".encode() + b"Host: " + host +
                 f"\r\nContent-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n".encode() + body)
    await writer.drain()
    head = await reader.readuntil(b"\r\n\r\n")
    length = 0
    for line in head.split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            length = int(line.split(b":")[1])
    await reader.readexactly(length)
    if b"connection: close" in head.lower():
        raise ConnectionResetError("closed by the server")
    return int(head[9:12])


async def _until(deadline: float, job, seen: dict) -> None:
    """Run ``job()`` again and again until ``deadline``, counting how each run ended."""
    loop = asyncio.get_running_loop()
    while loop.time() < deadline:
        try:
            _count(seen, await asyncio.wait_for(job(), max(0.01, deadline - loop.time())))
        except asyncio.TimeoutError:
            _count(seen, "held to the end")
        except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError) as e:
            _count(seen, type(e).__name__)
            await asyncio.sleep(0.05)  # a refused connection is retried, not spun on


# ---------------------------------------------------------------- the attacks

async def silent(port: int, seconds: float, n: int) -> dict:
    """``n`` connections that never send a byte, each reopened as soon as the server drops it."""
    deadline, seen = asyncio.get_running_loop().time() + seconds, {}

    async def hold(source):
        reader, writer = await _open(port, source)
        try:
            data = await reader.read(65536)  # until the server answers (503) or closes it
            return "answered 503" if data.startswith(b"HTTP/1.1 503") else "closed by the server"
        finally:
            writer.close()

    await asyncio.gather(*(_until(deadline, lambda s=SOURCES[i % len(SOURCES)]: hold(s), seen) for i in range(n)))
    return seen


async def ping_flood(port: int, seconds: float, n: int = 8) -> dict:
    """``n`` WebSockets sending ping frames as fast as TCP takes them, never reading."""
    deadline, seen = asyncio.get_running_loop().time() + seconds, {}
    ping = bytes([0x89, 0x80 | 125]) + b"\0\0\0\0" + b"p" * 125  # masked with zeros

    async def flood(source):
        reader, writer = await _open(port, source)
        key = base64.b64encode(os.urandom(16)).decode()
        writer.write((f"GET /api/v1/view HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                      f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        await reader.readuntil(b"\r\n\r\n")
        try:
            while True:
                writer.write(ping * 64)
                await writer.drain()
        finally:
            writer.close()

    await asyncio.gather(*(_until(deadline, lambda s=SOURCES[i % len(SOURCES)]: flood(s), seen) for i in range(n)))
    return seen


SAMPLE = json.dumps({"keyframes": [[{"t": [i, 0, 0], "r": [1, 0, 0, 0]}] for i in range(8)],
                     "method": "euler_xyz", "t": [1] * 2048}).encode()  # 6 kB, ~10 ms of work


async def costly(port: int, seconds: float, n: int = 4) -> dict:
    """``n`` clients looping the costliest small body: 2,048 euler_xyz samples in 6 kB."""
    deadline, seen = asyncio.get_running_loop().time() + seconds, {}

    async def loop_sample(source):
        reader, writer = await _open(port, source)
        try:
            while True:
                _count(seen, await _http(reader, writer, "POST", "/api/v1/keyframes/sample", SAMPLE))
        finally:
            writer.close()

    await asyncio.gather(*(_until(deadline, lambda s=SOURCES[i % len(SOURCES)]: loop_sample(s), seen)
                           for i in range(n)))
    return seen


async def _ws(port: int, source: str):
    reader, writer = await _open(port, source)
    key = base64.b64encode(os.urandom(16)).decode()
    writer.write((f"GET /api/v1/view HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    await reader.readuntil(b"\r\n\r\n")
    return reader, writer


def _text(message: dict) -> bytes:
    payload = json.dumps(message).encode()
    return bytes([0x81, 0x80 | 126]) + struct.pack("!H", len(payload)) + b"\0\0\0\0" + payload


async def _read_json(reader) -> dict | None:
    """The next text message (None for a binary one); raises on a close."""
    b0, b1 = await reader.readexactly(2)
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack("!H", await reader.readexactly(2))[0]
    elif n == 127:
        n = struct.unpack("!Q", await reader.readexactly(8))[0]
    payload = await reader.readexactly(n)
    if b0 & 0x0F == 8:
        raise ConnectionResetError("closed")
    return json.loads(payload) if b0 & 0x0F == 1 else None


async def _present(reader, writer) -> str:
    """Ask to present: "presenting" or the error's type."""
    writer.write(_text({"type": "viewport", "width": 64, "height": 48}) + _text({"type": "present", "id": 1}))
    await writer.drain()
    while True:
        reply = await _read_json(reader)
        if reply and reply.get("type") == "presenting":
            return "presenting"
        if reply and reply.get("type") == "error":
            return reply["error"]["type"]


async def rooms(port: int, seconds: float, squatters: int = 64) -> dict:
    """``squatters`` connections from two addresses each present and hold their room, while a
    third address creates and closes rooms in a loop."""
    deadline, seen = asyncio.get_running_loop().time() + seconds, {}

    async def squat(source):
        reader, writer = await _ws(port, source)
        try:
            _count(seen, "squat: " + await _present(reader, writer))
            while True:  # hold it, reading what comes
                await _read_json(reader)
        finally:
            writer.close()

    async def churn():
        reader, writer = await _ws(port, SOURCES[2])
        try:
            return "churn: " + await _present(reader, writer)
        finally:
            writer.close()

    await asyncio.gather(*(_until(deadline, lambda s=SOURCES[i % 2]: squat(s), seen) for i in range(squatters)),
                         _until(deadline, churn, seen))
    return seen


async def hosts(port: int, seconds: float, n: int = 4) -> dict:
    """``n`` clients looping requests with a 3,000-byte and a 60 kB Host (the QR code and a page)."""
    deadline, seen = asyncio.get_running_loop().time() + seconds, {}
    targets = [("/api/v1/view/rooms/AAAAAAAAAAAAAAAA/qr.svg", b"a" * 3000), ("/lessons", b"b" * 60_000),
               ("/", b"evil.example")]

    async def loop_hosts(source):
        reader, writer = await _open(port, source)
        try:
            while True:
                for path, host in targets:
                    _count(seen, await _http(reader, writer, "GET", path, host=host))
        finally:
            writer.close()

    await asyncio.gather(*(_until(deadline, lambda s=SOURCES[i % len(SOURCES)]: loop_hosts(s), seen)
                           for i in range(n)))
    return seen


ATTACKS = {"silent": silent, "ping_flood": ping_flood, "costly": costly, "rooms": rooms, "hosts": hosts}


def run(name: str, port: int, seconds: float, kwargs: dict, queue) -> None:
    """Process target: attack ``name`` for ``seconds``, its counts put on ``queue``."""
    os.setsid()  # a session of its own: other machines' programs, not the bench's
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    queue.put(asyncio.run(ATTACKS[name](port, seconds, **kwargs)))
