"""Helpers the benchmarks and the tests share: the machine's description, percentiles,
starting a server in its own process, a raw HTTP request, a raw WebSocket client.

Each was written once per benchmark (and once more in the tests) before; one copy keeps
their figures comparable (the same percentile, the same machine line) and their servers
alike (the real ``quatlab serve`` command line).
"""

from __future__ import annotations

import base64
import json
import math
import os
import platform
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def machine(*extra: str) -> str:
    """One line naming what the figures were measured on: CPU, cores, OS, Python, load
    average (other programs running make every figure worse), then ``extra``."""
    try:
        load = "load %.2f %.2f %.2f" % os.getloadavg()
    except (AttributeError, OSError):  # no load average on this OS
        load = "load ?"
    return ", ".join([cpu_model(), f"{os.cpu_count()} CPUs", f"{platform.system()} {platform.release()}",
                      f"Python {platform.python_version()}", load, *extra])


def percentile(values, p: float) -> float:
    """The p-th percentile (0..100) of values, interpolating linearly between the two
    nearest samples (numpy's default); nan for no values."""
    if not values:
        return float("nan")
    values = sorted(values)
    k = (len(values) - 1) * p / 100
    lo, hi = math.floor(k), math.ceil(k)
    return values[lo] + (values[hi] - values[lo]) * (k - lo)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(proc: subprocess.Popen, port: int, timeout: float = 30) -> None:
    """Wait until ``proc`` (started with ``stderr=PIPE``) accepts connections on ``port``.

    If it exits first or takes longer than ``timeout`` seconds, it is killed and
    ``SystemExit`` says why (with the end of its stderr)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            pass
        if proc.poll() is not None:
            raise SystemExit("the server did not start: " + proc.stderr.read().decode()[-2000:])
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            raise SystemExit(f"the server did not start in {timeout:g} s")
        time.sleep(0.05)


def stop(proc: subprocess.Popen, timeout: float = 10) -> None:
    """End a server process: SIGTERM, then SIGKILL if it is still there after ``timeout`` s."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def ws_frame(opcode: int, payload: bytes) -> bytes:
    """One final, masked WebSocket frame as a client sends it (RFC 6455 section 5.2),
    built by hand so tests and benchmarks can also send what no library would."""
    n = len(payload)
    head = bytes([0x80 | opcode])
    if n < 126:
        head += bytes([0x80 | n])
    elif n < 65536:
        head += bytes([0x80 | 126]) + struct.pack("!H", n)
    else:
        head += bytes([0x80 | 127]) + struct.pack("!Q", n)
    mask = os.urandom(4)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


# ---------------------------------------------------------------- a server in its own process

class ServeProcess:
    """``quatlab serve`` (the real command line, ``flags`` added) on a free loopback port, in
    its own process; ready (``GET /api/v1/version`` answers) when the ``with`` block starts.

    ``app``: instead of the real app, a uvicorn factory ``"module:function"`` (a benchmark's
    app with an extra route), served with the same options as ``quatlab serve``.
    ``cpus``: pin it with taskset (e.g. ``"0"``). ``env``: extra environment variables."""

    def __init__(self, *flags: str, app: str | None = None, cpus: str | None = None, env: dict | None = None,
                 timeout: float = 60, nofile: int | None = None, log: Path | None = None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"
        self.flags, self.app, self.cpus, self.env, self.timeout = list(flags), app, cpus, env, timeout
        self.nofile = nofile  # its file descriptor limit (RLIMIT_NOFILE), to exhaust it cheaply
        self.log = log  # its stderr goes to this file (its size is the log's growth) instead of a pipe

    def command(self) -> list[str]:
        argv = ["serve", "--host", "127.0.0.1", "--port", str(self.port), *self.flags]
        if self.app is None:
            code = f"import sys; from quatlab.cli import main; sys.exit(main({argv!r}))"
        else:
            code = ("import uvicorn; from quatlab.settings import Settings, uvicorn_options; "
                    f"uvicorn.run({self.app!r}, factory=True, host='127.0.0.1', port={self.port}, "
                    "log_level='warning', access_log=False, **uvicorn_options(Settings.from_env()))")
        cmd = [sys.executable, "-c", code]
        return ["taskset", "-c", self.cpus, *cmd] if self.cpus is not None else cmd

    def __enter__(self):
        env = {**os.environ, "PYTHONPATH": str(ROOT), **(self.env or {})}
        limit = None
        if self.nofile is not None:
            def limit():
                import resource

                resource.setrlimit(resource.RLIMIT_NOFILE, (self.nofile, self.nofile))
        self.proc = subprocess.Popen(self.command(), cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE if self.log is None else open(self.log, "wb"),
                                     preexec_fn=limit)
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                if http_once(self.port, "GET", "/api/v1/version", timeout=2)[0] == 200:
                    return self
            except OSError:
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.__exit__()
                raise RuntimeError("the server did not start: " + self.stderr_tail())
            time.sleep(0.1)

    def stderr_tail(self) -> str:
        try:
            if self.log is not None:
                return Path(self.log).read_text("utf-8", "replace")[-2000:]
            return self.proc.stderr.read().decode("utf-8", "replace")[-2000:]
        except (OSError, ValueError):
            return ""

    def __exit__(self, *exc):
        stop(self.proc, timeout=20)
        if self.proc.stderr is not None:
            self.proc.stderr.close()


def connect_from(source: str, port: int, timeout: float = 5) -> socket.socket:
    """A TCP connection to 127.0.0.1:``port`` from the loopback address ``source`` (127.0.0.2 ...):
    to the server, another machine."""
    return socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(source, 0))


def http_once(port: int, method: str, path: str, body=None, timeout=30, source: str = "127.0.0.1",
              host: str | None = None) -> tuple[int, bytes]:
    """One HTTP/1.1 request on a fresh connection (blocking): (status, body)."""
    data = b"" if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    head = (f"{method} {path} HTTP/1.1\r\nHost: {host or f'127.0.0.1:{port}'}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\nConnection: close\r\n\r\n").encode()
    with connect_from(source, port, timeout) as s:
        s.sendall(head + data)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    return int(reply[9:12]), reply.partition(b"\r\n\r\n")[2]


# ---------------------------------------------------------------- a raw WebSocket client

class RawWS:
    """A blocking WebSocket client that can send what a well-behaved one cannot (invalid
    UTF-8, half frames, binary junk) and reads frames as they come (RFC 6455)."""

    def __init__(self, port: int, path: str = "/api/v1/view", timeout: float = 5.0, source: str = "127.0.0.1"):
        self.sock = connect_from(source, port, timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           f"Sec-WebSocket-Version: 13\r\n\r\n").encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            self.buf += chunk
        head, _, self.buf = self.buf.partition(b"\r\n\r\n")
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError(f"handshake refused: {head[:100]!r}")

    def send(self, opcode: int, payload: bytes) -> None:
        self.sock.sendall(ws_frame(opcode, payload))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendall(data)

    def _exactly(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("connection closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def read(self) -> tuple[int, bytes]:
        """The next frame: (opcode, payload); 8 is a close (code and reason in the payload)."""
        b0, b1 = self._exactly(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack("!H", self._exactly(2))[0]
        elif n == 127:
            n = struct.unpack("!Q", self._exactly(8))[0]
        return b0 & 0x0F, self._exactly(n)

    def until(self, stop) -> tuple:
        """Read until a close, ``("close", code, reason)``, or until ``stop(reply)`` is true for a
        JSON text message, ``("ok", [error types seen before it])``."""
        errors = []
        while True:
            opcode, payload = self.read()
            if opcode == 8:
                code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
                return ("close", code, payload[2:].decode("utf-8", "replace"))
            if opcode == 1:
                reply = json.loads(payload)
                if reply.get("type") == "error":
                    errors.append(reply["error"]["type"])
                    assert reply["error"]["msg"], reply  # a message a student can act on
                if stop(reply):
                    return ("ok", errors)

    def abort(self) -> None:
        """Drop the TCP connection without a close frame (a laptop lid shut, a tab killed)."""
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        except OSError:
            pass
        self.sock.close()

    def close(self) -> None:
        self.sock.close()
class RedisServer:
    """A real ``redis-server`` on a free loopback port, nothing saved to disk, for the
    rooms' tests and ``bench/follow.py`` (``with RedisServer() as r: r.url``)."""

    def __init__(self, executable: str = "redis-server"):
        self.executable = executable
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc = None

    def __enter__(self):
        self.proc = subprocess.Popen(
            [self.executable, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "no", "--daemonize", "no", "--loglevel", "warning"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wait_listening(self.proc, self.port, timeout=15)
        return self

    def __exit__(self, *exc):
        stop(self.proc)
