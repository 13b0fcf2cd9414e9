"""Helpers the benchmarks share: the machine's description, percentiles, starting a server.

Each was written once per benchmark before; one copy keeps their figures comparable
(the same percentile, the same machine line).
"""

from __future__ import annotations

import math
import os
import platform
import struct
import socket
import subprocess
import time
from pathlib import Path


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
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
