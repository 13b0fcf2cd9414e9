"""POST /batch (many operations in one request) and GET /version.

A batch runs each op exactly as its own endpoint would, without HTTP: the
same pydantic model validates its ``args`` and the same handler computes the
reply (see ``_ops``). Each entry of ``results`` is that endpoint's whole reply
body, or ``{"error": {"type", "msg"}}``; one bad op does not fail the others.
"""

from __future__ import annotations

from typing import Any

import pydantic_core

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field, ValidationError

from quat_core.errors import QuatError

from .. import __version__
from ..errors import domain_detail
from . import gen, motion, quat, rbt  # noqa: F401 - importing them registers their ops
from ._ops import OPS, call, dumps

router = APIRouter(tags=["batch and meta"])


EXAMPLE = {"ops": [
    {"op": "quat.multiply", "args": {"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}},
    {"op": "quat.inverse", "args": {"q": [0, 0, 0, 0]}},
    {"op": "rbt.apply", "args": {"a": {"t": [1, 2, 3], "r": [1, 0, 0, 0]}, "v": [0, 0, 0, 1]}},
]}


class BatchReply(BaseModel):
    results: list[dict[str, Any]] = Field(description="in order: each op's reply body, or {error: {type, msg}}")


def _loc(loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "args"


def _error(type_: str, msg: str) -> dict:
    return {"error": {"type": type_, "msg": msg}}


def run_one(item) -> dict:
    """One op's reply body, or its error entry."""
    if not isinstance(item, dict) or not isinstance(item.get("op"), str):
        return _error("model_type", 'each op must be an object {"op": "quat.multiply", "args": {...}}')
    op, args = item["op"], item.get("args", {})
    entry = OPS.get(op)
    if entry is None:
        return _error("unknown_op", f"unknown op {op!r}; ops are POST paths with '.' for '/', "
                                    f"e.g. 'quat.multiply' (GET /openapi.json lists them)")
    try:
        return call(entry.handler, entry.body.model_validate(args))
    except ValidationError as exc:
        errors = exc.errors(include_url=False, include_input=False)
        first = errors[0]
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        return _error(first["type"], f"{_loc(first['loc'])}: {first['msg']}{more}")
    except QuatError as exc:
        d = domain_detail(exc)
        return _error(d["type"], d["msg"])


def render(results: list) -> bytes:
    """``{"results": [...]}`` as JSON; an op whose reply overflowed becomes an error entry."""
    try:
        return dumps({"results": results})
    except QuatError:  # rare: find the op(s) that overflowed, keep the others
        parts = []
        for r in results:
            try:
                parts.append(dumps(r))
            except QuatError as exc:
                parts.append(dumps(_error(exc.type, str(exc))))
        return b'{"results":[' + b",".join(parts) + b"]}"


def _envelope_error(type_: str, msg: str, loc=("body",)) -> JSONResponse:
    return JSONResponse({"detail": [{"loc": list(loc), "msg": msg, "type": type_}]}, status_code=422)


_OPS_DOC = ", ".join(sorted(OPS))


@router.post("/batch", response_model=BatchReply, summary="many operations in one request",
             openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": {
                 "type": "object", "required": ["ops"], "examples": [EXAMPLE],
                 "properties": {"ops": {"type": "array", "description": "up to 10,000 ops (413 beyond)",
                                        "items": {"type": "object", "required": ["op"], "properties": {
                                            "op": {"type": "string", "description": "one of " + _OPS_DOC},
                                            "args": {"type": "object",
                                                     "description": "that endpoint's request body"}}}}}}}}}},
             responses={413: {"description": "more ops than the server's limit (10,000 by default)"},
                        200: {"content": {"application/json": {"example": {"results": [
                            {"result": [0.0, 1.0, 0.0, 0.0]},
                            {"error": {"type": "zero_norm", "msg": "q is (nearly) the zero quaternion, ..."}},
                            {"result": [1.0, 2.0, 3.0, 1.0]}]}}}}})
async def batch(request: Request):
    """Run up to 10,000 ops in order. ``op`` is the path of a POST endpoint under ``/quat``,
    ``/rbt``, ``/interpolate``, ``/motion`` or ``/arcball`` with ``.`` for ``/``; ``args`` is its body.
    Each result is that endpoint's whole reply, or ``{error: {type, msg}}`` with ``type``
    ``unknown_op``, a schema error's type (``missing``, ``finite_number``...) or a domain
    type (``zero_norm``...). Each op is validated by its endpoint's own model and run by its
    own handler, without HTTP in between (so 10,000 ops take tens of milliseconds)."""
    # Read by hand rather than through a pydantic envelope model: building 10,000 envelope
    # models would cost as much as running the ops, and a malformed op should fail alone.
    try:
        # pydantic's parser: twice as fast as json.loads here, and it refuses JSON nested
        # thousands deep with an error rather than a RecursionError. (NaN gets through,
        # to be refused by each op's model like any other non-finite number.)
        body = pydantic_core.from_json(await request.body())
    except ValueError as exc:
        return _envelope_error("json_invalid", f"the body is not valid JSON: {str(exc)[:200]}")
    if not isinstance(body, dict) or "ops" not in body:
        return _envelope_error("missing", 'the body must be an object {"ops": [...]}', ("body", "ops"))
    ops = body["ops"]
    if not isinstance(ops, list):
        return _envelope_error("list_type", "ops must be a list", ("body", "ops"))
    limit = request.app.state.settings.max_batch_ops
    if len(ops) > limit:
        return JSONResponse({"detail": [{"loc": ["body", "ops"], "type": "too_large",
                                         "msg": f"a batch holds at most {limit} ops, got {len(ops)}; "
                                                f"split it into several requests"}]}, status_code=413)
    return Response(render([run_one(item) for item in ops]), media_type="application/json")


class VersionReply(BaseModel):
    api: str = Field(description='the API version: "1"')
    package: str = Field(description="the QuatLab package version")
    generator: str = Field(description="the grading case generator's version")


@router.get("/version", response_model=VersionReply, summary="API, package and generator versions",
            responses={200: {"content": {"application/json": {"example": {
                "api": "1", "package": __version__, "generator": gen.GENERATOR}}}}})
async def version() -> dict:
    """The versions an autograder should record next to its grades."""
    return {"api": "1", "package": __version__, "generator": gen.GENERATOR}
