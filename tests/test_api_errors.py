"""Every way a request can be wrong, provoked once: 422 (schema and domain), 404, 413 -- never a 500."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings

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
    assert api.post(V1 + "/quat/nope", json={}).status_code == 404
    assert api.get(V1 + "/nothing").status_code == 404
    assert api.get(V1 + "/grade/nope/cases").status_code == 404
    r = api.post(V1 + "/grade/nope", json={"answers": []})
    assert r.status_code == 404 and "suites" in r.json()["detail"]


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
