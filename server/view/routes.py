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
import time

from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import Response

from .. import lan
from ..errors import Refused
from .budget import MessageBudget
from . import video
from .connection import Connection
from .protocol import ProtocolError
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
    try:  # the frame encodings the page decodes (docs/view-protocol.md, "Frames as video")
        codecs = video.parse_codecs(websocket.query_params.get("codecs"))
    except ProtocolError as e:
        codecs = e  # said after the hello; the page gets JPEG and PNG, as a v1 client
    state = None
    if follow is not None:  # docs/presenting.md: follow until the client detaches
        state = await FollowStream(Connection(websocket, limit, client="follower"), settings,
                                   app.state.rooms, follow, codecs).run()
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
        await ViewStream(connection, settings, app.state.renderer, client_key, app.state.rooms, state,
                         video.DEFAULT_CODECS if isinstance(codecs, ProtocolError) and follow else codecs).run()
    finally:
        share.leave()


@router.get("/view/rooms/{room}/qr.svg", tags=["view"],  # HEAD too: server/middleware.HeadAsGet
                  response_class=Response, summary="The QR code of a room's follow link",
                  responses={200: {"content": {"image/svg+xml": {}}, "description": "an SVG image"},
                             404: {"description": "no such room"},
                             503: {"description": "another QR code is being made (Retry-After)"}})
async def follow_qr(room: str, request: Request, at: str | None = None) -> Response:
    """The link ``/?follow=ROOM`` on this server, as a QR code for the projector (docs/presenting.md).

    ``at``: one of the addresses of ``GET /view/addresses`` (the presenter's choice); without
    it, the first of them, or where the server has none (a local server, or one behind a
    proxy) the host the request named."""
    reachable = lan_addresses(request)
    if at is not None and at not in reachable:
        raise Refused.one(422, "at must be one of the addresses of GET /api/v1/view/addresses",
                          "unknown_address", ("query", "at"))
    base = at or (reachable[0] if reachable else str(request.base_url).rstrip("/"))
    link = f"{base}/?follow={room}"
    try:
        svg = await follow_qr_svg(request.app.state.rooms, room, link)
    except QrBusy:
        raise Refused.one(503, "busy making another QR code; retry", "busy", ("path", "room"), {"Retry-After": "1"})
    if svg is None:
        raise Refused.one(404, f"there is no room {room[:40]!r}", "unknown_room", ("path", "room"))
    return Response(svg, media_type="image/svg+xml", headers={"Cache-Control": "private, max-age=3600"})


#: Seconds the list of addresses is kept (asking the kernel is cheap, but a request must stay cheaper).
ADDRESSES_TTL_S = 2.0
_addresses: dict = {}


def lan_addresses(request: Request) -> list[str]:
    """The ``http://IP:PORT`` bases the class can reach this server at: from the machine's
    interfaces and the port this connection arrived on, never from the Host header."""
    port = (request.scope.get("server") or ("", 8000))[1]
    host = lan.listening_host()
    now = time.monotonic()
    cached = _addresses.get((host, port))
    if cached is None or now - cached[0] > ADDRESSES_TTL_S:
        cached = _addresses[(host, port)] = (now, lan.addresses(host, port))
    return cached[1]


@router.get("/view/addresses", tags=["view"], summary="Where the class can reach this server")
async def addresses(request: Request) -> dict:
    """The follow-link bases of this server (``quatlab serve --lecture``): ``addresses`` is empty
    when it listens on loopback only (docs/presenting.md, "Serving a lecture")."""
    host = lan.listening_host()
    return {"listening": host, "addresses": lan_addresses(request)}
