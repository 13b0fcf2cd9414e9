"""What an operation is, and the one list that registers them all.

An operation is a plain function ``handler(body) -> dict``: it takes the parsed
pydantic body, calls ``quat_core`` and returns the reply body. The
:func:`operation` decorator only describes it (path, request and reply models,
summary) and turns it into an :class:`Op`; nothing is registered by importing a
module. :func:`register` takes the one explicit list of operations
(``server/api/__init__.py``) and fills :data:`ROUTES` (by path, for HTTP) and
:data:`OPS` (by name, for ``/batch``); ``server/api/pipeline.py`` serves them.
"""

from __future__ import annotations

import inspect
import functools
from dataclasses import dataclass
from typing import Callable

from pydantic import BaseModel


@dataclass(frozen=True)
class Op:
    path: str  #: under /api/v1, e.g. "/quat/multiply"
    body: type[BaseModel]
    reply: type[BaseModel]
    handler: Callable[[BaseModel], dict]
    summary: str
    tag: str
    batch: bool = True  #: whether /batch may run it

    @property
    def name(self) -> str:
        """The /batch name: the path with "." for "/" ("quat.multiply", "motion")."""
        return self.path.strip("/").replace("/", ".")

    @property
    def example(self) -> dict:
        return self.body.model_config["json_schema_extra"]["examples"][0]

    @functools.cached_property
    def example_reply(self) -> dict:
        """The handler's own answer to the example, as JSON carries it."""
        from .pipeline import example_reply  # the pipeline imports this module

        return example_reply(self)

    @property
    def description(self) -> str:
        return inspect.cleandoc(self.handler.__doc__ or "")


#: Every batchable operation by name ("quat.multiply", "rbt.do_m_to_o_wrt_a", "motion").
OPS: dict[str, Op] = {}
#: Every operation (batchable or not) by its path under /api/v1 ("/quat/multiply", "/scene/drag").
ROUTES: dict[str, Op] = {}


def operation(path: str, body: type[BaseModel], reply: type[BaseModel], *, summary: str, tag: str,
              batch: bool = True):
    """Describe ``handler`` as the operation ``POST path`` (batchable unless ``batch=False``)."""

    def describe(handler) -> Op:
        return Op(path, body, reply, handler, summary, tag, batch)

    return describe


def register(operations) -> None:
    """Make ``operations`` the API's: by path in ROUTES, the batchable ones by name in OPS."""
    for op in operations:
        if op.path in ROUTES:
            raise ValueError(f"operation {op.path} registered twice")
        ROUTES[op.path] = op
        if op.batch:
            OPS[op.name] = op
