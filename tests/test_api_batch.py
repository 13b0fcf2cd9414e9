"""POST /batch: each op answers exactly what its own endpoint answers; a bad op fails alone."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from quatlab.api._ops import OPS
from quatlab.app import create_app
from quatlab.settings import Settings

V1 = "/api/v1"


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def test_every_batch_op_is_a_post_endpoint_and_every_such_endpoint_is_an_op(api):
    doc = api.get("/openapi.json").json()
    posts = {p[len(V1):] for p, item in doc["paths"].items() if "post" in item}
    batchable = {p for p in posts if p.split("/")[1] in ("quat", "rbt", "interpolate", "motion", "arcball")}
    assert {op.path for op in OPS.values()} == batchable
    assert {"quat.multiply", "rbt.do_m_to_o_wrt_a", "motion", "arcball", "interpolate"} <= set(OPS)


def test_each_result_is_the_endpoints_whole_reply(api):
    ops = [{"op": name, "args": op.example} for name, op in sorted(OPS.items())]
    results = api.post(V1 + "/batch", json={"ops": ops}).json()["results"]
    assert len(results) == len(ops)
    for o, res in zip(ops, results):
        single = api.post(V1 + OPS[o["op"]].path, json=o["args"])
        assert single.status_code == 200
        assert res == single.json(), o["op"]


def test_a_bad_op_in_the_middle_fails_alone(api):
    good = {"op": "quat.multiply", "args": {"a": [0, 1, 0, 0], "b": [0, 0, 1, 0]}}
    ops = [good,
           {"op": "quat.inverse", "args": {"q": [0, 0, 0, 0]}},          # domain error
           {"op": "quat.frobnicate", "args": {}},                        # unknown op
           {"op": "quat.multiply", "args": {"a": [1, 0, 0, 0]}},         # schema error
           {"op": "quat.pow", "args": {"q": [-1, 0, 0, 0], "alpha": 0.5}},
           "not an op",
           {"op": "quat.multiply", "args": {"a": [1e300] * 4, "b": [1e300] * 4}},  # overflow
           good]
    results = api.post(V1 + "/batch", json={"ops": ops}).json()["results"]
    assert results[0] == results[-1] == {"result": [0.0, 0.0, 0.0, 1.0]}  # i j = k
    types = [r["error"]["type"] for r in results[1:-1]]
    assert types == ["zero_norm", "unknown_op", "missing", "undefined_axis", "model_type", "out_of_range"]
    assert "b" in results[3]["error"]["msg"]
    for r in results[1:-1]:
        assert set(r) == {"error"} and set(r["error"]) == {"type", "msg"} and r["error"]["msg"]


def test_nan_in_a_batch_arg_is_a_per_op_error(api):
    text = '{"ops": [{"op": "quat.norm", "args": {"q": [NaN, 0, 0, 0]}}, {"op": "quat.norm", "args": {"q": [3, 4, 0, 0]}}]}'
    r = api.post(V1 + "/batch", content=text, headers={"content-type": "application/json"})
    assert r.status_code == 200
    assert r.json()["results"] == [{"error": {"type": "finite_number", "msg": "q[0]: Input should be a finite number"}},
                                   {"result": 5.0}]


@pytest.mark.parametrize("body", ['{"ops": 3}', '{"opz": []}', "[]", "{"])
def test_an_invalid_envelope_is_422(api, body):
    r = api.post(V1 + "/batch", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["type"]


def test_ten_thousand_ops_are_accepted(api):
    ops = [{"op": "quat.multiply", "args": {"a": [1, 0, 0, 0], "b": [0, 0, 0, 1]}}] * 10_000
    r = api.post(V1 + "/batch", json={"ops": ops})
    assert r.status_code == 200 and len(r.json()["results"]) == 10_000
    r = api.post(V1 + "/batch", json={"ops": ops + ops[:1]})
    assert r.status_code == 413
