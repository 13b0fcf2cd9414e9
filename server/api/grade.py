"""GET /grade/suites, GET /grade/{suite}/cases, POST /grade/{suite}: seeded cases and grading.

An autograder (or a tutorial page) asks for cases, runs the student's code
on each ``input`` and posts the outputs back; the server regenerates the same
cases from ``(suite, seed, n)``, computes the expected outputs with the
endpoint the suite grades, and compares (``compare.py``). One point per case.
``?format=gradescope`` / ``?format=prairielearn`` shape the reply as those
systems' result files.

The open API is an oracle by design (``expected`` in every reply, the caller's
tolerances): ``GraderGate`` below (``quatlab serve --grader-token``) makes a hosted
grader that answers only the token's holder. Student code is graded by
``server/autograde.py``, which never lets it reach a server at all.
"""

from __future__ import annotations

import functools
import hmac
import re
from typing import Any, Literal, Optional

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from ..errors import Refused, error_reply, safe_json
from ..pool import US_PER_CASE
from . import gen
from .compare import grade_case
from .models import Answers, Num
from .pipeline import offload_reply
from .suites import SUITES, Suite

router = APIRouter(prefix="/grade", tags=["grading"])

MAX_SEED = 2 ** 63
MAX_CASES = 1000


class SuiteInfo(BaseModel):
    name: str
    endpoint: str = Field(description="the path graded, relative to /api/v1; each case input is a body for it")
    description: str
    input_schema: dict[str, Any]
    output_schema: dict[str, Any]


class SuitesReply(BaseModel):
    suites: list[SuiteInfo]


class Case(BaseModel):
    id: str
    input: dict[str, Any]


class CasesReply(BaseModel):
    suite: str
    seed: int
    generator: str
    cases: list[Case]


class GradeBody(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "seed": 7, "n": 2, "compare": "rotation", "atol": 1e-6, "rtol": 1e-6,
        "answers": [{"id": "slerp-0", "output": [1, 0, 0, 0]}, {"id": "slerp-1", "output": "not sure"}]}]})
    seed: int = Field(0, ge=0, lt=MAX_SEED, strict=True)
    n: int = Field(10, ge=1, le=MAX_CASES, strict=True)
    answers: Answers = Field(description='[{id, output}, ...]; an unreadable answer fails its case')
    compare: Literal["rotation", "exact"] = "exact"
    atol: Num = Field(1e-6, ge=0)
    rtol: Num = Field(1e-6, ge=0)


class CaseResult(BaseModel):
    id: str
    passed: bool
    expected: Any
    got: Any
    error: Optional[float] = Field(description="angle between rotations in degrees (rotation mode, quaternions "
                                               "and RBTs), else the largest element-wise difference")
    message: str


class GradeReply(BaseModel):
    suite: str
    seed: int
    n: int
    generator: str
    score: int
    max_score: int
    compare: str
    atol: float
    rtol: float
    cases: list[CaseResult]
    notes: list[str]


class GradescopeTest(BaseModel):
    name: str
    score: float
    max_score: float
    output: str


class GradescopeReply(BaseModel):
    score: float
    max_score: float
    output: str
    tests: list[GradescopeTest]


class PrairieLearnTest(BaseModel):
    name: str
    points: float
    max_points: float
    message: str


class PrairieLearnReply(BaseModel):
    gradable: bool
    score: float = Field(ge=0, le=1)
    message: str
    tests: list[PrairieLearnTest]


def _suite(name: str) -> Suite:
    suite = SUITES.get(name)
    if suite is None:
        raise HTTPException(404, f"unknown suite {name!r}; GET /api/v1/grade/suites lists them")
    return suite


def cases(suite: Suite, seed: int, n: int) -> list[dict]:
    return [suite.case(seed, i) for i in range(n)]


@functools.cache  # built on the first request, then reused: the suites are fixed at import
def suites_reply() -> dict:
    return {"suites": [
        {"name": s.name, "endpoint": s.endpoint, "description": s.description,
         "input_schema": s.entry.body.model_json_schema(),
         "output_schema": TypeAdapter(s.entry.reply.model_fields["result"].annotation).json_schema()}
        for s in SUITES.values()]}


_SUITES_EXAMPLE = {"suites": [{"name": "slerp", "endpoint": "/quat/slerp", "description": SUITES["slerp"].description,
                               "input_schema": {"type": "object", "...": "the body schema of /quat/slerp"},
                               "output_schema": {"type": "array", "items": {"type": "number"}}}]}


@router.get("/suites", response_model=SuitesReply, summary="the grading suites",
            responses={200: {"content": {"application/json": {"example": _SUITES_EXAMPLE}}}})
async def list_suites() -> dict:
    """Every suite: its name, the endpoint whose ``result`` it expects, and JSON schemas of a
    case's ``input`` and of the expected output."""
    return suites_reply()


@router.get("/{suite}/cases", response_model=CasesReply, summary="seeded test cases of a suite",
            responses={404: {"description": "unknown suite"}, 200: {"content": {"application/json": {
                "example": {"suite": "slerp", "seed": 7, "generator": gen.GENERATOR,
                            "cases": [SUITES["slerp"].case(7, 0)]}}}}})
async def get_cases(suite: str, seed: int = Query(0, ge=0, lt=MAX_SEED),
                    n: int = Query(10, ge=1, le=MAX_CASES)) -> dict:
    """``n`` cases of ``suite`` for ``seed``: the same on any machine, and the first k of n
    are the k of k. Each ``input`` is a valid body for the suite's endpoint."""
    s = _suite(suite)
    return {"suite": s.name, "seed": seed, "generator": gen.GENERATOR, "cases": cases(s, seed, n)}


def grade(s: Suite, body: GradeBody) -> dict:
    """The full JSON grade of a submission."""
    notes: list[str] = []
    answers: dict[str, Any] = {}
    for k, a in enumerate(body.answers):
        if not isinstance(a, dict) or not isinstance(a.get("id"), str):
            notes.append(f"answer {k} has no string id and was ignored")
            continue
        if a["id"] in answers:
            notes.append(f"id {a['id']!r} is repeated: the first answer counts")
            continue
        answers[a["id"]] = a.get("output")
    results = []
    for case in cases(s, body.seed, body.n):
        expected = s.expected(case["input"])
        answered = case["id"] in answers
        got = answers.pop(case["id"], None)
        verdict = grade_case(s, case["input"], expected, got, body.compare, body.atol, body.rtol, answered)
        results.append({"id": case["id"], "expected": expected, "got": safe_json(got), **verdict})
    notes.extend(f"unknown id {i!r} ignored (ids of this grading are {s.name}-0 to {s.name}-{body.n - 1})"
                 for i in answers)
    return {"suite": s.name, "seed": body.seed, "n": body.n, "generator": gen.GENERATOR,
            "score": sum(r["passed"] for r in results), "max_score": len(results),
            "compare": body.compare, "atol": body.atol, "rtol": body.rtol, "cases": results, "notes": notes}


def _summary(g: dict) -> str:
    line = (f"{g['suite']}: {g['score']} of {g['max_score']} cases passed (seed {g['seed']}, "
            f"compare={g['compare']}, atol={g['atol']:g}, rtol={g['rtol']:g})")
    return "\n".join([line, *g["notes"]])


def _case_text(c: dict) -> str:
    if c["passed"]:
        return c["message"]
    return f"{c['message']}\nexpected: {c['expected']}\ngot: {c['got']}"


def gradescope(g: dict) -> dict:
    return {"score": g["score"], "max_score": g["max_score"], "output": _summary(g),
            "tests": [{"name": f"{g['suite']} {c['id']}", "score": int(c["passed"]), "max_score": 1,
                       "output": _case_text(c)} for c in g["cases"]]}


def prairielearn(g: dict) -> dict:
    return {"gradable": True, "score": g["score"] / g["max_score"], "message": _summary(g),
            "tests": [{"name": f"{g['suite']} {c['id']}", "points": int(c["passed"]), "max_points": 1,
                       "message": _case_text(c)} for c in g["cases"]]}


def _grade_example() -> dict:
    body = GradeBody.model_validate(GradeBody.model_config["json_schema_extra"]["examples"][0])
    return grade(SUITES["slerp"], body)


@router.post("/{suite}", response_model=GradeReply | GradescopeReply | PrairieLearnReply,
             summary="grade a submission",
             responses={404: {"description": "unknown suite"},
                        200: {"content": {"application/json": {"example": _grade_example()}}}})
async def post_grade(suite: str, body: GradeBody,
                     format: Literal["json", "gradescope", "prairielearn"] = "json"):  # noqa: A002
    """Grade ``answers`` to the cases of ``(suite, seed, n)``: one point per case.

    A number passes when ``|got − expected| ≤ atol + rtol·|expected|``. ``exact`` (the default)
    compares every element as it is; ``rotation`` accepts ``q`` or ``−q`` (for an RBT, its ``r``
    up to sign, ``t`` element-wise) and reports the angle between rotations as ``error``. A
    missing or unreadable answer fails its case with a message; unknown and repeated ids are
    named in ``notes``. ``?format=gradescope`` returns a Gradescope results.json,
    ``?format=prairielearn`` a PrairieLearn grader result."""
    _suite(suite)  # an unknown suite is a 404 here, before any work is queued
    return await offload_reply(body.n * US_PER_CASE, grade_reply, suite, body, format)  # a worker process


def grade_reply(suite: str, body: GradeBody, format: str = "json") -> dict:  # noqa: A002
    """The reply of ``POST /grade/{suite}``: a plain function (body in, reply dict out), so it can run
    in a worker process as well as here."""
    g = grade(_suite(suite), body)
    if format == "gradescope":
        return gradescope(g)
    if format == "prairielearn":
        return prairielearn(g)
    return g


# ---------------------------------------------------------------- a hosted grader

#: What stays open to anyone on a hosted grader: nothing here answers a case.
_OPEN = re.compile(r"^/api/v1/(version|grade/suites|grade/[^/]+/cases)$")


class GraderGate:
    """ASGI middleware of ``quatlab serve --grader-token``: the API answers only the token's holder.

    The open API is an oracle by design (every operation answers, ``POST /grade`` returns
    ``expected`` and takes the caller's tolerances): right for lessons and a TA's scripts, wrong
    on a server students can reach while they are graded. With a token, every ``/api/v1``
    request needs ``Authorization: Bearer <token>`` (401 otherwise; a WebSocket is closed 1008)
    except ``GET /version``, ``/grade/suites`` and ``/grade/{suite}/cases``, which answer
    nothing a student could use: the holder (the autograder) alone gets reference answers and
    grades, with the tolerances it sets.
    """

    def __init__(self, app, token: str, prefix: str = "/api/v1"):
        self.app, self.token, self.prefix = app, token.encode(), prefix

    def _allowed(self, scope) -> bool:
        if scope.get("method", "GET") == "GET" and _OPEN.match(scope["path"]):
            return True
        for name, value in scope.get("headers", ()):
            if name == b"authorization":
                scheme, _, given = value.partition(b" ")
                return scheme.lower() == b"bearer" and hmac.compare_digest(given.strip(), self.token)
        return False

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket") or not scope["path"].startswith(self.prefix) \
                or self._allowed(scope):
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            return await send({"type": "websocket.close", "code": 1008})
        refused = Refused.one(401, "this QuatLab server is a hosted grader: reference answers and grading "
                              "need its grader token (Authorization: Bearer <token>)", "unauthorized",
                              ("header", "authorization"), {"WWW-Authenticate": "Bearer"})
        await error_reply(scope, refused)(scope, receive, send)  # the one error shape
