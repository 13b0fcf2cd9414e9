"""GET /docs: Swagger UI from static/vendor (FastAPI's default loads it from a CDN);
/openapi.json with the request schemas of the operations.

The page has no inline script, so it passes the Content-Security-Policy.

The operations' routes read their bodies themselves (``server/api/pipeline.py``:
one validation, in the pipeline), so FastAPI does not know their request models;
:func:`install` adds them to the document's components, where each route's
``requestBody`` refers to them.
"""

from fastapi import FastAPI
from pydantic.json_schema import models_json_schema

from .api._ops import ROUTES
from fastapi.responses import HTMLResponse

_PAGE = """<!doctype html>
<html lang="en">
<head>
  <meta charset="utf-8">
  <meta name="viewport" content="width=device-width, initial-scale=1">
  <title>QuatLab API v1: interactive docs</title>
  <link rel="icon" href="/favicon.ico">
  <link rel="stylesheet" href="/vendor/swagger-ui/swagger-ui.css">
  <link rel="stylesheet" href="/css/api-docs.css">
</head>
<body>
  <nav class="quatlab-nav"><a href="/">Live view</a> · <a href="/lessons/">Lessons</a> · <a href="/openapi.json">openapi.json</a></nav>
  <div id="swagger-ui" data-openapi-url="/openapi.json"></div>
  <script src="/vendor/swagger-ui/swagger-ui-bundle.js"></script>
  <script src="/js/api-docs.js"></script>
</body>
</html>
"""


def install(app: FastAPI) -> None:
    make_document = app.openapi

    _, defs = models_json_schema([(op.body, "validation") for op in ROUTES.values()],
                                 ref_template="#/components/schemas/{model}")

    def openapi() -> dict:
        doc = make_document()  # FastAPI's, cached until a route is added
        schemas = doc.setdefault("components", {}).setdefault("schemas", {})
        for name, schema in defs.get("$defs", {}).items():
            schemas.setdefault(name, schema)
        return doc

    app.openapi = openapi

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return HTMLResponse(_PAGE)
