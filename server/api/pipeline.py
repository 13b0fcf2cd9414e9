"""The one pipeline of an operation: read and admit, compute, shape the reply.

:func:`op_result` is the room every door leads into. It takes an operation (an
``_ops.Op``) and its body -- raw JSON bytes from HTTP, or the already-parsed
``args`` of a ``/batch`` op -- validates it with the operation's pydantic model,
runs the handler and returns its result. A bad input of any kind leaves it as
:class:`Refused` with the contract's detail list. So validation, limits and
error shaping exist here once:

* :func:`op_answer` -- ``(status, JSON bytes)`` of one operation, the answer of
  ``POST /api/v1/<path>`` (errors as ``{"detail": [...]}``); what a worker
  process runs for heavy requests;
* :func:`admitted_answer` -- the asynchronous door of both HTTP routes below:
  admits the request by its cost (:mod:`quatlab.pool`): cheap ones run inline,
  heavy ones in the pool of worker processes, refused at once when it is full;
* ``/batch`` (``batch.py``) calls :func:`op_result` per op and writes each
  :class:`Refused` as the ``{error: {type, msg}}`` entry the contract wants;
  :func:`json_bytes` turns a result with an overflow in it into one too.

The two HTTP doors are the FastAPI route (:func:`add_routes`: documents the
operation in OpenAPI and serves it) and :class:`OpsRoute`, the app's first
route, which finds the operation with one dict lookup (see there why). Both
call :func:`admitted_answer`, so they answer byte for byte the same.
"""

from __future__ import annotations

import json

from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import ValidationError
from starlette.routing import BaseRoute, Match, NoMatchFound

from quat_core.errors import QuatError

from .. import pool
from ..errors import Refused, log_client_error, send_json, validation_detail
from ._ops import ROUTES, Op

#: Compact JSON, refusing NaN and Infinity (built once: json.dumps with options builds one per call).
ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


def overflow(what: str = "a number") -> Refused:
    return Refused(422, [{"loc": ["body"], "type": "out_of_range",
                          "msg": f"{what} is too large to compute with (the arithmetic overflowed); "
                                 f"use inputs of moderate size"}])


def json_bytes(value) -> bytes:
    """Compact JSON; a non-finite number in it (an overflow) is a 422 ``out_of_range``."""
    try:
        return ENCODER.encode(value).encode()
    except ValueError:
        raise overflow("the result") from None


def op_result(op: Op, body, loc=("body",)) -> dict:
    """The result of ``op`` on ``body`` (raw JSON bytes, or parsed JSON), or :class:`Refused`.

    ``loc`` prefixes the location of a schema error ("body" for HTTP, nothing for /batch).
    The result is sent through :func:`json_bytes`, which refuses a non-finite number in it."""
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


def op_answer(path: str, raw: bytes) -> tuple[int, bytes]:
    """``(status, body)`` of ``POST /api/v1<path>`` with the JSON body ``raw``."""
    try:
        return 200, json_bytes(op_result(ROUTES[path], raw))
    except Refused as r:
        return r.status, r.body()


def cost_us(raw: bytes) -> float:
    """What an operation's request costs, known before running it: its body's size."""
    return len(raw) * pool.US_PER_BODY_BYTE


async def admitted_answer(op: Op, raw: bytes, scope) -> tuple[int, bytes, dict | None]:
    """``(status, body, extra headers)`` of ``POST op.path``, admitted by its cost: run
    inline or in a worker process, or refused at once (503/429 with ``Retry-After``)."""
    try:
        status, content = await pool.offload(cost_us(raw), op_answer, op.path, raw, scope=scope)
    except Refused as r:  # the pool is full
        log_client_error(scope, r.status, r.detail)
        return r.status, r.body(), r.headers
    if status != 200:
        log_client_error(scope, status, json.loads(content)["detail"])
    return status, content, None


def call_json_bytes(fn, *args) -> bytes:
    """``fn(*args)`` as JSON bytes (see :func:`json_bytes`)."""
    return json_bytes(fn(*args))


async def offload_reply(cost_us: float, fn, *args) -> Response:
    """A route's reply ``fn(*args)``, computed *and encoded* where it runs (a worker process
    for heavy work): FastAPI would otherwise validate and encode a large reply on the event loop."""
    return Response(await pool.offload(cost_us, call_json_bytes, fn, *args), media_type="application/json")


def example_reply(op: Op) -> dict:
    """The handler's own answer to the operation's request example."""
    return json.loads(json_bytes(op_result(op, op.example)))


# ---------------------------------------------------------------- the HTTP doors

def add_routes(router: APIRouter, operations) -> None:
    """``POST path`` on ``router`` for each operation: its request and reply models in
    OpenAPI (with a worked example), served through :func:`admitted_answer`.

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
        status, content, headers = await admitted_answer(op, await request.body(), request.scope)
        return Response(content, status_code=status, media_type="application/json", headers=headers)

    route.__name__ = op.handler.__name__
    return route


class OpsRoute(BaseRoute):
    """The app's first route: ``POST /api/v1/<operation>`` found with one dict lookup.

    Why: Starlette matches routes one by one (a regular expression each), so an
    operation far down the list spent more time being found than computed (see
    docs/api.md for the measurement). It is a route, so it answers inside the
    app's error handling like any other; it reads the body and calls
    :func:`admitted_answer`, exactly as the FastAPI route does. Anything else
    (another method, path or an unknown operation) goes on to the other routes."""

    def __init__(self, prefix: str = "/api/v1"):
        self.prefix = prefix

    def matches(self, scope) -> tuple[Match, dict]:
        path = scope["path"] if scope["type"] == "http" and scope["method"] == "POST" else ""
        if path.startswith(self.prefix) and path[len(self.prefix):] in ROUTES:
            return Match.FULL, {}
        return Match.NONE, {}

    def url_path_for(self, name: str, /, **path_params):
        raise NoMatchFound(name, path_params)

    async def handle(self, scope, receive, send) -> None:
        op = ROUTES[scope["path"][len(self.prefix):]]
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        status, content, extra = await admitted_answer(op, b"".join(chunks), scope)
        await send_json(send, status, content, (extra or {}).items())
