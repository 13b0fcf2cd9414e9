"""The WebSocket ``/api/v1/view``: the live lecture view (see docs/view-protocol.md).

The route accepts the connection and hands it to ``ViewStream``, which owns it
from then on. Each connection gets its own ``ViewSession``: viewers never
share or see each other's scene.

Who may connect is decided before this route runs, by the WebSocket guard of
``server/security.py``: the ``Origin`` check (a page from another site gets
HTTP 403), the per-process connection limit (close 1013) and the message rate
per connection (close 1008). The message size limit, the process's message
budget shared by all views (``budget.py``) and everything about the messages
themselves are checked here (``stream.py``, ``protocol.py``).
"""

from __future__ import annotations

import itertools

from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import Response

from ..errors import Refused
from .budget import MessageBudget
from .connection import Connection
from .follow import FollowStream, QrBusy, follow_qr_svg
from .stream import ViewStream

router = APIRouter()

_client_ids = itertools.count(1)


@router.websocket("/view")
async def view(websocket: WebSocket) -> None:
    """The live view: drags, keys and resizes in; states and frames out (``?follow=ROOM``: a room's)."""
    app = websocket.scope["app"]
    settings = app.state.settings
    await websocket.accept()
    limit = settings.ws_max_message_bytes
    follow = websocket.query_params.get("follow")
    state = None
    if follow is not None:  # docs/presenting.md: follow until the client detaches
        state = await FollowStream(Connection(websocket, limit, client="follower"), settings,
                                   app.state.rooms, follow).run()
        if state is None:
            return
    # The key under which the renderer shares its time fairly between viewers.
    client_key = f"view-{next(_client_ids)}"
    # One message budget for all the live views of this app (process), made on first use.
    if getattr(app.state, "view_messages", None) is None:
        app.state.view_messages = MessageBudget(settings.view_max_messages_per_s)
    share = app.state.view_messages.join()
    try:
        connection = Connection(websocket, limit, admit=share.admit, client=client_key)
        await ViewStream(connection, settings, app.state.renderer, client_key, app.state.rooms, state).run()
    finally:
        share.leave()


@router.get("/view/rooms/{room}/qr.svg", tags=["view"],  # HEAD too: server/middleware.HeadAsGet
                  response_class=Response, summary="The QR code of a room's follow link",
                  responses={200: {"content": {"image/svg+xml": {}}, "description": "an SVG image"},
                             404: {"description": "no such room"},
                             503: {"description": "another QR code is being made (Retry-After)"}})
async def follow_qr(room: str, request: Request) -> Response:
    """The link ``/?follow=ROOM`` on this server, as a QR code for the projector (docs/presenting.md)."""
    link = f"{str(request.base_url).rstrip('/')}/?follow={room}"
    try:
        svg = await follow_qr_svg(request.app.state.rooms, room, link)
    except QrBusy:
        raise Refused.one(503, "busy making another QR code; retry", "busy", ("path", "room"), {"Retry-After": "1"})
    if svg is None:
        raise Refused.one(404, f"there is no room {room[:40]!r}", "unknown_room", ("path", "room"))
    return Response(svg, media_type="image/svg+xml", headers={"Cache-Control": "private, max-age=3600"})
