"""Request limits, as plain ASGI middleware (security headers and the WebSocket
guard are ``server/security.py``).

``install`` also puts the API's fast path for operations (``server.api._ops.FastPath``)
inside the limits.

:class:`BodyLimit` answers ``413`` to a request body larger than
``settings.max_body_bytes``: at once when ``Content-Length`` says so, and by
counting the bytes as they arrive when it does not (a chunked upload), so a
client cannot stream an unbounded body into ``json.loads``.
"""

from __future__ import annotations

import json


class BodyLimit:
    """ASGI middleware: 413 for an HTTP request body over ``max_bytes``."""

    def __init__(self, app, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = None
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    length = int(value)
                except ValueError:
                    pass  # not a number: count the bytes instead
                break
        if length is not None:
            if length > self.max_bytes:
                return await self._too_large(send)
            # The server (h11/httptools) stops at Content-Length, so no counting is needed.
            return await self.app(scope, receive, send)
        # No length given (chunked, or no body): read it all, counting, then replay it.
        messages, size = [], 0
        while True:
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request":
                break  # a disconnect: hand it on
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                return await self._too_large(send)
            if not message.get("more_body", False):
                break
        replay = iter(messages)

        async def replayed():
            try:
                return next(replay)
            except StopIteration:
                return await receive()

        return await self.app(scope, replayed, send)

    async def _too_large(self, send):
        body = json.dumps({"detail": [{
            "loc": ["body"], "type": "too_large",
            "msg": f"the request body is larger than {self.max_bytes} bytes; send less "
                   f"(split a batch into several requests)"}]}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def install(app, settings) -> None:
    """Add the middleware to ``app``. Each ``add_middleware`` wraps the ones before it,
    so the last added runs first: the body limit sees every request before the
    API's fast path (``server.api._ops.FastPath``) answers any."""
    from .api._ops import FastPath

    app.add_middleware(FastPath)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
