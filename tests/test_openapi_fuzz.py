"""Schemathesis over /openapi.json: no input the schema allows (or nearly allows) gives a 5xx,
and every response matches the schema the document declares for it.

Then arbitrary JSON (NaN, huge numbers, wrong nesting, the worked example with one part
replaced by anything) at every POST path: always 200 or 422 with a JSON body.

Bounded (a couple of dozen examples per operation) so the whole file takes well under a
minute; the rendering and live-view paths are fuzzed by their own tests.
"""

from __future__ import annotations

import json

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import content_type_conformance, response_schema_conformance

from quatlab.api._ops import ROUTES
from quatlab.app import create_app
from quatlab.settings import Settings

app = create_app(Settings())
schema = schemathesis.openapi.from_asgi("/openapi.json", app).include(
    path_regex=r"^/api/v1/(quat|rbt|interpolate|motion|arcball|scene|grade|batch|version)")
# Valid inputs and invalid ones (wrong types, lengths, missing fields): both must get a
# documented answer (200 or 422), never a 5xx.
schema.config.generation.update(modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE])


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_operation_conforms_and_never_fails(case):
    # A generous timeout: grading 1,000 cases runs in a worker process at a lower priority,
    # which on a busy machine takes a while (it is the fuzzing's answers that matter here).
    case.call_and_validate(checks=[not_a_server_error, response_schema_conformance, content_type_conformance],
                           timeout=120)


def test_every_operation_has_a_worked_example():
    doc = app.openapi()
    for path, item in doc["paths"].items():
        if not path.startswith("/api/v1/") or path.startswith(("/api/v1/render", "/api/v1/view", "/api/v1/keyframes/render")):
            continue
        for method, op in item.items():
            assert op.get("summary") and op.get("description"), (method, path)
            example = op["responses"]["200"].get("content", {}).get("application/json", {}).get("example")
            assert example is not None, (method, path)
            if method == "post":
                body = op["requestBody"]["content"]["application/json"]["schema"]
                if "$ref" in body:
                    body = doc["components"]["schemas"][body["$ref"].split("/")[-1]]
                assert body.get("examples"), (method, path)


# ---------------------------------------------------------------- arbitrary JSON

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=5),
    max_leaves=25)


def mutated(example: dict):
    """The worked example with one field (or one number inside it) replaced by anything."""
    def replace(value, draw_value, path):
        if not path:
            return draw_value
        head, rest = path[0], path[1:]
        copy = dict(value) if isinstance(value, dict) else list(value)
        copy[head] = replace(value[head], draw_value, rest)
        return copy

    paths = []

    def walk(value, path):
        paths.append(path)
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, path + (k,))
        elif isinstance(value, list):
            for i, v in enumerate(value):
                walk(v, path + (i,))

    walk(example, ())
    return st.tuples(st.sampled_from(paths[1:] or [()]), json_values).map(lambda pv: replace(example, pv[1], pv[0]))


PATHS = sorted(ROUTES) + ["/batch", "/grade/slerp"]
EXAMPLES = {**{p: ROUTES[p].example for p in ROUTES},
            "/batch": {"ops": [{"op": "quat.multiply", "args": ROUTES["/quat/multiply"].example}]},
            "/grade/slerp": {"seed": 1, "n": 2, "answers": [{"id": "slerp-0", "output": [1, 0, 0, 0]}]}}


@pytest.fixture(scope="module")
def api():
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("path", PATHS)
@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_any_json_body_gets_200_or_422_never_a_crash(api, path, data):
    body = data.draw(st.one_of(json_values, mutated(EXAMPLES[path])))
    r = api.post("/api/v1" + path, content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code in (200, 422), (path, body, r.status_code, r.text[:300])
    reply = r.json()  # always JSON, and never NaN in it (the JSON parser here is strict)
    assert "NaN" not in r.text.replace('"NaN"', "")
    if r.status_code == 422:
        assert all({"loc", "msg", "type"} <= set(d) for d in reply["detail"])


def test_interactive_docs_are_served(api):
    r = api.get("/docs")
    assert r.status_code == 200 and "/openapi.json" in r.text
    doc = api.get("/openapi.json").json()
    for path in ("/api/v1/quat/slerp", "/api/v1/rbt/do_m_to_o_wrt_a", "/api/v1/interpolate", "/api/v1/motion",
                 "/api/v1/arcball", "/api/v1/scene/drag", "/api/v1/grade/{suite}", "/api/v1/batch",
                 "/api/v1/version"):
        assert path in doc["paths"], path
