"""Schemathesis over /openapi.json: no input the schema allows (or nearly allows) gives a 5xx,
and every response matches the schema the document declares for it.

Bounded (a couple of dozen examples per operation) so the whole file takes well under a
minute; the rendering and live-view paths are fuzzed by their own tests.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import content_type_conformance, response_schema_conformance

from server.app import create_app
from server.settings import Settings

app = create_app(Settings())
schema = schemathesis.openapi.from_asgi("/openapi.json", app).include(
    path_regex=r"^/api/v1/(quat|rbt|interpolate|motion|arcball|scene|grade|batch|version)")
# Valid inputs and invalid ones (wrong types, lengths, missing fields): both must get a
# documented answer (200 or 422), never a 5xx.
schema.config.generation.update(modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE])


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_operation_conforms_and_never_fails(case):
    case.call_and_validate(checks=[not_a_server_error, response_schema_conformance, content_type_conformance])


def test_every_operation_has_a_worked_example():
    doc = app.openapi()
    for path, item in doc["paths"].items():
        if not path.startswith("/api/v1/") or path.startswith(("/api/v1/render", "/api/v1/view")):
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
