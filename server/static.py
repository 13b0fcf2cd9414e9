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
  file of the same name, and an unknown path under ``/api/`` still gets the
  API's JSON 404.
"""

from __future__ import annotations

from pathlib import Path

from starlette.staticfiles import StaticFiles

#: The folder served at ``/``: the repository's ``static/``.
STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


class Pages(StaticFiles):
    """``StaticFiles`` in HTML mode that turns away WebSockets politely."""

    async def __call__(self, scope, receive, send):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": "no WebSocket at this path"})
            return
        await super().__call__(scope, receive, send)


def mount(app, directory: Path | str = STATIC_DIR) -> None:
    """Serve ``directory`` (default ``static/``) at ``/``; call it after every router."""
    app.mount("/", Pages(directory=directory, html=True, check_dir=False), name="static")
