"""POST /render/lesson: the lessons' pictures of their formulas, drawn by the renderer.

A lesson sends what its sliders produced (quaternions the server computed):
cubes (solid, a keyframe's wire, an in-between's ghost), the axis k̂ as an
arrow with the angle as an arc about it, vectors as arrows, in one to four
labelled panels side by side (the long way and the short way). The cost is
known before anything runs: at most 4 panels of 16 cubes, 4 vectors and an
arc of at most 720° (96 dots), sizes checked as for POST /render, and the
job goes through the same RenderService queue, so its fairness and its 503s
apply to the lessons too.
"""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from quat_core.errors import QuatError

from ..api.models import Num
from .drawlist import lesson_frame, lesson_labels
from .encode import MEDIA_TYPES
from ..errors import Refused
from .routes import IMAGE_RESPONSES, Quality, Quat, Side, check_sizes, out_of_range, render_client
from .service import HTTP_BACKLOG

router = APIRouter(tags=["rendering"])

MAX_PANELS = 4
MAX_CUBES = 16
MAX_VECTORS = 4
#: The largest angle an arc draws (the lessons' sliders reach ±720°).
MAX_ARC_DEG = 720.0

Vec3 = Annotated[list[Num], Field(min_length=3, max_length=3)]


class LessonCube(BaseModel):
    model_config = ConfigDict(extra="forbid")
    r: Quat
    t: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0],
                    description="position, each coordinate within ±10")
    style: Literal["solid", "keyframe", "ghost"] = "solid"


class LessonPanel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    label: Annotated[str, Field(max_length=48)] = ""
    cubes: Annotated[list[LessonCube], Field(max_length=MAX_CUBES)] = []
    axis: Optional[Vec3] = Field(None, description="the rotation axis, drawn as an arrow from the origin")
    angle_deg: Optional[Annotated[float, Field(ge=-MAX_ARC_DEG, le=MAX_ARC_DEG)]] = Field(
        None, description="the angle about the axis, drawn as an arc (a spiral past 360°)")
    vectors: Annotated[list[Vec3], Field(max_length=MAX_VECTORS)] = []


class LessonViewBody(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"panels": [{"label": "60° about z", "cubes": [{"r": [0.866, 0, 0, 0.5]}], "axis": [0, 0, 1],
                     "angle_deg": 60}], "width": 480, "height": 360}]})
    panels: Annotated[list[LessonPanel], Field(min_length=1, max_length=MAX_PANELS)]
    width: Side
    height: Side
    format: Literal["png", "jpeg"] = "png"
    quality: Quality = 85


def _check(body: LessonViewBody) -> list:
    """The panels as plain dicts; a position too far out or a vector too long is a 422."""
    panels = [p.model_dump() for p in body.panels]
    for i, p in enumerate(panels):
        for j, c in enumerate(p["cubes"]):
            if max(abs(x) for x in c["t"]) > 10:
                raise out_of_range(("panels", i, "cubes", j, "t"), "each coordinate of t must be within ±10")
        for j, v in enumerate(p["vectors"]):
            if max(abs(x) for x in v) > 6:
                raise out_of_range(("panels", i, "vectors", j), "each coordinate of a vector must be within ±6")
    return panels


@router.post("/render/lesson", response_class=Response, responses=IMAGE_RESPONSES,
             summary="Render a lesson's picture: cubes, the axis as an arrow, the angle as an arc")
async def render_lesson(body: LessonViewBody, request: Request):
    """Panels left to right, each seen from the interpolation panels' camera (moved back as
    far as the cubes need): solid cubes lit with one colour per face, keyframes and
    in-betweens as wire cubes, the axis as an orange arrow and the angle as orange dots
    about it (right-handed, from a fixed start), vectors as arrows."""
    check_sizes(request, body.width, body.height, len(body.panels))
    panels = _check(body)
    try:
        frame = lesson_frame(panels, body.width, body.height)
    except QuatError as exc:
        raise Refused.domain(exc, ("body", "panels")) from None
    data = await request.app.state.renderer.render_frame(
        frame, fmt=body.format, quality=body.quality, client=render_client(request),
        labels=lesson_labels(frame, panels), backlog=HTTP_BACKLOG)
    return Response(data, media_type=MEDIA_TYPES[body.format])
