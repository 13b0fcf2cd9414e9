"""How an operation becomes an endpoint, once, for HTTP and for ``/batch`` alike.

An operation is a plain function ``handler(body) -> dict``: it takes the
parsed pydantic body, calls ``quat_core`` and returns the reply body. The
:func:`operation` decorator registers it

* as ``POST path`` on a router, with its request and reply models and a
  worked example (the reply example is computed by the handler itself, so the
  documentation can never disagree with the code), and
* in :data:`OPS` under the path with ``.`` for ``/`` (``quat.multiply``), for
  ``/batch``, which validates with the same model and calls the same handler
  without going through HTTP, and
* in :data:`ROUTES` under its path, for :class:`FastPath`, which serves the
  operation ahead of FastAPI's router (see there why).

The FastAPI route is ``async`` (the math takes microseconds: a thread hop would
cost more) and returns the rendered bytes itself, so FastAPI does not
validate the reply a second time. Arithmetic that overflows on huge but
finite inputs becomes a 422 ``out_of_range`` (:func:`call`, :func:`dumps`).
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass
from typing import Callable

from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import BaseModel, ValidationError

from quat_core.errors import OutOfRangeError, QuatError

from ..errors import domain_detail, validation_detail


@dataclass(frozen=True)
class Op:
    name: str  #: e.g. "quat.multiply"
    path: str  #: e.g. "/quat/multiply"
    body: type[BaseModel]
    reply: type[BaseModel]
    handler: Callable[[BaseModel], dict]
    example: dict
    example_reply: dict


#: Every batchable operation by name ("quat.multiply", "rbt.do_m_to_o_wrt_a", "motion").
OPS: dict[str, Op] = {}
#: Every operation (batchable or not) by its path under /api/v1 ("/quat/multiply", "/scene/drag").
ROUTES: dict[str, Op] = {}


class Overflow(OutOfRangeError):
    """A computation on finite inputs left the range of doubles."""


def call(handler, body):
    """Run a handler; arithmetic trouble on huge (but finite) inputs becomes ``out_of_range``."""
    try:
        return handler(body)
    except QuatError:
        raise
    except (ArithmeticError, ValueError) as exc:
        raise Overflow("a number is too large to compute with (the arithmetic overflowed); "
                       "use inputs of moderate size") from exc


#: Compact JSON, refusing NaN and Infinity (built once: json.dumps with options builds one per call).
ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


def dumps(reply) -> bytes:
    """Compact JSON of a reply; a non-finite number in it (an overflow) is ``out_of_range``."""
    try:
        return ENCODER.encode(reply).encode()
    except ValueError:
        raise Overflow("the result is too large for a finite number (it overflowed to infinity); "
                       "use inputs of moderate size") from None


def operation(router: APIRouter, path: str, body: type[BaseModel], reply: type[BaseModel], *,
              summary: str, batch: bool = True):
    """Register ``handler`` as ``POST path`` (and as a batch op unless ``batch=False``)."""

    full = router.prefix + path  # "/quat/multiply"
    name = full.strip("/").replace("/", ".")  # "quat.multiply"

    def register(handler):
        example = body.model_config["json_schema_extra"]["examples"][0]
        # The reply example is the handler's own answer, as JSON carries it.
        example_reply = json.loads(dumps(handler(body.model_validate(example))))

        async def route(payload):
            return Response(dumps(call(handler, payload)), media_type="application/json")

        route.__signature__ = inspect.Signature(
            [inspect.Parameter("payload", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=body)])
        route.__name__ = handler.__name__
        router.add_api_route(
            path, route, methods=["POST"], response_model=reply, summary=summary,
            description=inspect.cleandoc(handler.__doc__ or ""),
            operation_id=name.replace(".", "_"),
            responses={200: {"content": {"application/json": {"example": example_reply}}},
                       413: {"description": "request body too large"}})
        ROUTES[full] = Op(name, full, body, reply, handler, example, example_reply)
        if batch:
            OPS[name] = ROUTES[full]
        return handler

    return register


# ---------------------------------------------------------------- the fast path

class FastPath:
    """ASGI middleware: ``POST /api/v1/<operation>`` straight to its handler.

    Why: FastAPI (0.16x) matches routes one by one at a few microseconds each, so
    an operation far down the list (``/quat/slerp`` is the 14th of its router)
    spent more time being found than computed. This finds the operation with one
    dict lookup, validates the body with pydantic's JSON parser
    (``model_validate_json``: parse and check in one pass) and answers with the
    handler's reply -- the same model, the same handler, the same 422 bodies as the
    FastAPI route, which stays registered to document the operation in OpenAPI
    and to serve what this declines (a body that is not ``application/json``).
    """

    def __init__(self, app, prefix: str = "/api/v1"):
        self.app = app
        self.prefix = prefix

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] != "POST" or not scope["path"].startswith(self.prefix):
            return await self.app(scope, receive, send)
        op = ROUTES.get(scope["path"][len(self.prefix):])
        if op is None or not _is_json(scope):
            return await self.app(scope, receive, send)
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        status, content = answer(op, b"".join(chunks))
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(content)).encode())]})
        await send({"type": "http.response.body", "body": content})


def _is_json(scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            return value.split(b";")[0].strip().lower() == b"application/json"
    return False


def answer(op: Op, raw: bytes) -> tuple[int, bytes]:
    """(status, body) of one operation on a raw JSON request body."""
    try:
        body = op.body.model_validate_json(raw)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        for e in errors:
            e["loc"] = ("body", *e["loc"])
        return 422, dumps({"detail": validation_detail(errors)})
    try:
        return 200, dumps(call(op.handler, body))
    except QuatError as exc:
        return 422, dumps({"detail": [domain_detail(exc)]})
