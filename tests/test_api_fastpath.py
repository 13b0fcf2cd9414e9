"""The fast path (server.api._ops.FastPath) answers exactly what the FastAPI route would."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from server.api._ops import ROUTES, FastPath
from server.app import create_app
from server.settings import Settings

V1 = "/api/v1"


def without_fast_path():
    app = create_app(Settings())
    app.user_middleware = [m for m in app.user_middleware if m.cls is not FastPath]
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
            da, db = a.json()["detail"], b.json()["detail"]
            assert [(kind(d), d["loc"]) for d in da] == [(kind(d), d["loc"]) for d in db], (path, text)


def kind(d):
    # FastAPI validates an already-parsed body ("model_attributes_type" for a list), pydantic's JSON
    # mode says "model_type": the same error under two names.
    return "model_type" if d["type"] == "model_attributes_type" else d["type"]


def test_a_body_that_is_not_json_goes_to_the_framework(both):
    fast, _ = both
    r = fast.post(V1 + "/quat/norm", content='{"q": [3, 4, 0, 0]}', headers={"content-type": "text/plain"})
    assert r.status_code in (200, 422)  # FastAPI's own answer, never a 500
    r = fast.post(V1 + "/quat/norm", content='{"q": [3, 4, 0, 0]}',
                  headers={"content-type": "application/json; charset=utf-8"})
    assert r.status_code == 200 and r.json() == {"result": 5.0}
