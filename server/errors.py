"""Error replies: one JSON shape for every failure, never an echoed NaN, never a 500.

Every bad input answers ``422`` with FastAPI's standard body
``{"detail": [{"loc": [...], "msg": "...", "type": "..."}]}``:

* schema errors (pydantic): the stock entries, with ``input``/``ctx`` made safe
  to send (a NaN the client sent is echoed as the string ``"NaN"``; stock
  FastAPI crashes with a 500 trying to echo it, because JSON has no NaN);
* domain errors from ``quat_core`` (``zero_norm``, ``not_unit``, ...): one
  entry whose ``type`` is the exception's ``.type`` and whose ``msg`` says
  what to do. :func:`domain_detail` is the one place that maps them, used by
  the exception handler here and by ``/batch`` for its per-op errors.

Anything unexpected is still answered in JSON (500, ``type: internal``)
without leaking internals; the tests fuzz the API so that this never happens.
"""

from __future__ import annotations

import json
import logging
import math

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount

from quat_core.errors import QuatError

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


def unprocessable(detail: list[dict]) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=422)


async def _on_validation(request: Request, exc: RequestValidationError):
    return unprocessable(validation_detail(exc.errors()))


async def _on_domain(request: Request, exc: QuatError):
    return unprocessable([domain_detail(exc)])


def _api_route_exists(request: Request) -> bool:
    """Whether some API route has this path (for another method)."""
    return any(not isinstance(r, Mount) and r.matches(request.scope)[0] != Match.NONE
               for r in request.app.router.routes)


async def _on_http(request: Request, exc: StarletteHTTPException):
    # The pages' catch-all mount answers any non-GET with 405; under /api/ a path
    # that no route has is unknown (404), not a known path with the wrong method.
    if exc.status_code == 405 and request.url.path.startswith("/api/") and not _api_route_exists(request):
        return JSONResponse({"detail": "Not Found"}, status_code=404)
    # FastAPI answers 400 when it cannot even parse the body (e.g. JSON nested thousands
    # deep); like every other bad input, that is a 422.
    if exc.status_code == 400 and request.url.path.startswith("/api/"):
        return unprocessable([{"loc": ["body"], "msg": f"the body could not be parsed as JSON ({exc.detail})",
                               "type": "json_invalid"}])
    return await http_exception_handler(request, exc)


async def _on_unexpected(request: Request, exc: Exception):
    log.exception("unexpected error on %s %s", request.method, request.url.path)
    return JSONResponse({"detail": [{"loc": [], "msg": "internal error: this is a bug in QuatLab, "
                                     "please report it with the request that caused it",
                                     "type": "internal"}]}, status_code=500)


def install(app: FastAPI) -> None:
    """Register the handlers: schema errors, quat_core errors, HTTP errors and the catch-all."""
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(QuatError, _on_domain)
    app.add_exception_handler(StarletteHTTPException, _on_http)
    app.add_exception_handler(Exception, _on_unexpected)
