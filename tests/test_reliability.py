"""Reliability through real sockets: hostile messages, vanishing clients, faults, shutdown.

The long versions (a classroom's load for a minute, 20,000 frames, faults
under load, 1 vs 2 workers) are in ``bench/reliability.py``; these are the
quick checks that every run of the suite makes:

- hypothesis-generated WebSocket messages (JSON of any shape, any text,
  binary, huge, invalid UTF-8) never crash the server: each gets an error
  reply or a close that says why, and another client keeps being served;
- clients that vanish mid-frame, send half a message or stop reading are
  cleaned up: the connection counts and the render queue come back to zero;
- the render thread killed or the GL context broken while clients use it:
  what was in flight gets a 503 (or a ``render_error``), never a hang, and
  the next request is served by a new thread / a new context;
- graceful shutdown of ``quatlab serve``: a request in flight finishes, a
  live view is closed with 1012 (service restart).
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import time
from contextlib import ExitStack
from pathlib import Path

import httpx
import pytest
from hypothesis import HealthCheck, given, settings as hyp_settings, strategies as st
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from bench._common import RawWS, ServeProcess, http_once, ws_frame
from quat_core import scene
from quatlab.settings import Settings

from .conftest import LiveServer, eventually, need

VIEW = "/api/v1/view"
LIMIT = 4096  # ws_max_message_bytes of the fuzzed server: "huge" is cheap to make
KNOWN_TYPES = ("viewport", "down", "drag", "up", "key", "reset", "state", "still")


# ------------------------------------------------------------------ the raw WebSocket client

def probe_answer(ws: RawWS, probe_id: int):
    """What the server made of our message, up to the probe's reply: ('close', code, reason), or
    ('ok', [error types]) once the state reply to the probe (a ``reset`` with ``id=probe_id``) came."""
    return ws.until(lambda reply: reply.get("type") == "state" and reply.get("input") == probe_id)


def reset_probe(ident: int) -> bytes:
    return json.dumps({"type": "reset", "id": ident}).encode()


def find_guard(app):
    from quatlab.security import WebSocketGuard

    node = app.middleware_stack
    while node is not None and not isinstance(node, WebSocketGuard):
        node = getattr(node, "app", None)
    assert node is not None, "the WebSocket guard is not installed"
    return node


# ------------------------------------------------------------------ fuzzing the live view

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=5),
    max_leaves=20)


def _dumps(value) -> bytes:
    return json.dumps(value, allow_nan=True).encode()


#: Messages that are certainly wrong, each with the answer the server must give.
bad_messages = st.one_of(
    # any JSON value that is not an object
    st.builds(lambda v: ("text", _dumps(v)), json_values.filter(lambda v: not isinstance(v, dict))),
    # an object whose type is not one of the protocol's
    st.builds(lambda d, t: ("text", _dumps({**d, "type": t})),
              st.dictionaries(st.text(max_size=10), json_values, max_size=4),
              json_values.filter(lambda t: t not in KNOWN_TYPES)),
    # a known type with a field no message has (random values everywhere)
    st.builds(lambda d, t, extra, v: ("text", _dumps({**d, "type": t, "x_" + extra: v})),
              st.dictionaries(st.sampled_from(["button", "from", "to", "at", "key", "state", "width", "height",
                                               "dpr", "id"]), json_values, max_size=4),
              st.sampled_from(KNOWN_TYPES), st.text(max_size=8), json_values),
    # text that is not JSON at all
    st.builds(lambda t: ("text", ("{" + t).encode()), st.text(max_size=60)),
    # binary messages
    st.builds(lambda b: ("binary", b), st.binary(min_size=0, max_size=300)),
    # invalid UTF-8 in a text frame
    st.builds(lambda b: ("text", b"\xff" + b), st.binary(max_size=40)),
    # larger than the limit
    st.builds(lambda n: ("text", b'{"type": "key", "key": "' + b"v" * n + b'"}'), st.integers(LIMIT, 3 * LIMIT)),
    st.builds(lambda n: ("binary", b"\x00" * n), st.integers(LIMIT + 1, 2 * LIMIT)),
)


class _Connection:
    """A raw client that reconnects after the server closes it."""

    def __init__(self, port):
        self.port, self.ws, self.probe = port, None, 0

    def get(self) -> RawWS:
        if self.ws is None:
            self.ws = RawWS(self.port)
        return self.ws

    def drop(self):
        if self.ws is not None:
            self.ws.close()
        self.ws = None


@pytest.fixture(scope="module")
def fuzz():
    """A server with a small message limit, the fuzzing client and a bystander viewer."""
    # The bystander only answers probes now and then: no first-message deadline for it.
    with LiveServer(Settings(ws_max_message_bytes=LIMIT, ws_max_messages_per_s=100_000, ws_max_bytes_per_s=10**9,
                             ws_first_message_s=3600)) as srv:
        with connect(srv.ws_url + VIEW, open_timeout=5) as bystander:
            bystander.recv(timeout=5)  # hello
            conn = _Connection(srv.port)
            srv.conn, srv.bystander = conn, bystander
            yield srv
            conn.drop()
            # After the fuzzing nothing is left behind: every closed connection was let go.
            app = srv.server.config.app
            guard = find_guard(app)
            eventually(lambda: guard.active <= 1, what="the fuzzed connections to be let go")
            assert len(app.state.renderer.queue) == 0


@hyp_settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                       HealthCheck.too_slow])
@given(message=bad_messages)
def test_fuzzed_messages_get_an_error_or_a_clear_close_and_others_are_served(fuzz, message):
    conn = fuzz.conn
    kind, payload = message
    utf8_ok = True
    if kind == "text":
        try:
            payload.decode("utf-8")
        except UnicodeDecodeError:
            utf8_ok = False
    closes = len(payload) > LIMIT or not utf8_ok  # the server must close: send nothing after it
    ws = conn.get()
    conn.probe += 1
    try:
        ws.send(1 if kind == "text" else 2, payload)
        if not closes:
            ws.send(1, reset_probe(conn.probe))
        answer = probe_answer(ws, conn.probe)
    except (ConnectionError, OSError) as e:  # a reset without a close frame
        answer = ("dropped", str(e))
    if answer[0] != "ok":
        conn.drop()
    if len(payload) > LIMIT:
        assert answer[:2] == ("close", 1009) and str(LIMIT) in answer[2], answer
    elif not utf8_ok:
        # uvicorn refuses invalid UTF-8 itself, in its protocol layer: close 1007 (RFC 6455 8.1)
        assert answer[:2] == ("close", 1007), answer
    else:
        assert answer[0] == "ok" and len(answer[1]) == 1, answer  # exactly one error reply
    # another viewer is served all along
    bystander = fuzz.bystander
    bystander.send(json.dumps({"type": "reset", "id": conn.probe}))
    deadline = time.monotonic() + 5
    while True:
        reply = bystander.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(reply, str) and json.loads(reply).get("input") == conn.probe:
            break


# ------------------------------------------------------------------ clients that misbehave

def _drag(i=0) -> bytes:
    return json.dumps({"type": "drag", "button": "left", "from": [100, 100], "to": [120 + i, 110]}).encode()


def test_clients_that_vanish_mid_frame_half_way_or_stop_reading_are_cleaned_up(caplog):
    caplog.set_level(logging.INFO)
    with LiveServer() as srv:
        app = srv.server.config.app
        with connect(srv.ws_url + VIEW, open_timeout=5) as bystander:
            bystander.recv(timeout=5)
            guard = find_guard(app)
            assert guard.active == 1
            for i in range(30):  # a drag, then gone before (or while) its frame comes
                ws = RawWS(srv.port)
                ws.send(1, _drag(i))
                if i % 3:
                    time.sleep(0.005)
                ws.abort()  # RST: no close frame
            for _ in range(10):  # half a message, then gone
                ws = RawWS(srv.port)
                whole = ws_frame(1, b'{"type": "key", "key": "v"}' + b" " * 500)
                ws.send_raw(whole[: len(whole) // 2])
                ws.close()
            stuck = [RawWS(srv.port) for _ in range(3)]  # drag, never read
            for k in range(120):
                for ws in stuck:
                    ws.send(1, _drag(k % 40))
                time.sleep(0.004)
            # The vanished ones let go (a little later under load), the stuck ones still held.
            eventually(lambda: guard.active == 4, what="the vanished clients to be let go, the stuck ones kept")
            for ws in stuck:
                ws.close()
            eventually(lambda: guard.active == 1, what="the vanished clients' connections to be let go")
            eventually(lambda: len(app.state.renderer.queue) == 0, what="the render queue to empty")
            bystander.send(json.dumps({"type": "key", "key": "o", "id": 7}))  # still served
            deadline = time.monotonic() + 5
            while True:
                reply = bystander.recv(timeout=max(0.01, deadline - time.monotonic()))
                if isinstance(reply, str) and json.loads(reply).get("input") == 7:
                    break
        eventually(lambda: guard.active == 0, what="the last connection to be let go")
    # Each client that went away is at most one line of the log: no traceback, and no
    # "Task exception was never retrieved" from a task that died with its connection.
    problems = [r.getMessage() for r in caplog.records if r.exc_info or "never retrieved" in r.getMessage()]
    assert not problems, problems[:3]
    lines = [r for r in caplog.records if r.name.startswith("quatlab.view")]
    assert len(lines) <= 30 + 10 + 3 + 1, [r.getMessage() for r in lines][:50]


def test_a_client_that_stops_reading_is_dropped_by_the_ping_timeout():
    """It drags and never reads (nor answers pings): the server's sends back up, then it is let go."""
    with LiveServer(Settings(ws_ping_interval_s=0.5)) as srv:
        app = srv.server.config.app
        with connect(srv.ws_url + VIEW, open_timeout=5) as bystander:  # answers pings: stays
            bystander.recv(timeout=5)
            stuck = RawWS(srv.port)
            stuck.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            guard = find_guard(app)
            assert guard.active == 2
            t0 = time.monotonic()
            try:
                for k in range(600):  # ~3 s of drags at 200 Hz, none of the frames read
                    stuck.send(1, _drag(k % 40))
                    time.sleep(0.005)
                    if guard.active == 1:
                        break
            except OSError:  # the server dropped us while we were still sending
                pass
            eventually(lambda: guard.active == 1, timeout=5, what="the stuck client to be dropped")
            assert time.monotonic() - t0 < 6
            eventually(lambda: len(app.state.renderer.queue) == 0, what="the render queue to empty")
            stuck.close()
            bystander.send(json.dumps({"type": "key", "key": "o", "id": 9}))
            deadline = time.monotonic() + 5
            while True:
                reply = bystander.recv(timeout=max(0.01, deadline - time.monotonic()))
                if isinstance(reply, str) and json.loads(reply).get("input") == 9:
                    break


# ------------------------------------------------------------------ faults of the renderer

def _render_body(side=64):
    return {"state": scene.state_to_dict(scene.default_state()), "width": side, "height": side, "format": "jpeg"}


def _renderer_or_skip(app):
    renderer = app.state.renderer
    need("egl")
    assert renderer.available, f"EGL is installed, yet rendering is unavailable: {renderer.reason}"
    return renderer


def test_a_killed_render_thread_answers_503_at_once_and_the_next_request_gets_a_new_one():
    class Killed(BaseException):
        """Nothing in the render thread catches this: the thread ends."""

    with LiveServer() as srv:
        renderer = _renderer_or_skip(srv.server.config.app)
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            assert c.post("/api/v1/render", json=_render_body()).status_code == 200
            first = renderer._thread
            original = renderer._take_buffer

            def kill(*args, **kwargs):
                renderer._take_buffer = original
                raise Killed("killed by the test")

            renderer._take_buffer = kill
            t0 = time.monotonic()
            dead = c.post("/api/v1/render", json=_render_body())
            assert dead.status_code == 503 and time.monotonic() - t0 < 5
            assert dead.json()["detail"]
            first.join(5)
            assert not first.is_alive()
            assert c.post("/api/v1/render", json=_render_body()).status_code == 200
            assert renderer._thread is not first and renderer._thread.is_alive()
            assert c.post("/api/v1/quat/multiply", json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}).status_code == 200


def test_a_broken_gl_context_fails_what_is_in_flight_and_the_view_goes_on():
    """The context is really released (on its own thread) under a live view and a /render client."""
    from quatlab.render import gl

    with LiveServer() as srv:
        _renderer_or_skip(srv.server.config.app)
        real = gl.GLRenderer.render
        opened = {"n": 0}
        real_init = gl.GLRenderer.__init__

        def counting_init(self, *a, **k):
            opened["n"] += 1
            real_init(self, *a, **k)

        def broken(self, *a, **k):
            gl.GLRenderer.render = real
            self.ctx.release()
            return real(self, *a, **k)

        gl.GLRenderer.__init__ = counting_init
        try:
            with connect(srv.ws_url + VIEW, open_timeout=5) as ws, httpx.Client(base_url=srv.url, timeout=30) as c:
                ws.recv(timeout=5)
                # The view's first still (drawn unasked after FIRST_STILL_DELAY_S) comes first:
                # under load it could otherwise be the render that meets the broken context.
                while not isinstance(ws.recv(timeout=30), bytes):
                    pass
                assert c.post("/api/v1/render", json=_render_body()).status_code == 200
                gl.GLRenderer.render = broken
                t0 = time.monotonic()
                statuses = [c.post("/api/v1/render", json=_render_body()).status_code for _ in range(3)]
                assert time.monotonic() - t0 < 10
                assert statuses[0] == 503 and statuses[1:] == [200, 200], statuses
                assert opened["n"] >= 1  # a fresh context was made
                ws.send(json.dumps({"type": "key", "key": "o", "id": 5}))
                deadline = time.monotonic() + 10
                while True:  # the view gets a frame of the new state from the new context
                    reply = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
                    if isinstance(reply, str):
                        reply = json.loads(reply)
                        if reply.get("input") == 5 and reply.get("image"):
                            assert isinstance(ws.recv(timeout=5), bytes)
                            break
        finally:
            gl.GLRenderer.render = real
            gl.GLRenderer.__init__ = real_init


def test_without_egl_the_view_says_so_and_the_math_api_works(monkeypatch):
    from quatlab.render.service import RenderService

    def no_egl(self):
        raise OSError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(RenderService, "_open", no_egl)
    with LiveServer() as srv:
        with connect(srv.ws_url + VIEW, open_timeout=5) as ws:
            ws.recv(timeout=5)
            ws.send(json.dumps({"type": "key", "key": "o", "id": 3}))
            deadline = time.monotonic() + 10
            while True:
                reply = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
                if isinstance(reply, str) and json.loads(reply).get("input") == 3:
                    reply = json.loads(reply)
                    break
            assert reply["image"] is None and reply["render_error"]["type"] == "render_unavailable"
            assert "EGL" in reply["render_error"]["msg"]
        r = httpx.post(srv.url + "/api/v1/quat/multiply", json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]})
        assert r.status_code == 200 and r.json()["result"] == [0, 1, 0, 0]


# ------------------------------------------------------------------ scale-out

def test_serve_flags_reach_every_worker_process():
    """--workers 2 --max-view-clients 1: three viewers cannot all fit, whichever workers they reach."""
    with ServeProcess("--workers", "2", "--max-view-clients", "1") as server:
        port = server.port
        with ExitStack() as stack:
            outcomes = []
            for _ in range(3):
                ws = stack.enter_context(connect(f"ws://127.0.0.1:{port}{VIEW}", open_timeout=10))
                try:
                    outcomes.append(json.loads(ws.recv(timeout=10))["type"])
                except ConnectionClosed as e:
                    outcomes.append((e.rcvd.code, e.rcvd.reason))
            full = [o for o in outcomes if o != "hello"]
            assert full, outcomes  # 2 workers x 1 viewer each: the third is turned away
            assert all(code == 1013 and "1 live views" in reason for code, reason in full), outcomes
            assert outcomes.count("hello") >= 1


# ------------------------------------------------------------------ graceful shutdown

def test_graceful_shutdown_finishes_requests_in_flight_and_closes_views_1012():
    with ServeProcess() as server, connect(f"ws://127.0.0.1:{server.port}{VIEW}", open_timeout=5) as ws:
        port, proc = server.port, server.proc
        ws.recv(timeout=5)
        # a request that takes a while (a batch: the worker process starts for it), sent, then
        # SIGTERM before its answer; small enough to finish within the shutdown timeout on a busy machine
        body = json.dumps({"ops": [{"op": "quat.multiply", "args": {"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}}] * 2_000}).encode()
        req = socket.create_connection(("127.0.0.1", port), timeout=30)
        req.sendall(f"POST /api/v1/batch HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                    f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n".encode() + body)
        time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        reply = b""
        while chunk := req.recv(65536):
            reply += chunk
        req.close()
        assert reply.startswith(b"HTTP/1.1 "), reply[:100]
        status = int(reply[9:12])
        assert status == 200, reply[:300]  # the answer came, complete
        with pytest.raises(ConnectionClosed) as e:
            while True:
                ws.recv(timeout=10)
        assert e.value.rcvd is not None and e.value.rcvd.code == 1012  # service restart: reconnect
        # uvicorn re-raises the SIGTERM it handled once it is done: "ended by SIGTERM", not killed
        assert proc.wait(timeout=20) in (0, -signal.SIGTERM)


# ------------------------------------------------------------------ the front end's timeouts

def test_behind_the_documented_nginx_slow_headers_are_cut_and_the_api_answers():
    """uvicorn has no header timeout: deploy/nginx.conf's client_header_timeout is the guard (real nginx)."""
    from deploy.check_nginx import nginx_in_front, slow_headers_are_cut

    need("nginx")
    with ServeProcess() as server, nginx_in_front([server.port], timeouts_s=1) as (port, _):
        assert slow_headers_are_cut(port, 1)
        status, body = http_once(port, "POST", "/api/v1/quat/norm", {"q": [3, 4, 0, 0]})
        assert status == 200 and json.loads(body) == {"result": 5.0}


# ------------------------------------------------------------------ memory given back

def _rss_mib(pid: int) -> float:
    return int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_two_animated_renders_at_once_give_their_memory_back():
    from concurrent.futures import ThreadPoolExecutor

    from quatlab.api.keyframes import RenderBody

    example = RenderBody.model_config["json_schema_extra"]["examples"][0]
    body = {**example, "keyframes": example["keyframes"] * 2, "ms_between": 1000, "fps": 40,
            "width": 240, "height": 240, "format": "gif"}  # 240 frames of 240x240 each
    with ServeProcess() as srv:
        assert http_once(srv.port, "POST", "/api/v1/keyframes/render", example, timeout=120)[0] == 200
        warm = _rss_mib(srv.proc.pid)
        peak = warm
        with ThreadPoolExecutor(2) as pool:
            replies = [pool.submit(http_once, srv.port, "POST", "/api/v1/keyframes/render", body, 300)
                       for _ in range(2)]
            while not all(r.done() for r in replies):
                peak = max(peak, _rss_mib(srv.proc.pid))
                time.sleep(0.1)
        assert [r.result()[0] for r in replies] == [200, 200]
        after = _rss_mib(srv.proc.pid)
        assert peak - warm > 60, (warm, peak)  # they did hold their frames
        assert after - warm < 0.25 * (peak - warm), (warm, peak, after)
