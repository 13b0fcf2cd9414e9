"""POST /render and /render/interpolation: scene state (or two rotations) in, an image out.

Thin, as every router: validate, hand the renderer a draw list, send the
bytes. Sizes are checked here against the settings (16 to
``settings.max_image_side`` a side: smaller is a 422 a student can fix, larger
a 413). Without EGL, or with the queue full, the answer is a 503 that says why
(and, for a full queue, a ``Retry-After``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field, Strict

from quat_core import scene as S
from quat_core.errors import QuatError
from quat_core.interpolation import METHODS

from ..api.models import Num
from ..api.scene import State  # the API's scene-state model: /render refuses a bad state as /scene/drag does
from ..errors import Refused
from .drawlist import MIN_SIDE
from .encode import MEDIA_TYPES
from .service import HTTP_BACKLOG, RenderBusy, RenderUnavailable

router = APIRouter(tags=["rendering"])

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


def _unprocessable(loc, msg, type_):
    return RequestValidationError([{"loc": ("body", *loc), "msg": msg, "type": type_}])


def _check_sizes(request: Request, width: int, height: int, panels: int = 1):
    """None if the size is fine, else the 413 reply (the 422s are raised)."""
    max_side = request.app.state.settings.max_image_side
    for name, v in (("width", width), ("height", height)):
        if v < MIN_SIDE:
            raise _unprocessable((name,), f"{name} must be at least {MIN_SIDE} pixels, got {v}", "out_of_range")
    if width > max_side or height > max_side:
        return Refused.one(413, f"images are at most {max_side} pixels a side; asked for {width}x{height}",
                           "too_large", ("body", "width" if width > max_side else "height")).response()
    if width // panels < MIN_SIDE:
        raise _unprocessable(("width",), f"{panels} panels need a width of at least {MIN_SIDE * panels} "
                                         f"pixels ({MIN_SIDE} each), got {width}", "out_of_range")
    return None


def _client(request: Request):
    """The renderer's fair-share key of an HTTP request: its remote host. All of one host's
    requests take one turn between the live views' turns, however many it sends."""
    return ("http", request.client.host if request.client else None)


def _unavailable(exc: RenderUnavailable) -> JSONResponse:
    refused = Refused.one(503, exc.reason, "unavailable")
    body = {"detail": refused.detail}
    if exc.install:
        body["install"] = exc.install
    return JSONResponse(body, status_code=503)


def _busy(exc: RenderBusy) -> JSONResponse:
    return Refused.one(503, f"{exc.reason}; retry in {exc.retry_after} s", "busy",
                       headers={"Retry-After": str(exc.retry_after)}).response()


_ERROR = {"$ref": "#/components/schemas/HTTPValidationError"}  # the one error shape: {"detail": [...]}
_IMAGE_RESPONSES = {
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


@router.post("/render", response_class=Response, responses=_IMAGE_RESPONSES,
             summary="Render the scene: ground, two cubes, the arcball, seen from the eye")
async def render(body: RenderBody, request: Request):
    """The course's "Hello World 3D" scene for a scene state, from its eye, as PNG or JPEG.

    The sky camera (or a cube, when it is the eye) looks with the course's projection
    (60-degree vertical field of view, widened in a portrait image so the horizontal
    one stays 60); each cube is drawn with the modelview matrix ``E^-1 O``. The same
    body gives the same PNG bytes on the same machine.
    """
    too_large = _check_sizes(request, body.width, body.height)
    if too_large is not None:
        return too_large
    try:
        state = body.state.to_core()
    except QuatError as exc:
        raise _unprocessable(("state",), str(exc), exc.type) from None
    try:
        data = await request.app.state.renderer.render(state, body.width, body.height, fmt=body.format,
                                                       quality=body.quality, msaa=body.msaa,
                                                       client=_client(request), backlog=HTTP_BACKLOG)
    except RenderUnavailable as exc:
        return _unavailable(exc)
    except RenderBusy as exc:
        return _busy(exc)
    return Response(data, media_type=MEDIA_TYPES[body.format])


@router.post("/render/interpolation", response_class=Response, responses=_IMAGE_RESPONSES,
             summary="Render one labelled panel per interpolation method")
async def render_interpolation(body: InterpolationBody, request: Request):
    """Panels left to right in the order of ``methods``, each the cube under that method's
    3x3 matrix ``R_alpha`` between ``r0`` and ``r1``, drawn as it is: the matrix-lerp
    squash (at alpha = 0.5 towards a 180-degree turn the cube flattens to a segment)
    is shown, not repaired. Each label gives the method and the matrix's determinant.
    """
    too_large = _check_sizes(request, body.width, body.height, len(body.methods))
    if too_large is not None:
        return too_large
    renderer = request.app.state.renderer
    try:
        data = await renderer.render_interpolation(body.r0, body.r1, body.alpha, body.methods,
                                                   body.width, body.height, fmt=body.format,
                                                   quality=body.quality, client=_client(request),
                                                   backlog=HTTP_BACKLOG)
    except QuatError as exc:
        raise _unprocessable(_loc_of(exc), str(exc), exc.type) from None
    except (ArithmeticError, ValueError):  # alpha of 1e308: the methods' arithmetic overflows
        raise _unprocessable(("alpha",), "alpha is too large to interpolate with (the arithmetic "
                             "overflowed); use a moderate alpha, e.g. between -10 and 10", "out_of_range") from None
    except RenderUnavailable as exc:
        return _unavailable(exc)
    except RenderBusy as exc:
        return _busy(exc)
    return Response(data, media_type=MEDIA_TYPES[body.format])


def _loc_of(exc: QuatError) -> tuple:
    """The field a quat_core message names first ("r0", "r1", "alpha"), for the 422's loc."""
    msg = str(exc)
    for name in ("r0", "r1", "alpha"):
        if msg.startswith(name) or f" {name}" in msg[:40]:
            return (name,)
    return ()


