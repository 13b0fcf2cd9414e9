"""Serving the pages in ``static/`` at ``/``.

``/`` is the live lecture view (``static/index.html``), ``/lessons/`` the
tutorial (``static/lessons/index.html``); every other file under ``static/``
is served at its own path (``/css/app.css``, ``/js/view/view.js``,
``/favicon.ico``...).

Starlette's ``StaticFiles`` does the work, and it already refuses what a
static server must refuse: it never lists a directory (a directory without an
``index.html`` is a 404), and it resolves every path and serves it only if it
lies inside ``static/`` (``/../server/app.py`` is a 404, symlinks out of the
tree too). This module adds two things:

- a WebSocket to an unknown path is closed with code 1008 ("no WebSocket
  here") instead of crashing ``StaticFiles``, which speaks only HTTP;
- ``mount`` is called last in ``create_app``, so every API route wins over a
  file of the same name; what reaches it under ``/api/`` is no file but an API
  path no route took: a known path with the wrong method gets the API's JSON
  ``405`` with an ``Allow`` header naming the methods it has, anything else the
  API's JSON ``404``.
"""

from __future__ import annotations

from pathlib import Path

from starlette.routing import Match, Mount
from starlette.staticfiles import StaticFiles

from .errors import Refused, error_reply

#: The folder served at ``/``: the repository's ``static/``.
STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


class Pages(StaticFiles):
    """``StaticFiles`` in HTML mode that turns away WebSockets politely."""

    async def __call__(self, scope, receive, send):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": "no WebSocket at this path"})
            return
        if scope["type"] == "http" and scope["path"].startswith("/api/"):
            return await error_reply(scope, api_miss(scope))(scope, receive, send)
        await super().__call__(scope, receive, send)


def api_miss(scope) -> Refused:
    """The 405 (with the methods that path has) or 404 of an API request no route took."""
    routes = [r for r in scope["app"].router.routes if not isinstance(r, Mount)]
    allowed = {method for method in ("GET", "POST", "PUT", "PATCH", "DELETE")
               if any(r.matches({**scope, "method": method})[0] == Match.FULL for r in routes)}
    if "GET" in allowed:
        allowed.add("HEAD")  # server/middleware.HeadAsGet
    if allowed:
        names = ", ".join(sorted(allowed))
        return Refused.one(405, f"{scope['method']} is not allowed here; this path answers {names}",
                           loc=("method",), headers={"Allow": names})
    return Refused.one(404, f"no API endpoint at {scope['path']}; GET /openapi.json lists them", loc=("path",))


def mount(app, directory: Path | str = STATIC_DIR) -> None:
    """Serve ``directory`` (default ``static/``) at ``/``; call it after every router."""
    app.mount("/", Pages(directory=directory, html=True, check_dir=False), name="static")
