"""The one pipeline of an operation: read and admit, compute, shape the reply.

:func:`reply` is the room every door leads into. It takes an operation (an
``_ops.Op``) and its body -- raw JSON bytes from HTTP, or the already-parsed
``args`` of a ``/batch`` op -- validates it with the operation's pydantic model,
runs the handler and checks that the answer is finite. A bad input of any kind
leaves it as :class:`Refused` with the contract's detail list. So validation,
limits and error shaping exist here once:

* :func:`execute` -- ``(status, JSON bytes)`` of one operation, the answer of
  ``POST /api/v1/<path>`` (errors as ``{"detail": [...]}``); what a worker
  process runs for heavy requests;
* :func:`serve` -- the asynchronous door of both HTTP routes below: admits the
  request by its cost (:mod:`quatlab.pool`): cheap ones run inline, heavy ones
  in the pool of worker processes, refused at once when it is full;
* ``/batch`` (``batch.py``) calls :func:`reply` per op and writes each
  :class:`Refused` as the ``{error: {type, msg}}`` entry the contract wants;
  :func:`dumps` turns a reply with an overflow in it into one too.

The two HTTP doors are the FastAPI route (:func:`add_routes`: documents the
operation in OpenAPI and serves it) and :class:`OpsRouter`, a router in front of
FastAPI's that finds the operation with one dict lookup (see there why). Both
call :func:`serve`, so they answer byte for byte the same.
"""

from __future__ import annotations

import json

from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import ValidationError

from quat_core.errors import QuatError

from .. import pool
from . import costs
from ..errors import Refused, log_client_error, validation_detail
from ._ops import ROUTES, Op

#: Compact JSON, refusing NaN and Infinity (built once: json.dumps with options builds one per call).
ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


def overflow(what: str = "a number") -> Refused:
    return Refused(422, [{"loc": ["body"], "type": "out_of_range",
                          "msg": f"{what} is too large to compute with (the arithmetic overflowed); "
                                 f"use inputs of moderate size"}])


def dumps(value) -> bytes:
    """Compact JSON; a non-finite number in it (an overflow) is a 422 ``out_of_range``."""
    try:
        return ENCODER.encode(value).encode()
    except ValueError:
        raise overflow("the result") from None


def reply(op: Op, body, loc=("body",)) -> dict:
    """The reply of ``op`` on ``body`` (raw JSON bytes, or parsed JSON), or :class:`Refused`.

    ``loc`` prefixes the location of a schema error ("body" for HTTP, nothing for /batch).
    The reply is sent through :func:`dumps`, which refuses a non-finite number in it."""
    try:
        if isinstance(body, (bytes, bytearray, str)):
            parsed = op.body.model_validate_json(body)
        else:
            parsed = op.body.model_validate(body)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        for e in errors:
            e["loc"] = (*loc, *e["loc"])
        raise Refused(422, validation_detail(errors)) from None
    try:
        return op.handler(parsed)
    except QuatError as exc:
        raise Refused.domain(exc, loc) from None
    except (ArithmeticError, ValueError):  # math on huge but finite inputs: OverflowError, inf - inf...
        raise overflow() from None


def execute(path: str, raw: bytes) -> tuple[int, bytes]:
    """``(status, body)`` of ``POST /api/v1<path>`` with the JSON body ``raw``."""
    try:
        return 200, dumps(reply(ROUTES[path], raw))
    except Refused as r:
        return r.status, r.body()


async def serve(op: Op, raw: bytes, scope) -> tuple[int, bytes, dict | None]:
    """``(status, body, extra headers)`` of ``POST op.path``, admitted by its cost: run
    inline or in a worker process, or refused at once (503/429 with ``Retry-After``)."""
    try:
        status, content = await pool.offload(costs.op_us(op.path, raw), execute, op.path, raw, scope=scope)
    except Refused as r:  # the pool is full
        log_client_error(scope, r.status, r.detail)
        return r.status, r.body(), r.headers
    if status != 200:
        log_client_error(scope, status, json.loads(content)["detail"])
    return status, content, None


def json_of(fn, *args) -> bytes:
    """``fn(*args)`` as JSON bytes (see :func:`dumps`)."""
    return dumps(fn(*args))


async def offload_reply(cost_us: float, fn, *args) -> Response:
    """A route's reply ``fn(*args)``, computed *and encoded* where it runs (a worker process
    for heavy work): FastAPI would otherwise validate and encode a large reply on the event loop."""
    return Response(await pool.offload(cost_us, json_of, fn, *args), media_type="application/json")


def example_reply(op: Op) -> dict:
    """The handler's own answer to the operation's request example."""
    return json.loads(dumps(reply(op, op.example)))


# ---------------------------------------------------------------- the HTTP doors

def add_routes(router: APIRouter, operations) -> None:
    """``POST path`` on ``router`` for each operation: its request and reply models in
    OpenAPI (with a worked example), served through :func:`serve`.

    The route reads the body itself rather than declaring it as a parameter, so that
    FastAPI does not validate it a second time, differently: the request schema is
    put in the document by ``server/api_docs.py`` (``openapi_extra`` refers to it)."""
    for op in operations:
        router.add_api_route(
            op.path, _route(op), methods=["POST"], response_model=op.reply, summary=op.summary,
            description=op.description, operation_id=op.name.replace(".", "_"), tags=[op.tag],
            openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
                "schema": {"$ref": f"#/components/schemas/{op.body.__name__}"}}}}},
            responses={200: {"content": {"application/json": {"example": op.example_reply}}},
                       413: {"description": "request body too large"},
                       422: {"description": "bad input: the contract's detail list",
                             "content": {"application/json": {"schema": {
                                 "$ref": "#/components/schemas/HTTPValidationError"}}}},
                       503: {"description": "the worker pool is full (with Retry-After)"}})


def _route(op: Op):
    async def route(request: Request):
        status, content, headers = await serve(op, await request.body(), request.scope)
        return Response(content, status_code=status, media_type="application/json", headers=headers)

    route.__name__ = op.handler.__name__
    return route


class OpsRouter:
    """ASGI middleware: ``POST /api/v1/<operation>`` found with one dict lookup.

    Why: Starlette matches routes one by one (a regular expression each), so an
    operation far down the list spent more time being found than computed (see
    docs/api.md for the measurement). This is only a router: it reads the body and
    calls :func:`serve`, exactly as the FastAPI route does."""

    def __init__(self, app, prefix: str = "/api/v1"):
        self.app = app
        self.prefix = prefix

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] != "POST" or not scope["path"].startswith(self.prefix):
            return await self.app(scope, receive, send)
        op = ROUTES.get(scope["path"][len(self.prefix):])
        if op is None:
            return await self.app(scope, receive, send)
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        status, content, extra = await serve(op, b"".join(chunks), scope)
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(content)).encode())]
        headers += [(k.lower().encode(), str(v).encode()) for k, v in (extra or {}).items()]
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": content})
