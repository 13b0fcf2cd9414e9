"""Every limit and switch of the server, in one object.

Defaults are what a course needs; each can be overridden by an environment
variable ``QUATLAB_<NAME>`` (upper case) or by the matching ``quatlab serve``
flag (``--max-body-bytes`` ...). ``quatlab serve --help`` lists them all.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields


@dataclass(frozen=True)
class Settings:
    #: Largest accepted request body (413 beyond).
    max_body_bytes: int = field(default=4 * 1024 * 1024, metadata={"help": "largest request body in bytes (413 beyond)"})
    #: Most ops in one POST /batch (413 beyond).
    max_batch_ops: int = field(default=10_000, metadata={"help": "most ops in one /batch request (413 beyond)"})
    #: Largest image side in pixels (413 beyond); smallest is fixed at 16 (422 below).
    max_image_side: int = field(default=2048, metadata={"help": "largest rendered image side in pixels (413 beyond)"})
    #: Render jobs waiting for the GL thread before new ones get 503.
    render_queue: int = field(default=64, metadata={"help": "render jobs that may wait before new ones get 503"})
    #: Largest WebSocket message from a client.
    ws_max_message_bytes: int = field(default=64 * 1024, metadata={"help": "largest WebSocket message from a client, in bytes"})
    #: Messages per second a view client may send (averaged over a second).
    ws_max_messages_per_s: int = field(default=1000, metadata={"help": "WebSocket messages per second per view client"})
    #: Concurrent live-view connections per process.
    max_view_clients: int = field(default=256, metadata={"help": "concurrent live-view connections per process"})
    #: Allowed WebSocket Origins besides the serving host ("*" allows any).
    allowed_origins: str = field(default="", metadata={"help": "comma-separated extra WebSocket origins ('*' for any)"})
    #: CORS origins for the REST API (empty: CORS off).
    cors_origins: str = field(default="", metadata={"help": "comma-separated CORS origins for the API ('*' for any; empty: off)"})

    @classmethod
    def from_env(cls, env=None, **overrides) -> "Settings":
        """Defaults, then QUATLAB_* environment variables, then explicit overrides."""
        env = os.environ if env is None else env
        values = {}
        for f in fields(cls):
            raw = env.get("QUATLAB_" + f.name.upper())
            if raw is not None:
                values[f.name] = type(f.default)(raw)
        values.update({k: v for k, v in overrides.items() if v is not None})
        return dataclasses.replace(cls(), **values)
