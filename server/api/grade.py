"""GET /grade/suites, GET /grade/{suite}/cases, POST /grade/{suite}: seeded cases and grading.

An autograder (or a tutorial page) asks for cases, runs the student's code
on each ``input`` and posts the outputs back; the server regenerates the same
cases from ``(suite, seed, n)``, computes the expected outputs with the
endpoint the suite grades, and compares (``compare.py``). One point per case.
``?format=gradescope`` / ``?format=prairielearn`` shape the reply as those
systems' result files.
"""

from __future__ import annotations

import functools
from typing import Any, Literal, Optional

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from ..errors import safe_json
from . import gen
from .compare import grade_case
from .models import Num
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
    answers: list[Any] = Field(description='[{id, output}, ...]; an unreadable answer fails its case')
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
    g = grade(_suite(suite), body)
    if format == "gradescope":
        return gradescope(g)
    if format == "prairielearn":
        return prairielearn(g)
    return g
