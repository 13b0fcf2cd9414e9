"""A lecture hall's network, in a network namespace of its own (tests and bench/follow.py).

A follower in a hall opens ``http://LAN-ADDRESS:PORT``, which is not a secure
context: no WebCodecs, unlike ``http://127.0.0.1``. To test what students get,
the server and Chromium run inside a namespace whose one interface
(a veth pair, both ends inside) has an address of 198.18.0.0/15, the range set aside for benchmarks
(RFC 2544): the page is on ``http://198.18.0.10:PORT`` and no packet leaves
the namespace, nor does the machine's own network see the address.

    with Hall() as hall:                        # root only (ip netns); hall.skip_reason()
        with hall.serve("--lecture") as server:  # quatlab serve inside: server.url
            sock = hall.connect(server.port)     # a socket opened inside, for any client
            browser = p.chromium.launch(executable_path=hall.chromium())

Linux applies a namespace per thread: ``connect`` enters the namespace on a
short-lived thread of its own (``setns``), opens the socket there and hands it
back; the socket stays in the namespace whichever thread then uses it.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench._common import stop

ROOT = Path(__file__).resolve().parent.parent
#: The hall's address (198.18.0.0/15: benchmarking, never routed) and its interface.
ADDRESS = "198.18.0.10"
PREFIX = 24
INTERFACE, PEER = "hall0", "hall1"
CLONE_NEWNET = 0x40000000
_names = itertools.count(1)


def skip_reason() -> str | None:
    """Why a hall cannot be made here (None when it can): namespaces need root and ``ip``."""
    if not sys.platform.startswith("linux"):
        return "network namespaces are Linux's"
    if os.geteuid() != 0:
        return "a lecture hall's network namespace needs root (ip netns add)"
    if shutil.which("ip") is None:
        return "the ip command is missing (apt-get install iproute2)"
    return None


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {done.stderr.strip()}")


def _remove_orphans() -> None:
    """Remove the halls of processes that are gone (a test run killed before its cleanup)."""
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    for name in re.findall(r"^qlhall(\d+)n\d+", listed, re.M):
        pid = int(name)
        if not os.path.exists(f"/proc/{pid}"):
            for ns in re.findall(rf"^(qlhall{pid}n\d+)", listed, re.M):
                subprocess.run(["ip", "netns", "del", ns], capture_output=True)


class Hall:
    """One namespace ``qlhall<pid>n`` with loopback and ``hall0`` at ADDRESS, removed on exit."""

    def __init__(self):
        self.name = f"qlhall{os.getpid()}n{next(_names)}"
        self.address = ADDRESS
        self.procs: list[subprocess.Popen] = []
        self._tmp = None

    def __enter__(self):
        why = skip_reason()
        if why:
            raise RuntimeError(why)
        _remove_orphans()
        _ip("netns", "add", self.name)
        try:
            _ip("-n", self.name, "link", "set", "lo", "up")
            # A veth pair, both ends inside (this kernel may lack the dummy type): the
            # hall's side has the address, the other end only keeps the link up.
            _ip("-n", self.name, "link", "add", INTERFACE, "type", "veth", "peer", "name", PEER)
            _ip("-n", self.name, "addr", "add", f"{ADDRESS}/{PREFIX}", "dev", INTERFACE)
            for link in (INTERFACE, PEER):
                _ip("-n", self.name, "link", "set", link, "up")
        except Exception:
            self.__exit__()
            raise
        self._tmp = tempfile.mkdtemp(prefix=f"{self.name}-")
        return self

    def __exit__(self, *exc):
        for proc in self.procs:
            stop(proc, timeout=20)
        self.procs.clear()
        subprocess.run(["ip", "netns", "del", self.name], capture_output=True)
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)

    # ------------------------------------------------------------- inside

    def command(self, argv: list[str]) -> list[str]:
        """``argv`` run inside the hall (``ip netns exec`` execs it: same pid, same fds)."""
        return ["ip", "netns", "exec", self.name, *argv]

    def popen(self, argv: list[str], **kw) -> subprocess.Popen:
        proc = subprocess.Popen(self.command(argv), **kw)
        self.procs.append(proc)
        return proc

    def chromium(self, path: str = "/usr/bin/chromium") -> str:
        """An executable that starts Chromium inside the hall, for Playwright's executable_path."""
        wrapper = Path(self._tmp) / "chromium"
        wrapper.write_text(f'#!/bin/sh\nexec ip netns exec {self.name} {path} "$@"\n')
        wrapper.chmod(0o755)
        return str(wrapper)

    def connect(self, port: int, host: str = ADDRESS, timeout: float = 10.0) -> socket.socket:
        """A TCP socket connected to ``host:port`` inside the hall."""
        out: list = []

        def inside():
            try:
                libc = ctypes.CDLL(None, use_errno=True)
                with open(f"/run/netns/{self.name}") as ns:
                    if libc.setns(ns.fileno(), CLONE_NEWNET) != 0:
                        raise OSError(ctypes.get_errno(), "setns failed")
                out.append(socket.create_connection((host, port), timeout=timeout))
            except BaseException as e:  # noqa: BLE001 - handed to the caller
                out.append(e)

        thread = threading.Thread(target=inside)  # this thread alone enters; it ends here
        thread.start()
        thread.join()
        if isinstance(out[0], BaseException):
            raise out[0]
        return out[0]

    def get(self, port: int, path: str, timeout: float = 10.0, host: str = ADDRESS) -> tuple[int, bytes]:
        """GET ``http://host:port/path`` from inside the hall: (status, body)."""
        with self.connect(port, host, timeout=timeout) as s:
            s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close\r\n\r\n".encode())
            data = b""
            while chunk := s.recv(65536):
                data += chunk
        head, _, body = data.partition(b"\r\n\r\n")
        status = int(head.split(b" ", 2)[1])
        if b"transfer-encoding: chunked" in head.lower():
            body = _unchunk(body)
        return status, body

    def get_json(self, port: int, path: str):
        status, body = self.get(port, path)
        return status, json.loads(body)

    @contextlib.contextmanager
    def serve(self, *flags: str, port: int = 8000, env: dict | None = None, timeout: float = 60.0,
              host: str = ADDRESS):
        """``quatlab serve --port PORT FLAGS`` inside the hall, ready when the block starts
        (``server.url`` is the address a student opens; ``host``: where it answers, e.g.
        127.0.0.1 for a server that listens on loopback only)."""
        argv = ["serve", "--port", str(port), *flags]
        code = f"import sys; from quatlab.cli import main; sys.exit(main({argv!r}))"
        environ = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
        log = open(Path(self._tmp) / f"serve-{port}.log", "w+b")
        proc = self.popen([sys.executable, "-c", code], cwd=ROOT, env=environ, stdout=log, stderr=subprocess.STDOUT)
        server = Served(self, proc, port, log)
        deadline = time.monotonic() + timeout
        while True:
            try:
                if self.get(port, "/api/v1/version", timeout=2, host=host)[0] == 200:
                    break
            except OSError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise RuntimeError("the server did not start in the hall: " + server.output()[-2000:])
            time.sleep(0.1)
        try:
            yield server
        finally:
            stop(proc, timeout=20)
            log.close()


class Served:
    """A ``quatlab serve`` process in a hall: its port, the URL a student opens, its output."""

    def __init__(self, hall: Hall, proc: subprocess.Popen, port: int, log):
        self.hall, self.proc, self.port, self.log = hall, proc, port, log
        self.url = f"http://{hall.address}:{port}"
        self.ws_url = f"ws://{hall.address}:{port}"

    def output(self) -> str:
        self.log.flush()
        self.log.seek(0)
        return self.log.read().decode("utf-8", "replace")


def _unchunk(body: bytes) -> bytes:
    out = b""
    while body:
        size, _, rest = body.partition(b"\r\n")
        n = int(size.split(b";")[0] or b"0", 16)
        if n == 0:
            break
        out += rest[:n]
        body = rest[n + 2:]
    return out
