"""Security of the server, through real HTTP, real WebSockets and a real browser.

- every HTTP answer carries the security headers, and the pages load in
  headless Chromium under that Content-Security-Policy without one violation
  (the policy is enforced: an inline script is refused in the same browser);
- static files come only from ``static/``: no path traversal however it is
  spelled, no directory listing;
- a WebSocket from another site's page is refused, from this server's page or a
  configured origin accepted; the per-process connection cap and the
  per-connection message rate close with a reason (1013, 1008);
- CORS is off by default and on for configured origins.
"""

from __future__ import annotations

import json
import re
import socket
import time
from contextlib import ExitStack

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from quatlab.settings import Settings

from .conftest import LiveServer

VIEW = "/api/v1/view"
SECURITY_HEADERS = ("content-security-policy", "x-content-type-options", "referrer-policy", "x-frame-options")


def csp_directives(value: str) -> dict[str, list[str]]:
    out = {}
    for part in value.split(";"):
        words = part.split()
        if words:
            out[words[0]] = words[1:]
    return out


def raw_get(port: int, target: str) -> tuple[int, bytes]:
    """GET ``target`` exactly as written (httpx would normalise ``..`` away)."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return status, data.partition(b"\r\n\r\n")[2]


def recv_json(ws, timeout=5.0) -> dict:
    """The next text message (binary frames skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        msg = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(msg, str):
            return json.loads(msg)


# ------------------------------------------------------------------ headers

@pytest.mark.parametrize("method, path, body", [
    ("GET", "/", None),
    ("GET", "/lessons/", None),
    ("GET", "/favicon.ico", None),
    ("GET", "/api/v1/version", None),
    ("POST", "/api/v1/quat/multiply", {"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}),
    ("POST", "/api/v1/quat/multiply", {"a": [1, 0, 0], "b": "x"}),  # 422
    ("GET", "/no/such/page.html", None),  # 404
    ("GET", "/api/v1/no-such-route", None),  # the API's 404
])
def test_every_answer_has_the_security_headers(live_server, method, path, body):
    r = httpx.request(method, live_server.url + path, json=body, timeout=10)
    assert r.status_code < 500
    for name in SECURITY_HEADERS:
        assert name in r.headers, f"{name} missing on {method} {path} ({r.status_code})"
    assert r.headers["x-content-type-options"] == "nosniff"


def test_a_too_large_body_413_has_the_headers_too(live_server):
    big = b"[" + b"0," * (Settings().max_body_bytes // 2 + 10) + b"0]"
    r = httpx.post(live_server.url + "/api/v1/quat/multiply", content=big,
                   headers={"content-type": "application/json"}, timeout=20)
    assert r.status_code == 413
    assert r.headers["x-content-type-options"] == "nosniff"
    assert "content-security-policy" in r.headers


def test_the_csp_allows_no_inline_script_and_only_this_server(live_server):
    r = httpx.get(live_server.url + "/", timeout=10)
    d = csp_directives(r.headers["content-security-policy"])
    assert d["script-src"] == ["'self'"]  # no 'unsafe-inline', no 'unsafe-eval', no CDN
    assert d["default-src"] == ["'self'"]
    assert d["object-src"] == ["'none'"]
    assert "'unsafe-inline'" in d["style-src"]  # KaTeX's style="" attributes
    host = f"127.0.0.1:{live_server.port}"
    assert set(d["connect-src"]) == {"'self'", f"ws://{host}", f"wss://{host}"}
    assert d["frame-ancestors"] == ["'self'"]
    assert r.headers["x-frame-options"] == "SAMEORIGIN"


def test_an_lms_may_be_allowed_to_frame_the_pages():
    from starlette.testclient import TestClient

    from quatlab.app import create_app

    with TestClient(create_app(Settings(frame_ancestors="'self' https://lms.example.edu"))) as c:
        r = c.get("/lessons/")
    assert csp_directives(r.headers["content-security-policy"])["frame-ancestors"] == [
        "'self'", "https://lms.example.edu"]
    assert "x-frame-options" not in r.headers  # it could only say SAMEORIGIN, which would forbid the LMS


def raw_request(port: int, target: str, host: bytes) -> tuple[int, str, bytes]:
    """GET ``target`` with the Host header ``host`` as given: (status, head in lower case, body)."""
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(b"GET " + target.encode() + b" HTTP/1.1\r\nHost: " + host + b"\r\nConnection: close\r\n\r\n")
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split(b" ", 2)[1]), head.decode("latin-1").lower(), body


@pytest.mark.parametrize("host", [b"evil; script-src *", b"a" * 3000, b"b" * 60_000])
@pytest.mark.parametrize("target", ["/", "/api/v1/view/rooms/AAAAAAAAAAAAAAAAAAAAAA/qr.svg"])
def test_a_hostile_host_header_is_refused_400_and_never_copied(live_server, host, target):
    status, head, body = raw_request(live_server.port, target, host)
    assert status == 400, (status, body[:200])
    assert json.loads(body)["detail"][0]["type"] == "bad_host"
    csp = re.search(r"content-security-policy: (.*)", head).group(1)
    assert "script-src 'self'" in csp and len(head) < 2000
    assert host.decode()[:20] not in head


def test_redirects_are_relative_whatever_the_host(live_server):
    status, head, _ = raw_request(live_server.port, "/lessons", b"evil.example")
    assert status in (301, 302, 307, 308)
    assert re.search(r"^location: /lessons/\r?$", head, re.M), head


def test_allowed_hosts_answers_only_those_names():
    with LiveServer(Settings(allowed_hosts="lecture.example.edu")) as srv:
        assert raw_request(srv.port, "/api/v1/version", b"lecture.example.edu:8000")[0] == 200
        status, _, body = raw_request(srv.port, "/api/v1/version", b"evil.example")
        assert status == 400 and "not served here" in json.loads(body)["detail"][0]["msg"]
        with pytest.raises(InvalidStatus) as e:  # the WebSocket handshake too
            connect(srv.ws_url + VIEW, open_timeout=5, additional_headers={"Host": "evil.example"})
        assert e.value.response.status_code == 400


# ------------------------------------------------------------------ the pages in Chromium

def _page_urls() -> list[str]:
    """``/``, ``/lessons/`` and every lesson page that exists in static/lessons."""
    from quatlab.assets import STATIC_DIR

    lessons = sorted(p.name for p in (STATIC_DIR / "lessons").glob("*.html") if p.name != "index.html")
    return ["/", "/lessons/"] + [f"/lessons/{name}" for name in lessons]


RECORD_VIOLATIONS = """
window.__csp = [];
document.addEventListener('securitypolicyviolation',
  e => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI));
"""


@pytest.mark.parametrize("path", _page_urls())
def test_the_pages_satisfy_the_csp_in_chromium(live_server, page, path):
    """No CSP violation (a console error, which the ``page`` fixture fails on, and an event)."""
    page.add_init_script(RECORD_VIOLATIONS)
    frames = []  # what the live view's WebSocket received: proof that connect-src let it through
    page.on("websocket", lambda ws: ws.on("framereceived", lambda payload: frames.append(payload)))
    response = page.goto(live_server.url + path, wait_until="load")
    assert response.status == 200
    assert "script-src 'self'" in response.headers["content-security-policy"]
    page.wait_for_load_state("networkidle")
    page.wait_for_timeout(300)  # late work: KaTeX fonts, the live view's first frame
    if path == "/":
        deadline = time.monotonic() + 10
        while not any(isinstance(f, bytes) for f in frames):  # an image frame came through
            assert time.monotonic() < deadline, "the live view received no frame"
            page.wait_for_timeout(50)
    assert page.evaluate("window.__csp") == []


def test_the_csp_is_enforced_an_inline_script_is_refused(live_server, browser):
    """The control of the test above: the same browser does refuse what the policy forbids."""
    context = browser.new_context()
    try:
        pg = context.new_page()
        pg.add_init_script(RECORD_VIOLATIONS)
        pg.goto(live_server.url + "/lessons/", wait_until="load")
        ran = pg.evaluate("""() => new Promise(done => {
            window.__ran = false;
            const s = document.createElement('script');
            s.textContent = 'window.__ran = true';
            document.head.appendChild(s);
            setTimeout(() => done(window.__ran), 200);
        })""")
        assert ran is False
        assert any(v.startswith("script-src") for v in pg.evaluate("window.__csp"))
    finally:
        context.close()


# ------------------------------------------------------------------ static files

SECRET_FILES = {"server/app.py": b"create_app", "pyproject.toml": b"[project]"}


@pytest.mark.parametrize("target", [
    "/../server/app.py",
    "/lessons/../../server/app.py",
    "/%2e%2e/server/app.py",
    "/%2E%2E/pyproject.toml",
    "/lessons/%2e%2e/%2e%2e/pyproject.toml",
    "/..%2fserver%2fapp.py",
    "/%2e%2e%2f%2e%2e%2fpyproject.toml",
    "/lessons/..%5c..%5cpyproject.toml",
    "/%252e%252e/pyproject.toml",
    "//work/main/pyproject.toml",
    "/static/../pyproject.toml",
])
def test_no_path_traversal_out_of_static(live_server, target):
    status, body = raw_get(live_server.port, target)
    assert status in (400, 404), (target, status)
    for marker in SECRET_FILES.values():
        assert marker not in body


@pytest.mark.parametrize("directory", ["/js/", "/js/view/", "/vendor/", "/vendor/katex/fonts/", "/lessons/js/"])
def test_no_directory_listing(live_server, directory):
    from quatlab.assets import STATIC_DIR

    assert (STATIC_DIR / directory.strip("/")).is_dir()  # the folder exists: a listing could be made
    status, body = raw_get(live_server.port, directory)
    assert status == 404
    assert b".js" not in body and b".woff" not in body


def test_a_directory_with_an_index_serves_it(live_server):
    status, body = raw_get(live_server.port, "/lessons/")
    assert status == 200 and b"<html" in body.lower()


# ------------------------------------------------------------------ WebSocket Origin

@pytest.mark.parametrize("origin", ["https://evil.example", "http://127.0.0.1:1", "null", "http://localhost.evil.example"])
def test_a_websocket_from_another_sites_page_is_refused(live_server, origin):
    with pytest.raises(InvalidStatus) as e:
        with connect(live_server.ws_url + VIEW, origin=origin, open_timeout=5):
            pass
    assert e.value.response.status_code == 403
    reason = json.loads(e.value.response.body)["detail"][0]
    assert reason["type"] == "origin_not_allowed" and "allowed_origins" in reason["msg"]


@pytest.mark.parametrize("origin", [None, "self"])
def test_a_websocket_from_this_server_or_a_script_is_accepted(live_server, origin):
    origin = f"http://127.0.0.1:{live_server.port}" if origin == "self" else None
    with connect(live_server.ws_url + VIEW, origin=origin, open_timeout=5) as ws:
        assert recv_json(ws)["type"] == "hello"


def test_configured_origins_are_accepted_and_others_still_refused():
    with LiveServer(Settings(allowed_origins="https://lms.example.edu, https://grader.example.edu")) as srv:
        with connect(srv.ws_url + VIEW, origin="https://lms.example.edu", open_timeout=5) as ws:
            assert recv_json(ws)["type"] == "hello"
        with pytest.raises(InvalidStatus):
            with connect(srv.ws_url + VIEW, origin="https://evil.example", open_timeout=5):
                pass
    with LiveServer(Settings(allowed_origins="*")) as srv:
        with connect(srv.ws_url + VIEW, origin="https://anywhere.example", open_timeout=5) as ws:
            assert recv_json(ws)["type"] == "hello"


# ------------------------------------------------------------------ connection and rate caps

def test_the_connection_cap_closes_1013_with_a_reason_and_frees_its_slot():
    with LiveServer(Settings(max_view_clients=2)) as srv:
        with ExitStack() as stack:
            first = stack.enter_context(connect(srv.ws_url + VIEW, open_timeout=5))
            second = stack.enter_context(connect(srv.ws_url + VIEW, open_timeout=5))
            for ws in (first, second):
                assert recv_json(ws)["type"] == "hello"
            with connect(srv.ws_url + VIEW, open_timeout=5) as third:
                with pytest.raises(ConnectionClosed) as e:
                    recv_json(third)
                assert e.value.rcvd.code == 1013
                assert "server full" in e.value.rcvd.reason and "try again" in e.value.rcvd.reason
            first.close()
            deadline = time.monotonic() + 5
            while True:  # the freed slot is given to the next viewer
                with connect(srv.ws_url + VIEW, open_timeout=5) as again:
                    try:
                        assert recv_json(again)["type"] == "hello"
                        break
                    except ConnectionClosed:
                        assert time.monotonic() < deadline, "the closed connection's slot was never freed"
                        time.sleep(0.05)
            assert recv_json(second, timeout=5)["type"] in ("state", "hello")  # still served


def test_a_client_over_the_message_rate_is_closed_1008_with_a_reason():
    with LiveServer(Settings(ws_max_messages_per_s=20)) as srv:
        with connect(srv.ws_url + VIEW, open_timeout=5) as calm, \
                connect(srv.ws_url + VIEW, open_timeout=5) as flood:
            assert recv_json(calm)["type"] == "hello" and recv_json(flood)["type"] == "hello"
            for i in range(10):  # within the rate
                calm.send(json.dumps({"type": "key", "key": "o", "id": i}))
            with pytest.raises(ConnectionClosed) as e:
                for i in range(200):
                    flood.send(json.dumps({"type": "drag", "button": "left", "from": [1, 1], "to": [2, 2]}))
                while True:
                    flood.recv(timeout=5)
            assert e.value.rcvd.code == 1008
            assert "messages per second" in e.value.rcvd.reason
            seen = set()
            deadline = time.monotonic() + 5
            while 9 not in seen:  # the calm client got every answer
                reply = recv_json(calm, timeout=max(0.01, deadline - time.monotonic()))
                if reply["type"] == "state":
                    seen.add(reply["input"])


def test_a_client_over_the_byte_rate_is_closed_1008_with_a_reason():
    with LiveServer(Settings(ws_max_bytes_per_s=20_000, ws_max_message_bytes=8_000)) as srv:
        with connect(srv.ws_url + VIEW, open_timeout=5) as ws:
            assert recv_json(ws)["type"] == "hello"
            padding = " " * 7_000  # valid JSON, a few messages a second: only the volume is too much
            with pytest.raises(ConnectionClosed) as e:
                for i in range(20):
                    ws.send('{"type": "still"' + padding + "}")
                while True:
                    ws.recv(timeout=5)
            assert e.value.rcvd.code == 1008 and "bytes per second" in e.value.rcvd.reason


# Connections beyond max_connections (idle ones make room, busy ones 503): tests/test_netguard.py


# ------------------------------------------------------------------ CORS

def test_cors_is_off_by_default(live_server):
    r = httpx.post(live_server.url + "/api/v1/quat/multiply", json={"a": [1, 0, 0, 0], "b": [1, 0, 0, 0]},
                   headers={"origin": "https://grader.example.edu"}, timeout=10)
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    pre = httpx.options(live_server.url + "/api/v1/quat/multiply", timeout=10, headers={
        "origin": "https://grader.example.edu", "access-control-request-method": "POST"})
    assert "access-control-allow-origin" not in pre.headers


def test_cors_on_for_configured_origins_preflight_and_errors_too():
    with LiveServer(Settings(cors_origins="https://grader.example.edu", max_body_bytes=1000)) as srv:
        url = srv.url + "/api/v1/quat/multiply"
        pre = httpx.options(url, timeout=10, headers={
            "origin": "https://grader.example.edu", "access-control-request-method": "POST",
            "access-control-request-headers": "content-type"})
        assert pre.status_code == 200
        assert pre.headers["access-control-allow-origin"] == "https://grader.example.edu"
        assert "POST" in pre.headers["access-control-allow-methods"]
        for body, status in (({"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}, 200), ({"a": [1]}, 422),
                             ({"a": [0] * 600, "b": [1]}, 413)):
            r = httpx.post(url, json=body, headers={"origin": "https://grader.example.edu"}, timeout=10)
            assert r.status_code == status
            # a browser autograder can read the 422/413 body too, not only the 200
            assert r.headers["access-control-allow-origin"] == "https://grader.example.edu"
        other = httpx.post(url, json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]},
                           headers={"origin": "https://evil.example"}, timeout=10)
        assert "access-control-allow-origin" not in other.headers


# ------------------------------------------------------------------ settings

def test_settings_come_from_flags_then_environment_then_defaults():
    from quatlab.cli import build_parser
    from quatlab.settings import env_name, from_args, to_env

    args = build_parser().parse_args(["serve", "--workers", "3", "--max-view-clients", "9"])
    env = {env_name("max_view_clients"): "5", env_name("render_queue"): "7"}
    s = from_args(args, env)
    assert (args.workers, s.max_view_clients, s.render_queue) == (3, 9, 7)
    assert s.max_body_bytes == Settings().max_body_bytes
    assert Settings.from_env(to_env(s)) == s  # what --workers hands each worker process
    with pytest.raises(ValueError, match="QUATLAB_RENDER_QUEUE"):
        Settings.from_env({"QUATLAB_RENDER_QUEUE": "many"})
    with pytest.raises(ValueError, match="max_view_clients"):
        Settings(max_view_clients=0)


def test_serve_help_lists_every_setting(capsys):
    from dataclasses import fields

    from quatlab.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--help"])
    text = capsys.readouterr().out
    for f in fields(Settings):
        assert "--" + f.name.replace("_", "-") in text
        assert "QUATLAB_" + f.name.upper() in text
    assert "--workers" in text


def test_cross_origin_opener_policy_only_where_a_browser_honours_it(live_server):
    """On a lecture's plain-http LAN address Chromium ignores COOP and logs an error on every
    page; on localhost (and https) it is honoured, so it is sent there only."""
    local = httpx.get(live_server.url + "/")
    lan = httpx.get(live_server.url + "/", headers={"host": "198.18.0.10:8000"})
    assert local.headers["cross-origin-opener-policy"] == "same-origin"
    assert "cross-origin-opener-policy" not in lan.headers
    assert lan.headers["x-content-type-options"] == "nosniff"  # the others stay
