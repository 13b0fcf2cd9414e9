"""How an operation becomes an endpoint, once, for HTTP and for ``/batch`` alike.

An operation is a plain function ``handler(body) -> dict``: it takes the
parsed pydantic body, calls ``quat_core`` and returns the reply body. The
:func:`operation` decorator registers it

* as ``POST path`` on a router, with its request and reply models and a
  worked example (the reply example is computed by the handler itself, so the
  documentation can never disagree with the code), and
* in :data:`OPS` under the path with ``.`` for ``/`` (``quat.multiply``), for
  ``/batch``, which validates with the same model and calls the same handler
  without going through HTTP.

The HTTP route is ``async`` (the math takes microseconds: a thread hop would
cost more) and returns the rendered bytes itself, so FastAPI does not
validate the reply a second time.
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass
from typing import Callable

from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import BaseModel

from quat_core.errors import OutOfRangeError, QuatError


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

    def register(handler):
        example = body.model_config["json_schema_extra"]["examples"][0]
        example_reply = handler(body.model_validate(example))
        json.loads(dumps(example_reply))  # the example must render (fails at import if not)

        async def route(payload):
            return Response(dumps(call(handler, payload)), media_type="application/json")

        route.__signature__ = inspect.Signature(
            [inspect.Parameter("payload", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=body)])
        route.__name__ = handler.__name__
        router.add_api_route(
            path, route, methods=["POST"], response_model=reply, summary=summary,
            description=inspect.cleandoc(handler.__doc__ or ""),
            operation_id=(router.prefix + path).strip("/").replace("/", "_"),
            responses={200: {"content": {"application/json": {"example": json.loads(dumps(example_reply))}}},
                       413: {"description": "request body too large"}})
        if batch:
            full = router.prefix + path
            name = full.strip("/").replace("/", ".")
            OPS[name] = Op(name, full, body, reply, handler, example, example_reply)
        return handler

    return register
