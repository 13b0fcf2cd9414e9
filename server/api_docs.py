"""GET /docs: Swagger UI from static/vendor (FastAPI's default loads it from a CDN).

The page has no inline script, so it passes the Content-Security-Policy.
"""

from fastapi import FastAPI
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
    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return HTMLResponse(_PAGE)
