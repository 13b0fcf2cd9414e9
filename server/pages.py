"""Serving the pages in ``static/`` at ``/``.

``/`` is the live lecture view (``static/index.html``), ``/lessons/`` the
tutorial (``static/lessons/index.html``); every other file under ``static/``
is served at its own path (``/css/app.css``, ``/js/view/view.js``,
``/favicon.ico``...).

Starlette's ``StaticFiles`` does the work, and it already refuses what a
static server must refuse: it never lists a directory (a directory without an
``index.html`` is a 404), and it resolves every path and serves it only if it
lies inside ``static/`` (``/../server/app.py`` is a 404, symlinks out of the
tree too). This module adds three things:

- the lesson pages share one frame (``static/lessons/frame.tmpl``: the head,
  the header, the pager, the footer). A lesson file starts with
  ``<!--#lesson slug="05-representation" title="The representation"-->`` and
  holds only its steps; it is served inside the frame (see ``lesson_page``).
  No build step, no script needed to read the page, and the result is
  cached until either file changes;
- a WebSocket to an unknown path is closed with code 1008 ("no WebSocket
  here") instead of crashing ``StaticFiles``, which speaks only HTTP;
- ``mount`` is called last in ``create_app``, so every API route wins over a
  file of the same name; what reaches it under ``/api/`` is no file but an API
  path no route took: a known path with the wrong method gets the API's JSON
  ``405`` with an ``Allow`` header naming the methods it has, anything else the
  API's JSON ``404``.
"""

from __future__ import annotations

import os
import re
from functools import lru_cache
from pathlib import Path

from starlette.routing import Match, Mount
from starlette.responses import HTMLResponse
from starlette.staticfiles import StaticFiles

from .assets import STATIC_DIR
from .errors import Refused, error_reply




#: The first line of a lesson file: its slug (module and data-lesson) and title.
LESSON_MARK = re.compile(rb'<!--#lesson slug="([0-9a-z-]+)" title="([^"<>]+)"-->\r?\n')


def lesson_page(path: Path | str) -> bytes | None:
    """The lesson file at ``path`` inside the shared frame; None if it is not a lesson file."""
    frame = Path(path).parent / "frame.tmpl"
    try:
        stamps = (os.stat(path).st_mtime_ns, os.stat(frame).st_mtime_ns)
    except OSError:
        return None
    return _expand(str(path), str(frame), stamps)


@lru_cache(maxsize=64)
def _expand(path: str, frame: str, stamps: tuple) -> bytes | None:
    body = Path(path).read_bytes()
    mark = LESSON_MARK.match(body)
    if mark is None:
        return None
    slug, title = mark.groups()  # plain words: the pattern admits no markup
    page = Path(frame).read_bytes().replace(b"@slug", slug).replace(b"@title", title)
    return page.replace(b"<!--@steps-->\n", body[mark.end():])


class Pages(StaticFiles):
    """``StaticFiles`` in HTML mode that turns away WebSockets politely and
    serves the lesson files inside their frame."""

    def file_response(self, full_path, stat_result, scope, status_code=200):
        if str(full_path).endswith(".html"):
            page = lesson_page(full_path)
            if page is not None:
                return HTMLResponse(page, status_code=status_code)
        return super().file_response(full_path, stat_result, scope, status_code)

    async def __call__(self, scope, receive, send):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": "no WebSocket at this path"})
            return
        if scope["type"] == "http" and scope["path"].startswith("/api/"):
            return await error_reply(scope, api_miss(scope))(scope, receive, send)
        if scope["type"] == "http" and scope["path"].endswith(".py"):  # static/__init__.py marks the package
            return await error_reply(scope, Refused.one(404, "no page here", loc=("path",)))(scope, receive, send)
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
