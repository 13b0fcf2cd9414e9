"""Two layers every HTTP request passes before a route, as plain ASGI middleware. Where
they sit among the others (security headers, the WebSocket guard, the catch-all 500)
is said once, in ``create_app``'s middleware list (``server/app.py``).

* :class:`BodyLimit` reads the whole request body before anything else sees it:
  ``413`` for more than ``settings.max_body_bytes`` (at once when
  ``Content-Length`` says so, else by counting the bytes as they arrive, so a
  chunked upload cannot stream an unbounded body into a parser), ``408`` when it
  has not arrived in full within ``settings.body_timeout_s`` (a client sending a
  byte a second cannot hold a connection and a task for ever).
* :class:`HeadAsGet` answers ``HEAD`` on every API ``GET`` (FastAPI's routes do
  not): the GET's status and headers, no body.

Idle keep-alive connections are closed by uvicorn (``settings.keep_alive_s``,
``uvicorn_options``); a request whose *headers* trickle in never reaches the app
(uvicorn has no header timeout): that is the front end's job, and
``deploy/nginx.conf`` does it (``client_header_timeout``), tested with a real nginx.
"""

from __future__ import annotations

import asyncio

from .errors import Refused, log_client_error, send_json


class BodyLimit:
    """ASGI middleware: 413 for an HTTP request body over ``max_bytes``, 408 for one slower
    than ``timeout_s``; the app then reads the body from memory."""

    def __init__(self, app, max_bytes: int, timeout_s: float = 15.0):
        self.app = app
        self.max_bytes = max_bytes
        self.timeout_s = timeout_s

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                if value.isdigit() and int(value) > self.max_bytes:
                    return await self._refuse(scope, send, 413)
                break
        first = await receive()
        if len(first.get("body", b"")) > self.max_bytes:
            return await self._refuse(scope, send, 413)
        if first["type"] != "http.request" or not first.get("more_body", False):
            messages = [first]  # the whole body in one piece: the usual case, nothing to wait for
        else:
            try:
                messages = await asyncio.wait_for(self._rest(first, receive), self.timeout_s)
            except asyncio.TimeoutError:
                return await self._refuse(scope, send, 408)
            if messages is None:
                return await self._refuse(scope, send, 413)
        replay = iter(messages)

        async def replayed():
            for message in replay:
                return message
            return await receive()  # after the body: the disconnect, whenever it comes

        return await self.app(scope, replayed, send)

    async def _rest(self, first, receive):
        """Every message of the body (None when it grows past the limit)."""
        messages, size = [first], len(first.get("body", b""))
        while messages[-1].get("more_body", False):
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request":
                break  # a disconnect: hand it on
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                return None
        return messages

    async def _refuse(self, scope, send, status: int):
        if status == 413:
            refused = Refused.one(413, f"the request body is larger than {self.max_bytes} bytes; send less "
                                       f"(split a batch into several requests)", "too_large", ("body",))
        else:
            refused = Refused.one(408, f"the request body did not arrive within {self.timeout_s:g} s",
                                  "timeout", ("body",))
        log_client_error(scope, refused.status, refused.detail)
        await send_json(send, refused.status, refused.body(), [("connection", "close")])


class HeadAsGet:
    """ASGI middleware: ``HEAD`` under ``prefix`` is served as ``GET`` without the body."""

    def __init__(self, app, prefix: str = "/api/"):
        self.app = app
        self.prefix = prefix

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] != "HEAD" or not scope["path"].startswith(self.prefix):
            return await self.app(scope, receive, send)

        async def headers_only(message):
            if message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return
                message = {"type": "http.response.body", "body": b""}
            await send(message)

        await self.app({**scope, "method": "GET"}, receive, headers_only)
