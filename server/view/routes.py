"""The WebSocket ``/api/v1/view``: the live lecture view (see docs/view-protocol.md).

The route accepts the connection and hands it to ``ViewStream``, which owns it
from then on. Each connection gets its own ``ViewSession``: viewers never
share or see each other's scene.

Who may connect is decided before this route runs, by the WebSocket guard of
``server/security.py``: the ``Origin`` check (a page from another site gets
HTTP 403), the per-process connection limit (close 1013) and the message rate
per connection (close 1008). The message size limit and everything about the
messages themselves are checked here (``stream.py``, ``protocol.py``).
"""

from __future__ import annotations

import itertools

from fastapi import APIRouter, WebSocket

from .follow import FollowStream
from .stream import ViewStream

router = APIRouter()

_client_ids = itertools.count(1)


@router.websocket("/view")
async def view(websocket: WebSocket) -> None:
    """The live view: drags, keys and resizes in; states and frames out (``?follow=ROOM``: a room's)."""
    app = websocket.scope["app"]
    await websocket.accept()
    follow = websocket.query_params.get("follow")
    if follow is not None:  # docs/presenting.md: follow until the client detaches
        state = await FollowStream(websocket, app.state.settings, app.state.rooms, follow).run()
        if state is None:
            return
    # The key under which the renderer shares its time fairly between viewers.
    client_key = f"view-{next(_client_ids)}"
    stream = ViewStream(websocket, app.state.settings, app.state.renderer, client_key, app.state.rooms)
    if follow is not None:
        stream.session.state = state  # a copy of the room's view, the viewer's own from now on
    await stream.run()
