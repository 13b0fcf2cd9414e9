"""POST /batch (many operations in one request) and GET /version.

A batch runs each op exactly as its own endpoint would, without HTTP: through
the same pipeline (``pipeline.op_result``: the same model, handler and checks).
Each entry of ``results`` is that endpoint's whole reply body, or
``{"error": {"type", "msg"}}``; one bad op does not fail the others. A batch
larger than a few kilobytes runs in a worker process (``server/pool.py``).
"""

from __future__ import annotations

import inspect
import json
from typing import Any

import pydantic_core
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, Field

from .. import __version__
from ..errors import Refused, log_client_error
from ..pool import offload
from ..settings import Settings
from . import gen
from ._ops import OPS
from .pipeline import cost_us, json_bytes, op_result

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


def _entry(refused: Refused) -> dict:
    first = refused.detail[0]
    more = f" (and {len(refused.detail) - 1} more)" if len(refused.detail) > 1 else ""
    where = f"{_loc(first['loc'])}: " if first["loc"] and first["loc"] != ["body"] else ""
    return _error(first["type"], f"{where}{first['msg']}{more}")


def op_entry(item) -> dict:
    """One op's reply body, or its error entry: the op's own pipeline, without HTTP."""
    if not isinstance(item, dict) or not isinstance(item.get("op"), str):
        return _error("model_type", 'each op must be an object {"op": "quat.multiply", "args": {...}}')
    op, args = item["op"], item.get("args", {})
    entry = OPS.get(op)
    if entry is None:
        return _error("unknown_op", f"unknown op {op!r}; ops are POST paths with '.' for '/', "
                                    f"e.g. 'quat.multiply' (GET /openapi.json lists them)")
    try:
        return op_result(entry, args, loc=())
    except Refused as r:
        return _entry(r)


def results_json(results: list) -> bytes:
    """``{"results": [...]}`` as JSON; an op whose reply overflowed becomes its error entry."""
    try:
        return json_bytes({"results": results})  # one encoding: much faster than 10,000 small ones
    except Refused:  # rare: find the op(s) that overflowed, keep the others
        parts = []
        for r in results:
            try:
                parts.append(json_bytes(r))
            except Refused as refused:
                parts.append(json_bytes(_entry(refused)))
        return b'{"results":[' + b",".join(parts) + b"]}"


def batch_answer(raw: bytes, max_ops: int) -> tuple[int, bytes]:
    """``(status, body)`` of ``POST /batch`` with the JSON body ``raw``: what a worker process runs."""
    # Read by hand rather than through a pydantic envelope model: building 10,000 envelope
    # models would cost as much as running the ops, and a malformed op should fail alone.
    try:
        # pydantic's parser: it refuses JSON nested thousands deep with an error rather than
        # a RecursionError, and it is the faster of the two on a batch (bench/api.py times one). (NaN gets through,
        # to be refused by each op's model like any other non-finite number.)
        body = pydantic_core.from_json(raw)
    except ValueError as exc:
        return _refused(422, "json_invalid", f"the body is not valid JSON: {str(exc)[:200]}", ("body",))
    if not isinstance(body, dict) or "ops" not in body:
        return _refused(422, "missing", 'the body must be an object {"ops": [...]}', ("body", "ops"))
    ops = body["ops"]
    if not isinstance(ops, list):
        return _refused(422, "list_type", "ops must be a list", ("body", "ops"))
    if len(ops) > max_ops:
        return _refused(413, "too_large", f"a batch holds at most {max_ops} ops, got {len(ops)}; "
                                          f"split it into several requests", ("body", "ops"))
    return 200, results_json([op_entry(item) for item in ops])


def _refused(status, type_, msg, loc) -> tuple[int, bytes]:
    return status, Refused.one(status, msg, type_, loc).body()


_OPS_DOC = ", ".join(sorted(OPS))
_MAX_OPS = f"{Settings.max_batch_ops:,}"


_BATCH_DOC = f"""Run up to max_batch_ops ({_MAX_OPS} by default) ops in order. ``op`` is the path of a
    POST endpoint under ``/quat``, ``/rbt``, ``/interpolate``, ``/motion`` or ``/arcball`` with
    ``.`` for ``/``; ``args`` is its body. Each result is that endpoint's whole reply, or
    ``{{error: {{type, msg}}}}`` with ``type`` ``unknown_op``, a schema error's type (``missing``,
    ``finite_number``...) or a domain type (``zero_norm``...). Each op goes through its
    endpoint's own pipeline (model, handler, checks) without HTTP in between; a large batch
    runs in a worker process (503 with Retry-After when they are all busy)."""


@router.post("/batch", response_model=BatchReply, summary="many operations in one request",
             description=inspect.cleandoc(_BATCH_DOC),
             openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": {
                 "type": "object", "required": ["ops"], "examples": [EXAMPLE],
                 "properties": {"ops": {"type": "array",
                                        "description": f"up to max_batch_ops ({_MAX_OPS} by default) ops "
                                                       f"(413 beyond)",
                                        "items": {"type": "object", "required": ["op"], "properties": {
                                            "op": {"type": "string", "description": "one of " + _OPS_DOC},
                                            "args": {"type": "object",
                                                     "description": "that endpoint's request body"}}}}}}}}}},
             responses={413: {"description": f"more ops than max_batch_ops ({_MAX_OPS} by default)"},
                        503: {"description": "the worker pool is full (with Retry-After)"},
                        200: {"content": {"application/json": {"example": {"results": [
                            {"result": [0.0, 1.0, 0.0, 0.0]},
                            {"error": {"type": "zero_norm", "msg": "q is (nearly) the zero quaternion, ..."}},
                            {"result": [1.0, 2.0, 3.0, 1.0]}]}}}}})
async def batch(request: Request):
    raw = await request.body()
    status, content = await offload(cost_us(raw), batch_answer, raw, request.app.state.settings.max_batch_ops)
    if status != 200:
        log_client_error(request, status, json.loads(content)["detail"])
    return Response(content, status_code=status, media_type="application/json")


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
