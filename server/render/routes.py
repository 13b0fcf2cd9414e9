"""POST /render and /render/interpolation: scene state (or two rotations) in, an image out.

Thin, as every router: validate, hand the renderer a draw list, send the
bytes. Sizes are checked here against the settings (16 to
``settings.max_image_side`` a side: smaller is a 422 a student can fix, larger
a 413), each refusal raised as a ``Refused``. Without EGL, or with the queue
full, the renderer's exception becomes a 503 that says why (and, for a full
queue, a ``Retry-After``): ``errors.render_refusal``, for every route at once.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, Strict

from quat_core import scene as S
from quat_core.errors import QuatError
from quat_core.interpolation import METHODS, interpolate

from ..api.models import Num
from ..api.scene import State  # the API's scene-state model: /render refuses a bad state as /scene/drag does
from ..errors import Refused
from .drawlist import MIN_SIDE
from .encode import MEDIA_TYPES
from .service import HTTP_BACKLOG

router = APIRouter(tags=["rendering"])

IDENTITY = (1.0, 0.0, 0.0, 0.0)
#: Most panels in one interpolation image.
MAX_PANELS = 8

Side = Annotated[int, Strict(), Field(description=f"pixels, {MIN_SIDE} to max_image_side (2048 by default)")]
Quat = Annotated[list[Num], Field(min_length=4, max_length=4, description="unit quaternion [w, x, y, z]")]
Quality = Annotated[int, Strict(), Field(ge=1, le=100, description="JPEG quality, 1 to 100")]

_DEFAULT_STATE = S.state_to_dict(S.default_state())


class RenderBody(BaseModel):
    model_config = ConfigDict(extra="ignore", json_schema_extra={"examples": [
        {"state": _DEFAULT_STATE, "width": 640, "height": 480, "format": "png"}]})
    state: State = Field(description="the scene state object (GET /scene/default gives one)")
    width: Side
    height: Side
    format: Literal["png", "jpeg"] = "png"
    quality: Quality = 85
    msaa: bool = Field(True, description="4x anti-aliasing (an extension; off is faster, for moving views)")


class InterpolationBody(BaseModel):
    model_config = ConfigDict(extra="ignore", json_schema_extra={"examples": [
        {"r0": [1, 0, 0, 0], "r1": [0, 0, 0, 1], "alpha": 0.5,
         "methods": ["matrix_lerp", "euler_xyz", "slerp", "lerp"], "width": 960, "height": 240}]})
    r0: Quat
    r1: Quat
    alpha: Num
    methods: Annotated[list[Literal[METHODS]], Field(min_length=1, max_length=MAX_PANELS)]  # type: ignore[valid-type]
    width: Side
    height: Side
    format: Literal["png", "jpeg"] = "png"
    quality: Quality = 85


def out_of_range(loc: tuple, msg: str) -> Refused:
    """The 422 of a size (or number) a student can fix, at ``loc`` in the body."""
    return Refused.one(422, msg, "out_of_range", ("body", *loc))


def check_sizes(request: Request, width: int, height: int, panels: int = 1) -> None:
    """Refuse a side under MIN_SIDE (or a panel narrower than it: 422) or over max_image_side (413)."""
    max_side = request.app.state.settings.max_image_side
    for name, v in (("width", width), ("height", height)):
        if v < MIN_SIDE:
            raise out_of_range((name,), f"{name} must be at least {MIN_SIDE} pixels, got {v}")
    if width > max_side or height > max_side:
        raise Refused.one(413, f"images are at most {max_side} pixels a side; asked for {width}x{height}",
                          "too_large", ("body", "width" if width > max_side else "height"))
    if width // panels < MIN_SIDE:
        raise out_of_range(("width",), f"{panels} panels need a width of at least {MIN_SIDE * panels} "
                                    f"pixels ({MIN_SIDE} each), got {width}")


def render_client(request: Request):
    """The renderer's fair-share key of an HTTP request: its remote host. All of one host's
    requests take one turn between the live views' turns, however many it sends."""
    return ("http", request.client.host if request.client else None)


_ERROR = {"$ref": "#/components/schemas/HTTPValidationError"}  # the one error shape: {"detail": [...]}
IMAGE_RESPONSES = {
    200: {"content": {"image/png": {}, "image/jpeg": {}}, "description": "the image"},
    413: {"description": "an image side larger than max_image_side",
          "content": {"application/json": {"schema": _ERROR}}},
    503: {"description": "rendering unavailable (no EGL: `install` names the packages) or busy "
                         "(with a Retry-After header)",
          "content": {"application/json": {"schema": {
              "type": "object", "required": ["detail"],
              "properties": {"detail": {"type": "array", "items": {"$ref": "#/components/schemas/ValidationError"}},
                             "install": {"type": "string"}}}}}},
}


@router.post("/render", response_class=Response, responses=IMAGE_RESPONSES,
             summary="Render the scene: ground, two cubes, the arcball, seen from the eye")
async def render(body: RenderBody, request: Request):
    """The course's "Hello World 3D" scene for a scene state, from its eye, as PNG or JPEG.

    The sky camera (or a cube, when it is the eye) looks with the course's projection
    (60-degree vertical field of view, widened in a portrait image so the horizontal
    one stays 60); each cube is drawn with the modelview matrix ``E^-1 O``. The same
    body gives the same PNG bytes on the same machine.
    """
    check_sizes(request, body.width, body.height)
    try:
        state = body.state.to_core()
    except QuatError as exc:
        raise Refused.domain(exc, ("body", "state")) from None
    data = await request.app.state.renderer.render(state, body.width, body.height, fmt=body.format,
                                                   quality=body.quality, msaa=body.msaa,
                                                   client=render_client(request), backlog=HTTP_BACKLOG)
    return Response(data, media_type=MEDIA_TYPES[body.format])


@router.post("/render/interpolation", response_class=Response, responses=IMAGE_RESPONSES,
             summary="Render one labelled panel per interpolation method")
async def render_interpolation(body: InterpolationBody, request: Request):
    """Panels left to right in the order of ``methods``, each the cube under that method's
    3x3 matrix ``R_alpha`` between ``r0`` and ``r1``, drawn as it is: the matrix-lerp
    squash (at alpha = 0.5 towards a 180-degree turn the cube flattens to a segment)
    is shown, not repaired. Each label gives the method and the matrix's determinant.
    """
    check_sizes(request, body.width, body.height, len(body.methods))
    # Each end on its own, with the other the identity: a bad one is refused at its own field,
    # in quat_core's words. Whatever quat_core refuses after that is alpha's doing.
    for name, ends in (("r0", (body.r0, IDENTITY)), ("r1", (IDENTITY, body.r1))):
        try:
            interpolate(*ends, 0.0, "lerp")
        except QuatError as exc:
            raise Refused.domain(exc, ("body", name)) from None
    renderer = request.app.state.renderer
    try:
        data = await renderer.render_interpolation(body.r0, body.r1, body.alpha, body.methods,
                                                   body.width, body.height, fmt=body.format,
                                                   quality=body.quality, client=render_client(request),
                                                   backlog=HTTP_BACKLOG)
    except QuatError as exc:
        raise Refused.domain(exc, ("body", "alpha")) from None
    except (ArithmeticError, ValueError):  # alpha of 1e308: the methods' arithmetic overflows
        raise out_of_range(("alpha",), "alpha is too large to interpolate with (the arithmetic overflowed); "
                                    "use a moderate alpha, e.g. between -10 and 10") from None
    return Response(data, media_type=MEDIA_TYPES[body.format])
