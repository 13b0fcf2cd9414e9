"""The WebSocket ``/api/v1/view``: the live lecture view (see docs/view-protocol.md).

The route only admits the connection -- the ``Origin`` check and the
per-process connection limit -- and hands it to ``ViewStream``, which owns it
from then on. Each connection gets its own ``ViewSession``: viewers never
share or see each other's scene.
"""

from __future__ import annotations

import itertools
from urllib.parse import urlsplit

from fastapi import APIRouter, WebSocket

from . import protocol
from .stream import ViewStream

router = APIRouter()

_client_ids = itertools.count(1)


def origin_allowed(origin: str | None, host: str | None, allowed: str) -> bool:
    """May a page from ``origin`` open the view of the server at ``host``?

    A client that sends no ``Origin`` (a script, not a browser) may; a browser
    page may if it was served by this server (same host and port) or its
    origin is listed in ``settings.allowed_origins`` (``*``: any). This stops a
    page on another site from driving the renderer with a visitor's browser.
    """
    if origin is None:
        return True
    extra = {o.strip().rstrip("/") for o in allowed.split(",") if o.strip()}
    if "*" in extra or origin.rstrip("/") in extra:
        return True
    return bool(host) and urlsplit(origin).netloc.lower() == host.lower()


@router.websocket("/view")
async def view(websocket: WebSocket) -> None:
    """The live view: drags, keys and resizes in; states and frames out."""
    app = websocket.scope["app"]
    settings, renderer = app.state.settings, app.state.renderer
    if not origin_allowed(websocket.headers.get("origin"), websocket.headers.get("host"),
                          settings.allowed_origins):
        # Refused before the handshake completes: the browser sees HTTP 403.
        await websocket.close(code=protocol.CLOSE_POLICY, reason="origin not allowed")
        return
    count = getattr(app.state, "view_clients", 0)
    await websocket.accept()
    if count >= settings.max_view_clients:
        await websocket.close(code=protocol.CLOSE_TRY_AGAIN,
                              reason=f"this server already shows {count} live views; try again later")
        return
    app.state.view_clients = count + 1
    try:
        await ViewStream(websocket, settings, renderer, client_key=f"view-{next(_client_ids)}").run()
    finally:
        app.state.view_clients = getattr(app.state, "view_clients", 1) - 1
