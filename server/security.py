"""What keeps a classroom server safe from the web it is open to.

``layers(settings)`` gives three layers, outermost first (``create_app`` puts them first):

1. :class:`WebSocketGuard` -- for WebSocket connections only: the page that
   opens one must come from this server (its ``Origin`` must name the host the
   browser asked for), unless ``settings.allowed_origins`` says otherwise;
   at most ``settings.max_view_clients`` connections per process (beyond:
   close 1013 "server full, try again"); at most
   ``settings.ws_max_messages_per_s`` messages and ``settings.ws_max_bytes_per_s``
   bytes per second per connection (beyond: close 1008), which bounds what
   one client can make the server parse and hold; a send that a client does
   not take within twice ``settings.ws_ping_interval_s`` (it stopped reading)
   ends the connection as if the client had gone. Each refusal says why in
   its reason.
2. :class:`SecurityHeaders` -- on every HTTP response: a Content-Security-Policy
   that the pages in ``static/`` satisfy (everything from this server, no
   inline script; inline *styles* because KaTeX writes ``style=""``
   attributes; images from ``blob:``/``data:`` because the view draws its
   frames from bytes), ``X-Content-Type-Options: nosniff`` (a file is what its
   type says, never guessed), ``Referrer-Policy``, and who may frame the pages.
3. CORS (Starlette's ``CORSMiddleware``) only when ``settings.cors_origins``
   names origins: off by default, so a page on another site cannot read API
   answers with a visitor's browser; on for an autograder page that calls the
   API from a browser.

Static files need nothing more: ``StaticFiles`` serves only files inside
``static/`` (``/../server/app.py``, ``%2e%2e`` and symlinks out of the tree
are 404) and never lists a directory (see ``server/pages.py``);
``tests/test_security.py`` checks both.

Why Origin and not cookies or tokens: the live view needs no login, so the
only thing to stop is a page on *another* site making visitors' browsers
drive this server's renderer. Browsers always send ``Origin`` on a WebSocket
handshake and scripts cannot forge it; a client that sends none (a script, a
test, a benchmark) is not a browser and is let in.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import time
from urllib.parse import parse_qs, urlsplit

from starlette.datastructures import Headers
from starlette.middleware import Middleware
from starlette.middleware.cors import CORSMiddleware

from .errors import Refused, log_client_error, send_json
from .settings import Settings
from .view.protocol import CLOSE_POLICY, CLOSE_TRY_AGAIN, reason_text  # every close code of the live view is named there

log = logging.getLogger("quatlab.security")

#: A well-formed Host header: a name or an IPv6 literal, an optional port (RFC 9110 section 7.2).
_HOST = re.compile(r"^(?:[A-Za-z0-9.-]+|\[[0-9A-Fa-f:.]+\])(?::[0-9]{1,5})?$")
#: The longest Host accepted: a DNS name is at most 253 characters, then ":65535".
MAX_HOST_CHARS = 260
_DEFAULT_PORTS = {"http": "80", "https": "443", "ws": "80", "wss": "443"}


def _split(value: str) -> list[str]:
    return [v.strip().rstrip("/") for v in value.split(",") if v.strip()]


def _strip_port(netloc: str, scheme: str) -> str:
    port = _DEFAULT_PORTS.get(scheme)
    if port and netloc.endswith(":" + port):
        return netloc[: -len(port) - 1]
    return netloc


def origin_allowed(origin: str | None, host: str | None, allowed: str = "") -> bool:
    """May a page from ``origin`` open a WebSocket to the server the browser calls ``host``?

    - no ``Origin`` (not a browser): yes;
    - ``origin`` listed in ``allowed`` (comma-separated), or ``allowed`` is ``*``: yes;
    - ``origin``'s host and port equal the ``Host`` header (the page came from
      this server, whatever name the students typed): yes;
    - anything else, ``Origin: null`` included (a sandboxed frame, a file): no.

    >>> origin_allowed("http://lecture.example.edu", "lecture.example.edu")
    True
    >>> origin_allowed("https://evil.example", "lecture.example.edu")
    False
    """
    if origin is None:
        return True
    extra = _split(allowed)
    if "*" in extra or origin.rstrip("/") in extra:
        return True
    if not host:
        return False
    parts = urlsplit(origin)
    if not parts.netloc:
        return False
    scheme = parts.scheme.lower()
    return _strip_port(parts.netloc.lower(), scheme) == _strip_port(host.lower(), "https" if scheme == "https" else "http")


# ------------------------------------------------------------------ Host

def host_problem(host: str | None, allowed: str = "") -> str | None:
    """Why a request's ``Host`` header is refused (None: it is fine).

    It must be short and well-formed (it is copied into the CSP and into follow links
    and their QR codes), and, when ``allowed`` lists names, one of them (port ignored).

    >>> host_problem("lecture.example.edu:8000", "lecture.example.edu")
    >>> host_problem("evil.example", "lecture.example.edu")
    "the host 'evil.example' is not served here"
    """
    if host is None:
        return None  # HTTP/1.0: the links are relative anyway
    if len(host) > MAX_HOST_CHARS or not _HOST.match(host):
        return f"the Host header is not a host name (at most {MAX_HOST_CHARS} characters, name[:port])"
    names = _split(allowed)
    if names and _host_name(host) not in {n.lower() for n in names}:
        return f"the host {_host_name(host)[:80]!r} is not served here"
    return None


def _host_name(host: str) -> str:
    return (host.rsplit(":", 1)[0] if not host.endswith("]") else host).lower()


def _relative(location: bytes, host: str | None) -> bytes:
    """A redirect to this server's own ``host`` as a path: never a link built from the Host header."""
    if host:
        for scheme in (b"http://", b"https://"):
            prefix = scheme + host.encode("latin-1")
            if location.startswith(prefix) and location[len(prefix):len(prefix) + 1] in (b"/", b"?", b""):
                return location[len(prefix):] or b"/"
    return location


# ------------------------------------------------------------------ headers

def content_security_policy(host: str | None, frame_ancestors: str = "'self'") -> str:
    """The CSP of QuatLab's pages, for a request that named ``host``.

    ``connect-src`` lists ``ws://host`` and ``wss://host`` besides ``'self'``:
    current Chromium counts a same-host WebSocket as ``'self'``, older browsers
    (and Safari until 15.4) do not.
    """
    connect = ["'self'"]
    if host and _HOST.match(host):
        connect += [f"ws://{host}", f"wss://{host}"]
    return "; ".join([
        "default-src 'self'",
        "script-src 'self'",
        "style-src 'self' 'unsafe-inline'",  # KaTeX's style="" attributes
        "font-src 'self'",  # KaTeX's vendored fonts
        "img-src 'self' blob: data:",  # the view's frames, the lessons' SVG
        "media-src 'self' blob:",  # a follower's video: a MediaSource is a blob: URL (view/video.js)
        "connect-src " + " ".join(connect),
        "worker-src 'self' blob:",
        "object-src 'none'",
        "base-uri 'self'",
        "form-action 'self'",
        "frame-ancestors " + frame_ancestors,
    ])


#: Cross-Origin-Opener-Policy: browsers honour it only on a potentially trustworthy origin
#: (https, or localhost); on a lecture's plain http LAN address Chromium ignores it and
#: logs an error on every page, so it is sent only where it means something.
COOP = (b"cross-origin-opener-policy", b"same-origin")
_LOCAL_HOST = re.compile(r"^(localhost|127(\.\d{1,3}){3}|\[::1\])(:\d+)?$", re.IGNORECASE)


def trustworthy(scope, host: str | None) -> bool:
    return scope.get("scheme") == "https" or bool(host and _LOCAL_HOST.match(host))


class SecurityHeaders:
    """ASGI middleware: the security headers on every HTTP response (a route's own win),
    redirects made relative, and 400 for a Host that is malformed or not allowed."""

    def __init__(self, app, frame_ancestors: str = "'self'", allowed_hosts: str = ""):
        self.app = app
        self.frame_ancestors = frame_ancestors
        self.allowed_hosts = allowed_hosts
        fixed = {
            b"x-content-type-options": b"nosniff",
            b"referrer-policy": b"same-origin",
            b"permissions-policy": b"camera=(), microphone=(), geolocation=()",
        }
        # X-Frame-Options for browsers without frame-ancestors; it can only say these two.
        xfo = {"'self'": b"SAMEORIGIN", "'none'": b"DENY"}.get(frame_ancestors.strip())
        if xfo:
            fixed[b"x-frame-options"] = xfo
        self.fixed = list(fixed.items())

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        host = Headers(scope=scope).get("host")
        problem = host_problem(host, self.allowed_hosts)
        if problem is not None:
            host = None  # nothing of it is copied into the answer
        # One policy for everything, /docs included (Swagger UI is vendored, no inline script).
        csp = content_security_policy(host, self.frame_ancestors)
        added = self.fixed + [(b"content-security-policy", csp.encode("latin-1"))]
        if trustworthy(scope, host):
            added.append(COOP)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = [(k, _relative(v, host) if k.lower() == b"location" else v)
                           for k, v in message.get("headers", ())]
                present = {name.lower() for name, _ in headers}
                headers += [(k, v) for k, v in added if k not in present]
                message = {**message, "headers": headers}
            await send(message)

        if problem is not None:
            refused = Refused.one(400, problem, "bad_host", ("header", "host"))
            log_client_error(scope, 400, refused.detail)
            return await refused.response()(scope, receive, send_with_headers)
        await self.app(scope, receive, send_with_headers)


# ------------------------------------------------------------------ WebSockets

class _Bucket:
    """Token bucket: ``rate`` tokens a second on average, bursts of up to ``burst`` (default ``rate``)."""

    def __init__(self, rate: float, burst: float | None = None):
        self.rate = float(rate)
        self.burst = float(rate if burst is None else burst)
        self.tokens = self.burst
        self.last = time.monotonic()

    def take(self, n: float = 1) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate)
        self.last = now
        if self.tokens >= n:
            self.tokens -= n
            return True
        return False


#: Longest wait for the client to answer our close frame.
CLOSE_WAIT_S = 5.0


async def _close(receive, send, message) -> None:
    """Send ``message`` (a ``websocket.close``) while reading what the client still sends.

    Why read: the app has stopped reading, and a server whose incoming queue is
    full (uvicorn's legacy ``websockets`` protocol) cannot read the client's
    answer to our close frame, so the close would wait its full timeout.
    """
    async def drain():
        while (await receive())["type"] != "websocket.disconnect":
            pass

    drainer = asyncio.ensure_future(drain())
    try:
        await send(message)
        await asyncio.wait_for(drainer, CLOSE_WAIT_S)
    except Exception:  # noqa: BLE001 - the client is gone, or too slow to say goodbye
        pass
    finally:
        drainer.cancel()


class WebSocketGuard:
    """ASGI middleware for WebSocket connections: Origin, connection cap, rates, stuck sends.

    Every limit is read from ``settings`` (the one object, ``server/settings.py``).

    ``active`` counts this process's open WebSocket connections (one app, one
    event loop: a plain integer is safe).
    """

    def __init__(self, app, settings=None):
        settings = settings or Settings()
        self.app = app
        # As long as uvicorn's ping + pong timeout: a client is dead after that.
        self.send_timeout_s = 2 * settings.ws_ping_interval_s
        self.allowed_origins = settings.allowed_origins
        self.allowed_hosts = settings.allowed_hosts
        self.first_message_s = settings.ws_first_message_s
        self.max_clients = settings.max_view_clients
        self.max_messages_per_s = float(settings.ws_max_messages_per_s)
        self.max_bytes_per_s = float(settings.ws_max_bytes_per_s)
        # A burst must hold at least one message of the largest size allowed.
        self.byte_burst = max(self.max_bytes_per_s, float(settings.ws_max_message_bytes))
        self.active = 0

    async def __call__(self, scope, receive, send):
        if scope["type"] != "websocket":
            return await self.app(scope, receive, send)
        headers = Headers(scope=scope)
        origin, host = headers.get("origin"), headers.get("host")
        problem = host_problem(host, self.allowed_hosts)
        if problem is not None:
            return await self._refuse(scope, receive, send, 400, problem, ("header", "host"), "bad_host")
        if not origin_allowed(origin, host, self.allowed_origins):
            log.warning("WebSocket from origin %r to host %r refused (set allowed_origins to allow it)", origin, host)
            return await self._refuse(scope, receive, send, 403,
                                      f"origin {origin!r} may not open a WebSocket here: the page must come "
                                      f"from this server (or be listed in allowed_origins)")
        if self.active >= self.max_clients:
            # Accept, then close: a browser shows a close reason, never a refused handshake's body.
            if (await receive())["type"] != "websocket.connect":
                return
            await send({"type": "websocket.accept"})
            await send({"type": "websocket.close", "code": CLOSE_TRY_AGAIN,
                        "reason": reason_text(f"server full ({self.max_clients} live views), try again in a minute")})
            return
        self.active += 1
        try:
            limited_receive, guarded_send, stop = self._limited(scope, receive, send)
            await self.app(scope, limited_receive, guarded_send)
        finally:
            self.active -= 1
            stop()

    def _limited(self, scope, receive, send):
        """``receive`` with the message and byte rates and the first message's deadline,
        ``send`` with the send timeout."""
        messages = _Bucket(self.max_messages_per_s)
        volume = _Bucket(self.max_bytes_per_s, self.byte_burst)
        closed = None  # our close message, once we have closed the connection
        silent = None  # the first message's deadline, until it comes

        async def too_silent():
            nonlocal closed
            closed = {"type": "websocket.close", "code": CLOSE_POLICY,
                      "reason": reason_text(f"no message within {self.first_message_s:g} s of connecting")}
            try:
                await send(closed)
            except Exception:  # noqa: BLE001 - it went away meanwhile
                pass

        def start_deadline():
            # A live view sends its viewport at once; a follower sends nothing but detach
            # (static/js/view/view.js), so it is not held to it.
            nonlocal silent
            if b"follow" not in parse_qs(scope.get("query_string", b"")):
                silent = asyncio.get_running_loop().call_later(
                    self.first_message_s, lambda: asyncio.ensure_future(too_silent()))

        async def limited_receive():
            nonlocal closed, silent
            if closed is not None:
                return {"type": "websocket.disconnect", "code": closed["code"], "reason": closed["reason"]}
            message = await receive()
            if message["type"] == "websocket.connect":
                start_deadline()
            elif silent is not None:
                silent.cancel()
                silent = None
            if message["type"] != "websocket.receive":
                return message
            # Characters of text (bytes for ASCII JSON, a lower bound otherwise): cheap to count.
            size = len(message.get("text") or message.get("bytes") or b"")
            why = None
            if not messages.take():
                why = f"more than {self.max_messages_per_s:g} messages per second; send fewer (merge pointer moves)"
            elif not volume.take(size):
                why = f"more than {self.max_bytes_per_s:g} bytes per second; send less"
            if why is None:
                return message
            closed = {"type": "websocket.close", "code": CLOSE_POLICY, "reason": reason_text(why)}
            await _close(receive, send, closed)
            return {"type": "websocket.disconnect", "code": closed["code"], "reason": closed["reason"]}

        async def guarded_send(message):
            nonlocal closed
            if closed is not None:
                return  # we closed it: whatever the app still sends goes nowhere
            if message["type"] != "websocket.send":
                return await send(message)
            # A client that stops reading fills the buffers, and then a send waits
            # for ever: uvicorn's ping timeout cannot get its close frame through the
            # full buffer either. Give up on it, as on a client that went away.
            try:
                await asyncio.wait_for(send(message), self.send_timeout_s)
            except asyncio.TimeoutError:
                why = f"the client took no data for {self.send_timeout_s:g} s; dropped"
                closed = {"type": "websocket.close", "code": CLOSE_POLICY, "reason": why}
                raise OSError(why) from None  # what a send to a vanished client raises

        def stop():
            if silent is not None:
                silent.cancel()

        return limited_receive, guarded_send, stop

    async def _refuse(self, scope, receive, send, status: int, reason: str, loc=("header", "origin"),
                      type_: str = "origin_not_allowed") -> None:
        """Refuse the handshake: HTTP ``status`` with the reason as JSON where the server can send a body."""
        if (await receive())["type"] != "websocket.connect":
            return
        if "websocket.http.response" in scope.get("extensions", {}):
            body = json.dumps({"detail": [{"loc": list(loc), "type": type_, "msg": reason}]}).encode()
            await send_json(send, status, body, kind="websocket.http")
        else:  # a close before the accept: the server answers 403
            await send({"type": "websocket.close", "code": CLOSE_POLICY, "reason": reason_text(reason)})


def cors_origins(settings) -> list[str]:
    """The CORS origins of ``settings`` (empty: CORS off)."""
    return _split(settings.cors_origins)


def layers(settings) -> list[Middleware]:
    """The security layers, outermost first: the head of ``create_app``'s middleware list."""
    origins = cors_origins(settings)
    cors = [Middleware(CORSMiddleware, allow_origins=origins, allow_methods=["GET", "POST", "OPTIONS"],
                       allow_headers=["content-type"], expose_headers=["retry-after"], max_age=600)]
    return [Middleware(WebSocketGuard, settings=settings),
            Middleware(SecurityHeaders, frame_ancestors=settings.frame_ancestors,
                       allowed_hosts=settings.allowed_hosts),
            *(cors if origins else [])]
