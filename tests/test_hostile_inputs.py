"""Inputs that once got a wrong 200, through real HTTP: booleans are JSON booleans or a 422,
and slerp's formula method stays on the sphere (as its power form)."""

from __future__ import annotations

import httpx
import pytest

from quatlab.api import OPERATIONS

#: Every boolean field of every operation's body (found in its model), set in its worked example.
FLAGS = [(op.path, op.example, name) for op in OPERATIONS
         for name, f in op.body.model_fields.items() if f.annotation is bool]


def test_the_api_has_booleans_to_check():
    assert {("/quat/lerp", "short_way"), ("/motion", "arcball")} <= {(p, n) for p, _, n in FLAGS}


@pytest.mark.parametrize("path, body, flag", FLAGS)
@pytest.mark.parametrize("value", ["no", "off", "false", 0.0, 0, 1, "true", None, [], {}])
def test_a_boolean_that_is_not_json_true_or_false_is_422(live_server, path, body, flag, value):
    r = httpx.post(f"{live_server.url}/api/v1{path}", json={**body, flag: value})
    assert r.status_code == 422, r.text
    entry = r.json()["detail"][0]
    assert entry["loc"][-1] == flag and entry["type"] == "bool_type"


@pytest.mark.parametrize("path, body, flag", FLAGS)
@pytest.mark.parametrize("value", [True, False])
def test_json_booleans_are_taken(live_server, path, body, flag, value):
    r = httpx.post(f"{live_server.url}/api/v1{path}", json={**body, flag: value})
    assert r.status_code == 200, r.text


def test_slerp_formula_of_nearly_unit_inputs_is_the_power_forms_answer(live_server):
    body = {"q0": [0.9999995, 0, 0, 0], "q1": [1.0000005, 0, 0, 0], "alpha": 1e4}
    answers = [httpx.post(f"{live_server.url}/api/v1/quat/slerp", json={**body, "method": m}).json()["result"]
               for m in ("power", "formula")]
    assert answers[0] == pytest.approx(answers[1], abs=1e-12)
    assert sum(c * c for c in answers[1]) ** 0.5 == pytest.approx(0.9999995, abs=1e-12)
