"""Every way a request can be wrong, provoked once: 422 (schema and domain), 404, 413 -- never a 500."""

from __future__ import annotations

import json
import re
import time

import pytest
from fastapi.testclient import TestClient

from quatlab.api._ops import ROUTES
from quatlab.app import create_app
from quatlab.settings import Settings

V1 = "/api/v1"


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings()), raise_server_exceptions=False) as c:
        yield c


def detail(r, status=422):
    assert r.status_code == status, r.text
    body = r.json()
    assert isinstance(body["detail"], list) and body["detail"]
    for entry in body["detail"]:
        assert set(entry) >= {"loc", "msg", "type"} and entry["msg"]
    return body["detail"]


def raw(api, path, text):
    return api.post(V1 + path, content=text.encode(), headers={"content-type": "application/json"})


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_non_finite_numbers_are_422_not_500(api, literal):
    # Python's json accepts NaN/Infinity (and 1e400 parses to inf): stock FastAPI echoes them and crashes.
    d = detail(raw(api, "/quat/multiply", f'{{"a": [{literal}, 0, 0, 0], "b": [1, 0, 0, 0]}}'))
    assert d[0]["type"] == "finite_number" and d[0]["loc"] == ["body", "a", 0]
    assert d[0].get("input") in ("NaN", "Infinity", "-Infinity", None)


@pytest.mark.parametrize("body, type_, loc", [
    ({"a": [1, 0, 0], "b": [1, 0, 0, 0]}, "too_short", ["body", "a"]),
    ({"a": [1, 0, 0, 0, 0], "b": [1, 0, 0, 0]}, "too_long", ["body", "a"]),
    ({"a": [1, "0", 0, 0], "b": [1, 0, 0, 0]}, "float_type", ["body", "a", 1]),
    ({"a": [1, True, 0, 0], "b": [1, 0, 0, 0]}, "float_type", ["body", "a", 1]),
    ({"a": [1, 0, 0, 0]}, "missing", ["body", "b"]),
    ({"a": "1,0,0,0", "b": [1, 0, 0, 0]}, "list_type", ["body", "a"]),
])
def test_schema_errors(api, body, type_, loc):
    d = detail(api.post(V1 + "/quat/multiply", json=body))
    assert d[0]["type"] == type_ and d[0]["loc"] == loc


def test_unknown_enum_value(api):
    d = detail(api.post(V1 + "/quat/make_rotation", json={"axis": "w", "angle_deg": 10}))
    assert d[0]["type"] == "literal_error" and "'x'" in d[0]["msg"]


def test_invalid_json(api):
    d = detail(raw(api, "/quat/norm", '{"q": [1, 0, 0,'))
    assert d[0]["type"] == "json_invalid"


def test_body_not_an_object(api):
    d = detail(raw(api, "/quat/norm", "[1, 2, 3]"))
    assert d[0]["loc"][0] == "body"


@pytest.mark.parametrize("path, body, type_", [
    ("/quat/inverse", {"q": [0, 0, 0, 1e-9]}, "zero_norm"),
    ("/quat/normalize", {"q": [0, 0, 0, 0]}, "zero_norm"),
    ("/quat/from_axis_angle", {"axis": [0, 0, 0], "angle_deg": 30}, "zero_norm"),
    ("/quat/pow", {"q": [1, 1, 0, 0], "alpha": 0.5}, "not_unit"),
    ("/quat/slerp", {"q0": [1, 0, 0, 0], "q1": [0.5, 0, 0, 0], "alpha": 0.5}, "not_unit"),
    ("/quat/from_matrix", {"matrix": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}, "not_rotation"),
    ("/quat/from_matrix", {"matrix": [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "not_rotation"),
    ("/rbt/from_matrix", {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}, "not_rotation"),
    ("/quat/pow", {"q": [-1, 0, 0, 0], "alpha": 0.5}, "undefined_axis"),
    ("/quat/blend", {"quats": [[1, 0, 0, 0]], "weights": [-1]}, "out_of_range"),
    ("/quat/blend", {"quats": [[1, 0, 0, 0]], "weights": [1, 2]}, "out_of_range"),
    ("/motion", {"viewport": {"width": 640, "height": 480}, "eye": {"t": [0, 0, 4], "r": [1, 0, 0, 0]},
                 "target": {"t": [1, 0, 0], "r": [1, 0, 0, 0]}, "mode": "ego", "button": "left",
                 "from": [0, 0], "to": [1, 1]}, "out_of_range"),
])
def test_domain_errors_carry_the_contract_type_and_a_message(api, path, body, type_):
    d = detail(api.post(V1 + path, json=body))
    assert d[0]["type"] == type_
    assert len(d[0]["msg"]) > 20  # a sentence a student can act on, not a code


def test_ragged_matrix_is_422(api):
    d = detail(api.post(V1 + "/quat/from_matrix", json={"matrix": [[1, 0, 0], [0, 1], [0, 0, 1]]}))
    assert d[0]["type"] in ("too_short", "shape")


def test_overflowing_result_is_422_out_of_range(api):
    d = detail(api.post(V1 + "/quat/multiply", json={"a": [1e300, 0, 0, 0], "b": [1e300, 0, 0, 0]}))
    assert d[0]["type"] == "out_of_range"
    # A norm whose squares overflow is still a finite number: scaled first, it is the
    # right answer (tests/test_big_numbers.py has the rest).
    r = api.post(V1 + "/quat/norm", json={"q": [1e200, 1e200, 0, 0]})
    assert r.status_code == 200 and r.json()["result"] == pytest.approx(2 ** 0.5 * 1e200)


def test_unknown_path_and_suite_are_404(api):
    assert detail(api.post(V1 + "/quat/nope", json={}), 404)[0]["type"] == "not_found"
    assert detail(api.get(V1 + "/nothing"), 404)[0]["type"] == "not_found"
    assert detail(api.get(V1 + "/grade/nope/cases"), 404)[0]["type"] == "not_found"
    d = detail(api.post(V1 + "/grade/nope", json={"answers": []}), 404)
    assert "suites" in d[0]["msg"]


def test_body_over_the_limit_is_413_by_content_length():
    with TestClient(create_app(Settings(max_body_bytes=1000))) as c:
        ok = c.post(V1 + "/quat/norm", json={"q": [1, 0, 0, 0]})
        assert ok.status_code == 200
        big = {"q": [1, 0, 0, 0], "pad": "x" * 2000}
        r = c.post(V1 + "/quat/norm", json=big)
        assert r.status_code == 413 and r.json()["detail"][0]["type"] == "too_large"


def test_body_over_the_limit_is_413_when_streamed_without_length():
    def chunks():
        yield b'{"q": [1, 0, 0, 0], "pad": "'
        for _ in range(10):
            yield b"x" * 500
        yield b'"}'

    with TestClient(create_app(Settings(max_body_bytes=1000))) as c:
        r = c.post(V1 + "/quat/norm", content=chunks(), headers={"content-type": "application/json"})
        assert r.status_code == 413

        def small():
            yield b'{"q": [0, 3, 0, 4]}'

        r = c.post(V1 + "/quat/norm", content=small(), headers={"content-type": "application/json"})
        assert r.status_code == 200 and r.json()["result"] == 5.0


def test_batch_over_the_op_limit_is_413():
    with TestClient(create_app(Settings(max_batch_ops=3))) as c:
        op = {"op": "quat.norm", "args": {"q": [1, 0, 0, 0]}}
        assert c.post(V1 + "/batch", json={"ops": [op] * 3}).status_code == 200
        r = c.post(V1 + "/batch", json={"ops": [op] * 4})
        assert r.status_code == 413 and "at most 3" in r.json()["detail"][0]["msg"]


def test_the_catch_all_answers_json_without_internals():
    app = create_app(Settings())

    async def boom():
        raise RuntimeError("secret internal detail")

    app.add_api_route("/boom", boom)
    app.router.routes.insert(0, app.router.routes.pop())  # before the pages' catch-all mount

    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/boom")
    assert r.status_code == 500
    assert r.json()["detail"][0]["type"] == "internal"
    assert "secret" not in r.text and "Traceback" not in r.text


def test_echoed_input_is_never_huge(api):
    d = detail(api.post(V1 + "/quat/norm", json={"q": ["x" * 5000, 0, 0, 0]}))
    assert len(json.dumps(d)) < 2000


@pytest.mark.parametrize("path", ["/quat/norm", "/batch", "/grade/cn", "/scene/key"])
def test_json_nested_too_deep_is_422(api, path):
    deep = "[" * 100_000 + "]" * 100_000
    body = {"/batch": '{"ops": %s}', "/grade/cn": '{"answers": [{"id": "cn-0", "output": %s}]}'}.get(path, '{"q": %s}')
    d = detail(raw(api, path, body % deep))
    assert d[0]["type"] == "json_invalid"


# ---------------------------------------------------------------- one shape for every status

def _doc_paths(api, method):
    doc = api.get("/openapi.json").json()
    return [p.replace("{suite}", "slerp") for p, item in doc["paths"].items()
            if p.startswith(V1) and method in item]


def test_every_get_answers_head_with_the_gets_status_and_no_body(api):
    for path in _doc_paths(api, "get"):
        get, head = api.get(path), api.head(path)
        # a room that does not exist is a 404 either way (the QR code of a follow link)
        assert head.status_code == get.status_code == (404 if "{room}" in path else 200), path
        assert head.content == b"" and head.headers["content-type"] == get.headers["content-type"], path


def _allow_is_correct(api, path, r):
    """Every method Allow names is served at path (not 404/405), and the one refused is not named."""
    allowed = r.headers["allow"].split(", ")
    assert r.request.method not in allowed
    for method in allowed:
        # served: not 405, and not the router's 404 (a room that does not exist is the route's own
        # 404, whose HEAD has no body to tell it by: HEAD answers as GET does)
        r = api.request("GET" if method == "HEAD" else method, path, json={})
        assert r.status_code != 405 and not (r.status_code == 404 and detail(r, 404)[0]["type"] == "not_found"), \
            (path, method)
        if method == "HEAD":
            assert api.head(path).status_code == r.status_code, path
    return allowed


def test_a_wrong_method_is_405_with_a_correct_allow(api):
    for path in _doc_paths(api, "post"):
        r = api.get(path)
        assert detail(r, 405)[0]["type"] == "method_not_allowed"
        assert "POST" in _allow_is_correct(api, path, r)
    for path in _doc_paths(api, "get"):
        r = api.delete(path)
        detail(r, 405)
        assert {"GET", "HEAD"} <= set(_allow_is_correct(api, path, r))


@pytest.mark.parametrize("request_", [
    ("post", "/quat/nope", {}, 404), ("get", "/nothing", None, 404), ("get", "/grade/nope/cases", None, 404),
    ("get", "/quat/multiply", None, 405), ("put", "/version", None, 405),
    ("post", "/render", {"state": {}, "width": 4096, "height": 16}, 422),
    ("post", "/grade/slerp", {"answers": "x"}, 422),
])
def test_every_error_status_has_the_one_shape(api, request_):
    method, path, body, status = request_
    r = api.request(method, V1 + path, json=body)
    detail(r, status)
    assert r.headers["x-content-type-options"] == "nosniff"  # the security headers too


def test_an_oversized_image_is_413_in_the_one_shape(api):
    from quat_core import scene

    state = scene.state_to_dict(scene.default_state())
    d = detail(api.post(V1 + "/render", json={"state": state, "width": 4096, "height": 16}), 413)
    assert d[0]["type"] == "too_large" and "2048" in d[0]["msg"]


def test_a_500_has_the_one_shape_and_the_security_headers():
    app = create_app(Settings())

    async def boom():
        raise RuntimeError("secret internal detail")

    app.add_api_route("/api/v1/boom", boom)
    app.router.routes.insert(0, app.router.routes.pop())
    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/api/v1/boom")
    assert detail(r, 500)[0]["type"] == "internal"
    assert r.headers["x-content-type-options"] == "nosniff" and "content-security-policy" in r.headers


def test_a_client_error_is_one_log_line_never_a_traceback(api, caplog):
    caplog.set_level("INFO")
    for path, body in [("/quat/inverse", {"q": [0, 0, 0, 0]}), ("/quat/multiply", {"a": "x"}),
                       ("/grade/nope", {"answers": []}), ("/batch", {"ops": 3})]:
        caplog.clear()
        api.post(V1 + path, json=body)
        records = [r for r in caplog.records if r.name.startswith("quatlab")]
        assert len(records) == 1, (path, [r.getMessage() for r in records])
        assert records[0].exc_info is None and "\n" not in records[0].getMessage()
        assert records[0].getMessage().startswith(("404", "422")), records[0].getMessage()


def test_a_body_that_trickles_in_is_cut_with_408():
    import socket as sockets

    from .conftest import LiveServer

    with LiveServer(Settings(body_timeout_s=0.5)) as server:
        with sockets.create_connection(("127.0.0.1", server.port), timeout=5) as s:
            s.sendall(b"POST /api/v1/quat/norm HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 100\r\n\r\n{\"q\": [")
            t0 = time.monotonic()
            reply = b""
            while not reply.endswith(b"}"):  # the whole reply (its body is a JSON object)
                reply += s.recv(65536)
            waited = time.monotonic() - t0
    assert reply.startswith(b"HTTP/1.1 408") and b'"type":"timeout"' in reply and b"nosniff" in reply
    assert 0.3 < waited < 3


def test_an_idle_keep_alive_connection_is_closed():
    import socket as sockets

    from .conftest import LiveServer

    with LiveServer(Settings(keep_alive_s=0.5)) as server:
        with sockets.create_connection(("127.0.0.1", server.port), timeout=5) as s:
            s.sendall(b"GET /api/v1/version HTTP/1.1\r\nHost: x\r\n\r\n")
            reply = b""
            while not reply.endswith(b"}"):  # the whole reply (its body is a JSON object)
                reply += s.recv(65536)
            assert reply.startswith(b"HTTP/1.1 200")
            t0 = time.monotonic()
            assert s.recv(65536) == b""  # the server closed it
            assert time.monotonic() - t0 < 3


# ---------------------------------------------------------------- big numbers

BIG = "1" + "0" * 400  # an integer no double can hold


@pytest.mark.parametrize("path", sorted(ROUTES))
def test_an_integer_beyond_double_range_is_422_in_every_operation(api, path):
    example = json.dumps(ROUTES[path].example)
    text = re.sub(r"(?<![\w.\-])(-?\d+(\.\d+)?)(?=[,\]}])", BIG, example, count=1)
    assert text != example
    d = detail(raw(api, path, text))  # 422 with a message, wherever the integer is
    assert d[0]["loc"][0] == "body" and len(d[0]["msg"]) > 10


def test_an_integer_beyond_double_range_in_a_graded_answer_is_unreadable(api):
    text = '{"n": 2, "answers": [{"id": "cn-0", "output": [%s, 0, 0, 0]}, {"id": "cn-1", "output": -%s}]}' % (BIG, BIG)
    r = raw(api, "/grade/cn", text)
    assert r.status_code == 200, r.text
    cases = r.json()["cases"]
    assert [c["passed"] for c in cases] == [False, False]
    assert all("cannot read" in c["message"] for c in cases)


@pytest.mark.parametrize("alpha", [1e308, -1e308, 1e200, -1e200])
@pytest.mark.parametrize("method", ["euler_xyz", "lerp", "slerp", "matrix_lerp"])
def test_huge_alpha_is_an_answer_or_422_out_of_range_never_500(api, alpha, method):
    body = {"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": alpha}
    r = api.post(V1 + "/interpolate", json={**body, "method": method})
    assert r.status_code in (200, 422), r.text
    if r.status_code == 422:
        assert detail(r)[0]["type"] == "out_of_range"
    r = api.post(V1 + "/render/interpolation", json={**body, "methods": [method], "width": 32, "height": 32})
    assert r.status_code in (200, 422, 503), r.text  # 503: no EGL on this machine
    if r.status_code == 422:
        assert detail(r)[0]["type"] == "out_of_range"
