"""The embedded server defends itself below the request (server/netguard.py), through raw sockets.

Attackers connect from other loopback addresses (127.0.0.2 and up: to the server, other
machines), the bystander from 127.0.0.1:

- connections per address are capped: one more gets the JSON 503 with Retry-After;
- at the global budget an idle connection makes room, so never-speaking connections from
  many addresses cannot lock out anyone; when every connection is busy, a newcomer gets
  the JSON 503;
- a request's headers have a deadline (silent: closed; begun: 408);
- Content-Length with Transfer-Encoding is refused and the connection closed; what h11
  cannot parse is answered in the JSON shape;
- with a file descriptor limit far below what the attackers open, the server keeps
  serving, its descriptors stay under the limit and its log stays small;
- WebSocket control frames count: a ping flood is closed 1008, and a client that pings
  without reading is dropped once its pongs would queue past the bound;
- a silent live view is closed after its first-message deadline; a follower is not.
"""

from __future__ import annotations

import json
import os
import socket
import struct
import time
from contextlib import ExitStack
from pathlib import Path

import pytest

from bench._common import RawWS, ServeProcess, connect_from, http_once
from quatlab.settings import Settings

from .conftest import LiveServer, eventually
from .test_rooms import DRAG, Follower, present

VERSION = "/api/v1/version"


def read_all(sock: socket.socket, timeout: float = 5) -> bytes:
    sock.settimeout(timeout)
    data = b""
    try:
        while chunk := sock.recv(65536):
            data += chunk
    except ConnectionResetError:
        pass
    return data


def json_refusal(reply: bytes, status: int) -> dict:
    head, _, body = reply.partition(b"\r\n\r\n")
    assert head.startswith(f"HTTP/1.1 {status} ".encode()), reply[:200]
    assert b"content-type: application/json" in head.lower()
    detail = json.loads(body)["detail"]
    assert detail[0]["msg"], detail
    return {"head": head.lower(), "detail": detail}


def census(srv: LiveServer):
    """The server's census (server/netguard.py), made on its first connection."""
    from types import SimpleNamespace

    return getattr(srv.server.server_state, "quatlab_census", SimpleNamespace(open=0, by_address={}))


def test_one_address_over_its_cap_gets_json_503_and_others_are_served():
    with LiveServer(Settings(max_connections_per_address=20)) as srv, ExitStack() as stack:
        held = [stack.enter_context(connect_from("127.0.0.2", srv.port)) for _ in range(20)]
        eventually(lambda: census(srv).by_address.get("127.0.0.2") == 20, "the 20 connections counted", 5)
        extra = stack.enter_context(connect_from("127.0.0.2", srv.port))
        extra.sendall(f"GET {VERSION} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        refused = json_refusal(read_all(extra), 503)
        assert b"retry-after: 1" in refused["head"] and refused["detail"][0]["type"] == "busy"
        assert http_once(srv.port, "GET", VERSION)[0] == 200  # the bystander
        assert http_once(srv.port, "GET", VERSION, source="127.0.0.3")[0] == 200  # another machine
        assert len(held) == 20


def test_at_the_budget_idle_connections_make_room_and_busy_ones_get_503():
    with LiveServer(Settings(max_connections=30, header_timeout_s=30)) as srv, ExitStack() as stack:
        # A keep-alive connection of the bystander, opened before the attack.
        mine = stack.enter_context(socket.create_connection(("127.0.0.1", srv.port), timeout=5))
        for source in ("127.0.0.2", "127.0.0.3", "127.0.0.4"):
            for _ in range(20):  # 60 that never speak, from three "machines"
                stack.enter_context(connect_from(source, srv.port))
        eventually(lambda: census(srv).open == 30, "the budget filled", 5)
        for _ in range(10):  # new connections are served, each in an idle one's place
            assert http_once(srv.port, "GET", VERSION)[0] == 200
        assert census(srv).open <= 30
        # The room was made by the crowded addresses: the bystander's keep-alive one still serves.
        mine.sendall(f"GET {VERSION} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        assert mine.recv(65536).startswith(b"HTTP/1.1 200")
        # Every connection busy (live views): a newcomer gets the JSON 503.
        with LiveServer(Settings(max_connections=3)) as small:
            views = [RawWS(small.port) for _ in range(3)]
            try:
                with socket.create_connection(("127.0.0.1", small.port), timeout=5) as s:
                    s.sendall(f"GET {VERSION} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
                    refused = json_refusal(read_all(s), 503)
                assert b"retry-after" in refused["head"]
            finally:
                for v in views:
                    v.close()
            eventually(lambda: http_once(small.port, "GET", VERSION)[0] == 200, "served again", 5)
        del mine


def test_headers_have_a_deadline_silent_closed_trickling_408():
    with LiveServer(Settings(header_timeout_s=1.0)) as srv:
        with connect_from("127.0.0.2", srv.port) as silent, connect_from("127.0.0.3", srv.port) as slow:
            start = time.monotonic()
            for part in (b"GET / HT", b"TP/1.1\r\n"):  # a byte now and then: still cut at the deadline
                slow.sendall(part)
                time.sleep(0.3)
            assert read_all(silent) == b""
            json_refusal(read_all(slow), 408)
            assert time.monotonic() - start < 4
        # A keep-alive connection gets the deadline again after each answer.
        with socket.create_connection(("127.0.0.1", srv.port), timeout=5) as s:
            s.sendall(f"GET {VERSION} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
            first = b""
            while not first.endswith(b"}"):  # the whole first answer
                first += s.recv(65536)
            assert first.startswith(b"HTTP/1.1 200")
            s.sendall(b"GET /api/v1/ver")
            json_refusal(read_all(s), 408)


def test_content_length_with_transfer_encoding_is_refused_and_closed(live_server):
    with socket.create_connection(("127.0.0.1", live_server.port), timeout=5) as s:
        s.sendall(b"POST /api/v1/quat/multiply HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n"
                  b"Transfer-Encoding: chunked\r\n\r\n0\r\n\r\n"
                  b"GET /api/v1/version HTTP/1.1\r\nHost: x\r\n\r\n")
        reply = read_all(s)  # ends: the connection is closed, the smuggled request never answered
        assert json_refusal(reply, 400)["detail"][0]["type"] == "bad_request"
        assert reply.count(b"HTTP/1.1") == 1


def test_what_h11_cannot_parse_gets_the_json_400(live_server):
    with socket.create_connection(("127.0.0.1", live_server.port), timeout=5) as s:
        s.sendall(b"NOT HTTP AT ALL\r\n\r\n")
        json_refusal(read_all(s), 400)


def _open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(entry.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]) != "Z"
    except OSError:
        return False


SAMPLE = {"keyframes": [[{"t": [i, 0, 0], "r": [1, 0, 0, 0]}] for i in range(8)], "method": "euler_xyz",
          "t": [1] * 2048}  # heavy: it starts the pool's worker process


def test_far_more_connections_than_descriptors_the_server_serves_logs_little_and_ends_clean(tmp_path):
    log = tmp_path / "server.log"
    with ServeProcess("--work-processes", "1", nofile=256, log=log) as srv, ExitStack() as stack:
        assert http_once(srv.port, "POST", "/api/v1/keyframes/sample", SAMPLE)[0] == 200
        workers = _children(srv.proc.pid)
        assert workers, "the heavy request started no worker process"
        before = log.stat().st_size
        opened = 0
        for source in (f"127.0.0.{i}" for i in range(2, 8)):
            for _ in range(100):  # 600 connections that never speak, against 256 descriptors
                try:
                    stack.enter_context(connect_from(source, srv.port, timeout=2))
                    opened += 1
                except OSError:
                    pass
        assert opened >= 500
        for _ in range(5):
            assert http_once(srv.port, "GET", VERSION, timeout=5)[0] == 200
        assert _open_fds(srv.proc.pid) < 256
        time.sleep(1.1)  # one more line of the warning, at most
        grown = log.stat().st_size - before
        assert grown < 4000, log.read_text()[-2000:]
        assert "Traceback" not in log.read_text()
        # SIGTERM after all that: the server ends, and so do its worker processes.
        srv.proc.terminate()
        srv.proc.wait(timeout=30)
        eventually(lambda: not any(_alive(p) for p in workers), "the worker processes to end", 10)


# ------------------------------------------------------------------ WebSocket frames

def test_a_ping_flood_is_closed_1008_and_a_calm_view_is_served():
    with LiveServer(Settings(ws_max_messages_per_s=100)) as srv:
        calm = RawWS(srv.port)
        flood = RawWS(srv.port, source="127.0.0.2")
        try:
            with pytest.raises(OSError):
                for _ in range(20_000):
                    flood.send(9, b"p" * 125)
                    flood.sock.setblocking(False)
                    try:
                        while flood.sock.recv(65536):  # the close frame, then the end
                            pass
                        raise ConnectionResetError("closed")
                    except BlockingIOError:
                        pass
                    flood.sock.setblocking(True)
            calm.send(1, json.dumps({"type": "reset", "id": 7}).encode())
            assert calm.until(lambda r: r.get("type") == "state" and r.get("input") == 7)[0] == "ok"
        finally:
            calm.close()
            flood.close()


def test_a_client_that_pings_and_never_reads_is_dropped_at_the_queue_bound(monkeypatch):
    # Rates high enough to let the pings through: only the bound on queued pongs stops it.
    from quatlab import netguard

    monkeypatch.setattr(netguard, "CONTROL_FRAMES_PER_S", 10**9)
    settings = Settings(ws_max_messages_per_s=1_000_000, ws_max_bytes_per_s=10**9, ws_max_queued_bytes=64 * 1024)
    with LiveServer(settings) as srv:
        ws = RawWS(srv.port, source="127.0.0.2")
        ws.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sent = 0
        try:
            with pytest.raises(OSError):
                while sent < 400_000:  # 50 MB of pongs if nothing stopped it
                    ws.sock.sendall(b"".join(_ping() for _ in range(100)))
                    sent += 100
        finally:
            ws.close()
        assert sent < 400_000
        eventually(lambda: census(srv).open == 0, "the dropped connection released", 5)


def _ping() -> bytes:
    return bytes([0x89, 0x80 | 125]) + b"\0\0\0\0" + b"p" * 125  # masked with zeros: the payload as is


def test_a_silent_live_view_is_closed_after_its_deadline_a_follower_is_not():
    with LiveServer(Settings(ws_first_message_s=1.0)) as srv:
        silent = RawWS(srv.port)
        start = time.monotonic()
        outcome = silent.until(lambda r: False)
        assert outcome[0] == "close" and outcome[1] == 1008 and "no message" in outcome[2]
        assert time.monotonic() - start < 4
        speaking = RawWS(srv.port)
        speaking.send(1, json.dumps({"type": "reset", "id": 1}).encode())
        assert speaking.until(lambda r: r.get("type") == "state")[0] == "ok"
        time.sleep(1.5)
        speaking.send(1, json.dumps({"type": "reset", "id": 2}).encode())
        assert speaking.until(lambda r: r.get("type") == "state" and r.get("input") == 2)[0] == "ok"
        speaking.close()
        silent.close()
        presenter, presenting = present(srv.ws_url)  # a follower sends nothing: it stays
        follower = Follower(srv.ws_url, presenting["room"])
        time.sleep(1.5)
        presenter.send(type="drag", **DRAG)
        assert follower.frame()[0]["type"] == "state"
        follower.ws.close()
        presenter.ws.close()
