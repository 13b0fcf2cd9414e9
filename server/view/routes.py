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

from fastapi import APIRouter, WebSocket

from .budget import MessageBudget
from .stream import ViewStream

router = APIRouter()

_client_ids = itertools.count(1)


@router.websocket("/view")
async def view(websocket: WebSocket) -> None:
    """The live view: drags, keys and resizes in; states and frames out."""
    app = websocket.scope["app"]
    settings = app.state.settings
    await websocket.accept()
    # The key under which the renderer shares its time fairly between viewers.
    client_key = f"view-{next(_client_ids)}"
    # One message budget for all the live views of this app (process), made on first use.
    if getattr(app.state, "view_messages", None) is None:
        app.state.view_messages = MessageBudget(settings.view_max_messages_per_s)
    share = app.state.view_messages.join()
    try:
        await ViewStream(websocket, settings, app.state.renderer, client_key, share).run()
    finally:
        share.leave()
