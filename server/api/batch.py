"""POST /batch (many operations in one request) and GET /version.

A batch runs each op exactly as its own endpoint would, without HTTP: the
same pydantic model validates its ``args`` and the same handler computes the
reply (see ``_ops``). Each entry of ``results`` is that endpoint's whole reply
body, or ``{"error": {"type", "msg"}}``; one bad op does not fail the others.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from quat_core.errors import QuatError

from .. import __version__
from ..errors import domain_detail
from . import gen
from ._ops import OPS, call, dumps

router = APIRouter(tags=["batch and meta"])


class BatchOp(BaseModel):
    op: str = Field(description='an endpoint path with "." for "/": "quat.multiply", "rbt.do_m_to_o_wrt_a", "motion"')
    args: dict[str, Any] = Field(default_factory=dict, description="that endpoint's request body")


class BatchBody(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"ops": [
        {"op": "quat.multiply", "args": {"a": [1, 0, 0, 0], "b": [0, 1, 0, 0]}},
        {"op": "quat.inverse", "args": {"q": [0, 0, 0, 0]}},
        {"op": "rbt.apply", "args": {"a": {"t": [1, 2, 3], "r": [1, 0, 0, 0]}, "v": [0, 0, 0, 1]}},
    ]}]})
    ops: list[BatchOp] = Field(description="up to 10,000 ops (413 beyond)")


class BatchReply(BaseModel):
    results: list[dict[str, Any]] = Field(description="in order: each op's reply body, or {error: {type, msg}}")


def _loc(loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "args"


def _error(type_: str, msg: str) -> str:
    return dumps({"error": {"type": type_, "msg": msg}}).decode()


def run_one(op: str, args: dict) -> str:
    """One op's reply (or error entry), already rendered as JSON text."""
    entry = OPS.get(op)
    if entry is None:
        return _error("unknown_op", f"unknown op {op!r}; ops are POST paths with '.' for '/', "
                                    f"e.g. 'quat.multiply' (GET /openapi.json lists them)")
    try:
        body = entry.body.model_validate(args)
        return dumps(call(entry.handler, body)).decode()
    except ValidationError as exc:
        errors = exc.errors(include_url=False, include_input=False)
        first = errors[0]
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        return _error(first["type"], f"{_loc(first['loc'])}: {first['msg']}{more}")
    except QuatError as exc:
        d = domain_detail(exc)
        return _error(d["type"], d["msg"])


@router.post("/batch", response_model=BatchReply, summary="many operations in one request",
             responses={413: {"description": "more ops than the server's limit (10,000 by default)"},
                        200: {"content": {"application/json": {"example": {"results": [
                            {"result": [0.0, 1.0, 0.0, 0.0]},
                            {"error": {"type": "zero_norm", "msg": "q is (nearly) the zero quaternion, ..."}},
                            {"result": [1.0, 2.0, 3.0, 1.0]}]}}}}})
async def batch(body: BatchBody, request: Request):
    """Run up to 10,000 ops in order. ``op`` is the path of a POST endpoint under ``/quat``,
    ``/rbt``, ``/interpolate``, ``/motion`` or ``/arcball`` with ``.`` for ``/``; ``args`` is its body.
    Each result is that endpoint's whole reply, or ``{error: {type, msg}}`` with ``type``
    ``unknown_op``, a schema error's type (``missing``, ``finite_number``...) or a domain
    type (``zero_norm``...)."""
    limit = request.app.state.settings.max_batch_ops
    if len(body.ops) > limit:
        return JSONResponse({"detail": [{"loc": ["body", "ops"], "type": "too_large",
                                         "msg": f"a batch holds at most {limit} ops, got {len(body.ops)}; "
                                                f"split it into several requests"}]}, status_code=413)
    parts = [run_one(o.op, o.args) for o in body.ops]
    return Response('{"results":[' + ",".join(parts) + "]}", media_type="application/json")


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
