"""The operations router (quatlab.api.pipeline.OpsRoute) answers exactly what the FastAPI route
would: both are doors into the same pipeline."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from quatlab.api._ops import ROUTES
from quatlab.api.pipeline import OpsRoute
from quatlab.app import create_app
from quatlab.settings import Settings

V1 = "/api/v1"


def without_fast_path():
    app = create_app(Settings())
    app.router.routes = [r for r in app.router.routes if not isinstance(r, OpsRoute)]
    return app


@pytest.fixture(scope="module")
def both():
    with TestClient(create_app(Settings())) as fast, TestClient(without_fast_path()) as slow:
        yield fast, slow


BAD = ['{"a": [NaN, 0, 0, 0], "b": [1, 0, 0, 0]}', '{"q": [0, 0, 0, 0]}', '{"q": [1, 0, 0]}', "[]", "{}",
       '{"q": [1, "x", 0, 0], "alpha": true}', '{"q0": [1, 0, 0, 0], "q1": [2, 0, 0, 0], "alpha": 0.5}',
       '{"q": [-1, 0, 0, 0], "alpha": 0.5}', '{"a": [1e300, 1e300, 0, 0], "b": [1e300, 0, 0, 0]}']


@pytest.mark.parametrize("path", sorted(ROUTES))
def test_fast_and_framework_paths_agree(both, path):
    fast, slow = both
    op = ROUTES[path]
    assert fast.post(V1 + path, json=op.example).json() == op.example_reply
    bodies = [json.dumps(op.example)] + BAD
    for text in bodies:
        a = fast.post(V1 + path, content=text, headers={"content-type": "application/json"})
        b = slow.post(V1 + path, content=text, headers={"content-type": "application/json"})
        assert a.status_code == b.status_code, (path, text, a.text, b.text)
        if a.status_code == 200:
            assert a.json() == b.json()
        else:
            assert a.content == b.content, (path, text)  # one pipeline: byte for byte the same


def test_the_content_type_does_not_change_the_answer(both):
    fast, slow = both
    for client in (fast, slow):
        for kind in ("text/plain", "application/json; charset=utf-8", None):
            r = client.post(V1 + "/quat/norm", content='{"q": [3, 4, 0, 0]}',
                            headers={"content-type": kind} if kind else {})
            assert r.status_code == 200 and r.json() == {"result": 5.0}


@pytest.mark.parametrize("fast_path", [True, False])
def test_a_bug_in_an_operation_is_the_json_500_with_the_security_headers(monkeypatch, fast_path):
    """Whatever the error path answers is the project's JSON shape inside the security headers,
    never Starlette's plain-text 500: the operations route answers inside the error handling."""
    import dataclasses

    from quatlab.api import _ops

    def bug(body):
        raise RuntimeError("a bug in a handler")

    path = "/quat/multiply"
    monkeypatch.setitem(_ops.ROUTES, path, dataclasses.replace(ROUTES[path], handler=bug))
    app = create_app(Settings()) if fast_path else without_fast_path()
    with TestClient(app, raise_server_exceptions=False) as client:
        r = client.post(V1 + path, json={"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]})
    assert r.status_code == 500
    assert r.headers["content-type"] == "application/json"
    assert r.json()["detail"][0]["type"] == "internal" and "a bug in a handler" not in r.text
    assert r.headers["x-content-type-options"] == "nosniff" and "content-security-policy" in r.headers
