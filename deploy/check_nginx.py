"""Check deploy/nginx.conf for real: two QuatLab processes behind nginx, on loopback.

    .venv/bin/python deploy/check_nginx.py          # needs nginx (apt-get install nginx)

It takes deploy/nginx.conf as it is, changes only what a loopback test must
(the TLS listener becomes plain HTTP on a free port, the HTTP->HTTPS redirect
and the certificate lines go, the upstream points at the two processes it
starts), runs nginx in the foreground with its files in a temporary folder,
and checks through nginx: the pages and their CSP, the API, the live view's
WebSocket upgrade (a frame arrives), the Origin check (this site's page in,
another site's out), that both processes take live views, and a short burst
of view clients. It stops everything it started and exits non-zero on a
failure.
"""

from __future__ import annotations

import json
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import ServeProcess, free_port, http_once  # noqa: E402
from bench.clients import ViewClient, warm_render  # noqa: E402


def loopback_conf(port: int, upstreams: list[int], timeouts_s: int | None = None) -> str:
    """deploy/nginx.conf for loopback: plain HTTP on ``port``, ``upstreams`` behind it, and
    (``timeouts_s``) the client header and body timeouts shortened, for a test that waits on them."""
    conf = (ROOT / "deploy" / "nginx.conf").read_text()
    if timeouts_s is not None:
        conf, n = re.subn(r"(client_(?:header|body)_timeout)\s+\d+s;", rf"\1 {timeouts_s}s;", conf)
        assert n == 2, "deploy/nginx.conf must set client_header_timeout and client_body_timeout"
    conf = re.sub(r"server \{\s*listen 80;.*?\n\}\n", "", conf, flags=re.S)  # the redirect
    conf = conf.replace("listen 443 ssl;", f"listen 127.0.0.1:{port};")
    conf = re.sub(r"\n\s*ssl_certificate.*", "", conf)
    conf = re.sub(r"\n\s*server 127\.0\.0\.1:\d+;", "", conf)
    servers = "".join(f"\n    server 127.0.0.1:{p};" for p in upstreams)
    conf = conf.replace("least_conn;", "least_conn;" + servers, 1)
    return ("worker_processes 1;\npid nginx.pid;\nerror_log error.log;\nevents {}\n"
            "http {\nlog_format up '$upstream_addr $status \"$request\"';\naccess_log access.log up;\n"
            + conf + "\n}\n")


NGINX = shutil.which("nginx") or "/usr/sbin/nginx"


@contextmanager
def nginx_in_front(upstreams: list[int], timeouts_s: int | None = None):
    """nginx (deploy/nginx.conf made loopback) in front of ``upstreams``; yields its port."""
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        (Path(tmp) / "nginx.conf").write_text(loopback_conf(port, upstreams, timeouts_s))
        proc = subprocess.Popen([NGINX, "-p", tmp, "-c", "nginx.conf", "-g", "daemon off;"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + 10
            while True:
                try:
                    if http_once(port, "GET", "/api/v1/version")[0] == 200:
                        break
                except OSError:
                    pass
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError("nginx did not start: " + proc.stderr.read().decode()[-1500:])
                time.sleep(0.1)
            yield port, Path(tmp)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
            proc.stderr.close()


def slow_headers_are_cut(port: int, timeout_s: float) -> bool:
    """Headers sent in part and then nothing: nginx ends the connection within about ``timeout_s``."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s + 10) as s:
        s.sendall(b"GET /api/v1/version HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # no blank line: not done
        t0 = time.monotonic()
        try:
            reply = s.recv(4096)
        except ConnectionResetError:
            reply = b""
        waited = time.monotonic() - t0
    return (reply == b"" or reply.startswith(b"HTTP/1.1 408")) and waited < timeout_s + 5


def main() -> int:
    import asyncio

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    if not Path(NGINX).exists():
        print("nginx is not installed (apt-get install nginx)")
        return 2
    failures: list[str] = []

    def check(ok: bool, what: str) -> None:
        print(("  ok    " if ok else "  FAIL  ") + what)
        if not ok:
            failures.append(what)

    with ServeProcess() as a, ServeProcess() as b:
        warm_render(a.port)
        warm_render(b.port)
        with nginx_in_front([a.port, b.port]) as (port, tmp):
            print(f"nginx on 127.0.0.1:{port} in front of QuatLab on {a.port} and {b.port}")
            status, body = http_once(port, "GET", "/")
            check(status == 200 and b"<html" in body.lower(), "GET / through nginx")
            raw = subprocess.run(["curl", "-sI", f"http://127.0.0.1:{port}/"], capture_output=True, text=True).stdout
            check(f"ws://127.0.0.1:{port}" in raw, "the CSP's connect-src names the host the browser used")
            status, body = http_once(port, "POST", "/api/v1/quat/multiply", {"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]})
            check(status == 200 and json.loads(body)["result"] == [0, 1, 0, 0], "POST /api/v1/quat/multiply")
            origin = f"http://127.0.0.1:{port}"
            with connect(f"ws://127.0.0.1:{port}/api/v1/view", origin=origin, open_timeout=10) as ws:
                hello = json.loads(ws.recv(timeout=10))
                got_frame = False
                end = time.monotonic() + 10
                while time.monotonic() < end and not got_frame:
                    got_frame = isinstance(ws.recv(timeout=10), bytes)
                check(hello["type"] == "hello" and got_frame, "the view's WebSocket upgrades and a frame arrives")
            try:
                with connect(f"ws://127.0.0.1:{port}/api/v1/view", origin="https://evil.example", open_timeout=10):
                    refused = False
            except InvalidStatus as e:
                refused = e.response.status_code == 403
            check(refused, "a page from another origin is refused (403) through nginx")

            async def burst():
                loop = asyncio.get_running_loop()
                views = [ViewClient(f"ws://127.0.0.1:{port}") for _ in range(8)]
                await asyncio.gather(*(v.run(loop.time() + 4) for v in views))
                return views

            views = asyncio.run(burst())
            fps = [v.frames / 4 for v in views]
            check(all(not v.errors for v in views) and min(fps) > 0,
                  f"8 dragging views through nginx: {sum(fps):.0f} frames/s in all, each >= {min(fps):.1f}")
            time.sleep(0.5)  # nginx logs a WebSocket when it ends
            log = (Path(tmp) / "access.log").read_text()
            views_on = {p: len(re.findall(rf"127\.0\.0\.1:{p} 101 ", log)) for p in (a.port, b.port)}
            check(all(views_on.values()), f"both QuatLab processes took live views: {views_on}")
        with nginx_in_front([a.port], timeouts_s=2) as (port, _):
            check(slow_headers_are_cut(port, 2), "headers that trickle in are cut off (client_header_timeout)")
    print("all checks passed" if not failures else f"{len(failures)} check(s) failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
