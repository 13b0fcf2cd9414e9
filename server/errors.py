"""Error replies: one JSON shape for every failure, never an echoed NaN, never a 500.

Every error reply under ``/api/v1`` -- 404, 405, 408, 413, 422, 429, 503, 500 -- has
FastAPI's standard validation body ``{"detail": [{"loc": [...], "msg": "...", "type":
"..."}]}``, a list even for one entry:

* schema errors (pydantic): the stock entries, with ``input``/``ctx`` made safe
  to send (a NaN the client sent is echoed as the string ``"NaN"``; stock
  FastAPI crashes with a 500 trying to echo it, because JSON has no NaN);
* domain errors from ``quat_core`` (``zero_norm``, ``not_unit``, ...): one
  entry whose ``type`` is the exception's ``.type`` and whose ``msg`` says
  what to do (:func:`domain_detail`, the one place that maps them);
* every other refusal is a :class:`Refused` (status, detail list, headers such
  as ``Retry-After`` or ``Allow``), raised anywhere below a route and answered
  here, or a Starlette ``HTTPException`` turned into the same shape.

The renderer's refusals (no EGL, a full queue) are mapped once, by
:func:`render_refusal` (HTTP) and :func:`render_error` (the live view).

A client's error is one log line (:func:`log_client_error`), never a traceback.
Anything unexpected is still answered in this shape (500, ``type: internal``)
without leaking internals, inside the security headers (:class:`CatchAll`); the
tests fuzz the API so that this never happens.
"""

from __future__ import annotations

import json
import logging
import math

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from quat_core.errors import QuatError

from .render.service import RenderBusy, RenderUnavailable

log = logging.getLogger("quatlab")

#: An echoed ``input`` longer than this (as JSON) is left out of a 422 entry.
MAX_ECHO_CHARS = 500


def safe_json(value, depth: int = 0):
    """``value`` with every non-finite float turned into a string ("NaN", "Infinity")."""
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return "NaN" if value != value else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if depth > 20:
        return "..."
    if isinstance(value, dict):
        return {str(k): safe_json(v, depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [safe_json(v, depth + 1) for v in value]
    return str(value)


def _entry(err: dict) -> dict:
    """One pydantic error as a sendable detail entry (no url, safe input/ctx)."""
    out = {"loc": list(err.get("loc", ())), "msg": str(err.get("msg", "")), "type": str(err.get("type", ""))}
    if "input" in err:
        raw = err["input"]
        echo = safe_json(raw.decode("utf-8", "replace") if isinstance(raw, (bytes, bytearray)) else raw)
        try:
            if len(json.dumps(echo)) <= MAX_ECHO_CHARS:
                out["input"] = echo
        except (TypeError, ValueError):
            pass
    if err.get("ctx"):
        out["ctx"] = {str(k): safe_json(v) if isinstance(v, (int, float, str, bool)) else str(v)
                      for k, v in err["ctx"].items()}
    return out


def validation_detail(errors) -> list[dict]:
    """The sendable ``detail`` list for a list of pydantic errors."""
    return [_entry(e) for e in errors]


def domain_detail(exc: QuatError, loc=("body",)) -> dict:
    """The one mapping from a quat_core error to a detail entry ``{loc, msg, type}``."""
    return {"loc": list(loc), "msg": str(exc), "type": exc.type}


#: The ``type`` of the one detail entry of an error reply that has no more specific one.
STATUS_TYPES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed", 413: "too_large",
                422: "value_error", 429: "too_many_requests", 503: "unavailable"}


class Refused(Exception):
    """A request answered with an error: ``status``, the contract's ``detail`` list, headers.

    Raised anywhere below a route (the pipeline, the worker pool, a handler); it
    becomes its reply here, in one shape: ``{"detail": [{"loc", "msg", "type"}]}``."""

    def __init__(self, status: int, detail: list[dict], headers: dict | None = None, extra: dict | None = None):
        super().__init__(detail[0]["msg"] if detail else str(status))
        self.status, self.detail, self.headers = status, detail, headers
        self.extra = extra or {}  # more fields of the body beside "detail" (a 503's "install")

    def __reduce__(self):  # raised in a worker process, re-raised here
        return (Refused, (self.status, self.detail, self.headers, self.extra))

    @classmethod
    def one(cls, status: int, msg: str, type_: str | None = None, loc=(), headers=None, extra=None) -> "Refused":
        return cls(status, [{"loc": list(loc), "msg": msg, "type": type_ or STATUS_TYPES.get(status, "error")}],
                   headers, extra)

    @classmethod
    def domain(cls, exc: QuatError, loc=("body",)) -> "Refused":
        return cls(422, [domain_detail(exc, loc)])

    def body(self) -> bytes:
        return json.dumps({"detail": self.detail, **self.extra}, separators=(",", ":")).encode()

    def response(self) -> JSONResponse:
        return JSONResponse({"detail": self.detail, **self.extra}, status_code=self.status, headers=self.headers)


def render_refusal(exc: RenderUnavailable | RenderBusy) -> Refused:
    """The one mapping of the renderer's refusals to an HTTP answer, for every route that
    renders (an exception handler, :func:`install`): 503 ``unavailable`` (no EGL; the body
    names the packages in ``install``) or 503 ``busy`` with ``Retry-After``."""
    if isinstance(exc, RenderBusy):
        return Refused.one(503, f"{exc.reason}; retry in {exc.retry_after} s", "busy",
                           headers={"Retry-After": str(exc.retry_after)})
    return Refused.one(503, exc.reason, "unavailable", extra={"install": exc.install} if exc.install else None)


def render_error(exc: RenderUnavailable | RenderBusy, retry_s: float | None = None) -> dict:
    """The live view's ``render_error`` for the same refusal: the same type name after
    ``render_`` (``render_unavailable``, ``render_busy``: docs/view-protocol.md), and for a
    busy renderer the seconds ``retry_s`` until the view retries by itself."""
    type_ = "render_" + render_refusal(exc).detail[0]["type"]
    if isinstance(exc, RenderBusy):
        return {"type": type_, "msg": "the renderer is busy; retrying", "retry_after": retry_s}
    install = f" (install: {exc.install})" if exc.install else ""
    return {"type": type_, "msg": f"{exc.reason}{install}"}


def log_client_error(request_or_scope, status: int, detail) -> None:
    """A client's error is one log line (never a traceback): status, method, path, what."""
    scope = getattr(request_or_scope, "scope", request_or_scope)
    what = detail[0].get("type", "") + ": " + str(detail[0].get("msg", ""))[:160] if detail else ""
    log.info("%d %s %s %s", status, scope.get("method", "?"), scope.get("path", "?"), what)


def error_reply(scope, refused: Refused) -> JSONResponse:
    log_client_error(scope, refused.status, refused.detail)
    return refused.response()


async def _on_validation(request: Request, exc: RequestValidationError):
    return error_reply(request, Refused(422, validation_detail(exc.errors())))


async def _on_domain(request: Request, exc: QuatError):
    return error_reply(request, Refused.domain(exc))


async def _on_refused(request: Request, exc: Refused):
    return error_reply(request, exc)


async def _on_http(request: Request, exc: StarletteHTTPException):
    # FastAPI answers 400 when it cannot even parse the body (e.g. JSON nested thousands
    # deep); like every other bad input, that is a 422.
    if exc.status_code == 400 and request.url.path.startswith("/api/"):
        return error_reply(request, Refused.one(422, f"the body could not be parsed as JSON ({exc.detail})",
                                                "json_invalid", ("body",)))
    if isinstance(exc.detail, list):
        detail = exc.detail
    else:
        loc = ("path",) if exc.status_code == 404 else ()
        detail = Refused.one(exc.status_code, str(exc.detail), loc=loc).detail
    return error_reply(request, Refused(exc.status_code, detail, exc.headers))


def internal_error_body() -> bytes:
    return json.dumps({"detail": [{"loc": [], "msg": "internal error: this is a bug in QuatLab, please report "
                                   "it with the request that caused it", "type": "internal"}]}).encode()


async def send_json(send, status: int, body: bytes, headers=(), kind: str = "http") -> None:
    """The one raw ASGI reply of this server: ``status``, a JSON ``body``, more ``headers``
    (``(name, value)`` pairs of str); ``kind`` "websocket.http" refuses a WebSocket handshake
    with an HTTP answer. For middleware and routes that answer below Starlette's responses."""
    raw = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    raw += [(name.lower().encode(), str(value).encode()) for name, value in headers]
    await send({"type": f"{kind}.response.start", "status": status, "headers": raw})
    await send({"type": f"{kind}.response.body", "body": body})


class CatchAll:
    """ASGI middleware, the innermost (``create_app``): an exception no handler took becomes
    the JSON 500 (one traceback in the log: it is a bug), inside the security headers.

    Starlette's own handler for ``Exception`` answers from its outermost layer, outside
    every middleware, so its 500 would lack the headers and be plain text."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        started = False

        async def tracking_send(message):
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception:  # noqa: BLE001 - the last line of defence
            log.exception("unexpected error on %s %s", scope.get("method"), scope.get("path"))
            if started:
                return  # too late for a reply: the connection ends
            await send_json(send, 500, internal_error_body())


async def _on_render(request: Request, exc: RenderUnavailable | RenderBusy):
    return error_reply(request, render_refusal(exc))


#: The exception handlers of the app (``create_app``): schema, quat_core, Refused, HTTP and
#: render errors, each answered in the one shape.
HANDLERS = {
    RequestValidationError: _on_validation,
    QuatError: _on_domain,
    Refused: _on_refused,
    StarletteHTTPException: _on_http,
    RenderUnavailable: _on_render,
    RenderBusy: _on_render,
}
