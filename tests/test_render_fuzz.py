"""Schemathesis over the two render operations: whatever the body, a documented answer
(an image, 413 or 422), never a 5xx (a 503 included: the renderer must be there), and every answer as the OpenAPI document declares it.

The app here allows images of at most 64 pixels a side, so that the fuzzer's large sizes
are quick 413s and its renders stay tiny.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import content_type_conformance, response_schema_conformance

from quatlab.app import create_app
from quatlab.settings import Settings
from tests.conftest import need

app = create_app(Settings(max_image_side=64))
schema = schemathesis.openapi.from_asgi("/openapi.json", app).include(path_regex=r"^/api/v1/render")
schema.config.generation.update(modes=[schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE])


@schema.parametrize()
@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
def test_render_operations_conform_and_never_fail(case):
    need("egl")
    assert app.state.renderer.available, f"EGL is installed, yet rendering is unavailable: {app.state.renderer.reason}"
    case.call_and_validate(checks=[not_a_server_error, response_schema_conformance, content_type_conformance])
