"""POST /keyframes/sample and /keyframes/render: the course's keyframe animator (asst5/asst6).

``/keyframes/sample`` is the contract's: every object's frame at each time ``t`` of
the playback, by ``linear`` or ``catmull_rom`` (and, as an extension, the bad ideas
``euler_xyz`` and ``matrix_lerp``, for the demonstration). ``/keyframes/render``
draws a whole playback of the live view's scene (RBTs in the order sky, cube 1,
cube 2) as an animated WebP or GIF. The math is ``quat_core.keyframes``; these
routes only bound the cost, parse and shape.

Cost, known before anything runs: a sample request holds at most MAX_KEYFRAMES
keyframes of MAX_RBTS RBTs (MAX_KEYFRAME_RBTS in all) and MAX_TIMES times, and at
most MAX_SAMPLES (time, RBT) pairs, a matrix_lerp one counting three (one vectorized
numpy pass; building the reply's JSON costs more); past those it is a 422 that says
the limit. A render holds at most MAX_FRAMES frames and MAX_ANIMATION_PIXELS
pixels over all frames (413 beyond), and at most MAX_RENDERS run at once per
process (503 with Retry-After beyond). Its frames go through the render service's
fair queue like any HTTP render, and the animation is encoded off the event loop.
"""

from __future__ import annotations

import asyncio
import dataclasses
import io
from typing import Annotated, Literal, Optional

from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, Strict

from quat_core import keyframes as K
from quat_core import rbt as R
from quat_core import scene as S
from quat_core.errors import OutOfRangeError, QuatError

from ..errors import Refused
from ..render import drawlist
from ..render.routes import render_client
from ..render.service import HTTP_BACKLOG
from ._ops import operation
from .models import Body, MatrixOut, Num, Rbt, RbtOut, ex

router = APIRouter(prefix="/keyframes", tags=["keyframes"])

#: Most keyframes in one request (the page's animator holds at most as many).
MAX_KEYFRAMES = 256
#: Most RBTs in one keyframe (the live view has 3: sky, cube 1, cube 2).
MAX_RBTS = 16
#: Most RBTs over all keyframes of one request (256 keyframes of the live view's 3 is 768).
MAX_KEYFRAME_RBTS = 1024
#: Most times in one sample request (ten seconds of one segment at 60 fps is 601).
MAX_TIMES = 2048
#: Most (time, RBT) pairs in one sample request: tens of milliseconds at most, mostly building the JSON.
MAX_SAMPLES = 2048
#: The live view's objects, in the order a keyframe lists them (the course's file format too).
OBJECTS = ("sky", "cube1", "cube2")
#: Render limits: frames of one animation, pixels over all of them, renders at once per process.
MAX_FRAMES = 900
MAX_ANIMATION_PIXELS = 50_000_000
MAX_ANIMATION_SIDE = 1024
MAX_RENDERS = 2
#: Frames handed to the renderer at once (so the GL thread draws one while another is encoded).
RENDER_WINDOW = 8
RETRY_AFTER_S = 2

Method = Literal["linear", "catmull_rom", "euler_xyz", "matrix_lerp"]
Keyframe = Annotated[list[Rbt], Field(min_length=1, max_length=MAX_RBTS)]
Keyframes = Annotated[list[Keyframe], Field(max_length=MAX_KEYFRAMES, description=(
    "keyframes k_0 ... k_{m-1} (m >= 4), each a list of RBTs, one per object, the same count in each"))]


def _rbt(t, r=(1, 0, 0, 0)) -> dict:
    return {"t": [float(c) for c in t], "r": [float(c) for c in r]}


# The worked example: a still object, and one that slides along x turning 45 degrees about z
# per keyframe (the half-angle cosines and sines of 0, 45, 90 and 135 degrees).
_HALF_TURNS = [(1, 0), (0.9238795325112867, 0.3826834323650898), (0.7071067811865476, 0.7071067811865476),
               (0.3826834323650898, 0.9238795325112867)]
_EXAMPLE_KEYFRAMES = [[_rbt((0, 0, 0)), _rbt((x, 0, 0), (c, 0, 0, s))] for x, (c, s) in enumerate(_HALF_TURNS)]


class SampleBody(Body):
    model_config = ex({"keyframes": _EXAMPLE_KEYFRAMES, "method": "catmull_rom", "t": [1, 1.5, 2]})
    keyframes: Keyframes
    method: Method = Field(description="linear (lerp t, slerp r) or catmull_rom (the course's); the bad "
                                       "ideas euler_xyz and matrix_lerp are extensions, for demonstration")
    t: Annotated[list[Num], Field(min_length=1, max_length=MAX_TIMES,
                                  description="times in [1, m - 2]: t = i + alpha is alpha of the way "
                                              "from k_i to k_{i+1}")]


class SampleReply(BaseModel):
    result: list[list[RbtOut]] = Field(description="per time, every object's RBT (for matrix_lerp: the "
                                                   "linear method's, the rigid motion it fails to be)")
    matrices: Optional[list[list[MatrixOut]]] = Field(
        None, description="matrix_lerp only: per time, every object's 4x4 matrix (1 − α) M_i + α M_{i+1}, "
                          "never repaired (it is not a rigid motion)")


def _keyframe_pairs(keyframes) -> list:
    return [[k.pair() for k in frame] for frame in keyframes]


#: What one (time, RBT) sample costs, by method: a matrix_lerp sample also carries a 4x4 in the reply.
WEIGHT = {"matrix_lerp": 3}


def _check_cost(keyframes: int, times: int, rbts: int, method: str) -> None:
    if keyframes * rbts > MAX_KEYFRAME_RBTS:
        raise OutOfRangeError(f"{keyframes} keyframes x {rbts} RBTs is {keyframes * rbts} RBTs; one request "
                              f"holds at most {MAX_KEYFRAME_RBTS}")
    weight = WEIGHT.get(method, 1)
    if times * rbts * weight > MAX_SAMPLES:
        what = f"{times} times x {rbts} RBTs" + (f" x {weight} (a {method} sample counts {weight})" if weight > 1 else "")
        raise OutOfRangeError(f"{what} is {times * rbts * weight} samples; one request computes at most "
                              f"{MAX_SAMPLES}: split the times over several requests")


@operation("/keyframes/sample", SampleBody, SampleReply, summary="the animator's frames at times t",
           tag="keyframes", batch=False)
def sample(body: SampleBody) -> dict:
    """Every object's RBT at each time ``t`` in ``[1, m − 2]`` (playback runs from ``k_1`` to
    ``k_{m−2}``; the first and last keyframes are control points only). At ``t = i + α``:
    ``linear`` is ``lerp(k_i, k_{i+1}, α)`` (lerp on ``t``, slerp on ``r``); ``catmull_rom`` the
    course's Catmull-Rom of ``k_{i−1} … k_{i+2}``: ``d = c₁ + (c₂ − c₀)/6``, ``e = c₂ − (c₃ − c₁)/6``
    and ``d = pow(cn(q₂ q₀⁻¹), 1/6) q₁``, ``e = pow(cn(q₃ q₁⁻¹), 1/6)⁻¹ q₂``, then de Casteljau
    with slerp. Fewer than 4 keyframes, uneven keyframes or a ``t`` outside the range: 422."""
    _check_cost(len(body.keyframes), len(body.t), len(body.keyframes[0]) if body.keyframes else 0, body.method)
    keyframes = _keyframe_pairs(body.keyframes)
    frames = K.sample_arrays(keyframes, body.t, body.method)
    ts, rs = frames.t.tolist(), frames.r.tolist()
    reply = {"result": [[{"t": t, "r": r} for t, r in zip(trow, rrow)] for trow, rrow in zip(ts, rs)]}
    if body.method == "matrix_lerp":
        reply["matrices"] = K.matrices(keyframes, body.t, "matrix_lerp").tolist()
    return reply


# ---------------------------------------------------------------- /keyframes/render

Side = Annotated[int, Strict(), Field(description=f"pixels, {drawlist.MIN_SIDE} to {MAX_ANIMATION_SIDE}")]


class RenderBody(BaseModel):
    model_config = ConfigDict(extra="ignore", json_schema_extra={"examples": [{
        "keyframes": [[_rbt((0, 0.25, 4)), _rbt((-1 + 0.5 * x, 0, 0)), _rbt((1, 0, 0), (c, s, 0, 0))]
                      for x, (c, s) in enumerate(_HALF_TURNS)],
        "method": "catmull_rom", "ms_between": 2000, "fps": 30, "width": 320, "height": 240}]})
    keyframes: Annotated[list[Annotated[list[Rbt], Field(min_length=3, max_length=3)]],
                         Field(max_length=MAX_KEYFRAMES, description="m >= 4 keyframes of the live view's scene, "
                                                                     "each [sky, cube1, cube2]")]
    method: Method = "catmull_rom"
    ms_between: Annotated[int, Strict(), Field(ge=100, le=10_000, description="ms from keyframe to keyframe")] = 2000
    fps: Annotated[int, Strict(), Field(ge=1, le=60)] = 30
    width: Side = 320
    height: Side = 240
    eye: Literal["sky", "cube1", "cube2"] = "sky"
    format: Literal["webp", "gif"] = "webp"


def _too_large(msg: str) -> Refused:
    return Refused.one(413, msg, "too_large", ("body",))


def _error(status: int, msg: str, type_: str, headers=None) -> Refused:
    return Refused.one(status, msg, type_, ("body",), headers)


def _scene_states(body: RenderBody, times):
    """(states, models per frame or None) of the playback at ``times``."""
    keyframes = _keyframe_pairs(body.keyframes)
    frames = K.sample_arrays(keyframes, times, body.method)
    base = dataclasses.replace(S.default_state(), eye=body.eye, arcball=False)
    states = [dataclasses.replace(base, **{name: R.RigTForm(tuple(t[j].tolist()), tuple(r[j].tolist()))
                                           for j, name in enumerate(OBJECTS)})
              for t, r in zip(frames.t, frames.r)]
    models = None
    if body.method == "matrix_lerp":  # the cubes drawn with their lerped matrices (the camera stays rigid)
        mats = K.matrices(keyframes, times, "matrix_lerp")
        models = [{"cube1": m[1], "cube2": m[2]} for m in mats]
    return states, models


def _encode(frames: list, width: int, height: int, fps: int, fmt: str) -> bytes:
    from PIL import Image

    images = [Image.frombytes("RGB", (width, height), f) for f in frames]
    out = io.BytesIO()
    options = {"quality": 80, "method": 0} if fmt == "webp" else {"optimize": False}
    images[0].save(out, fmt.upper(), save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, **options)
    return out.getvalue()


_MEDIA = {"webp": "image/webp", "gif": "image/gif"}


@router.post("/render", response_class=Response, summary="a playback of the animator as an animated WebP or GIF",
             responses={200: {"content": {"image/webp": {}, "image/gif": {}}},
                        413: {"description": "more frames or pixels than the limits"},
                        503: {"description": "rendering unavailable or busy (Retry-After)"}})
async def render(body: RenderBody, request: Request):
    """The live view's scene played from ``k_1`` to ``k_{m−2}`` as the course's animator plays it,
    ``ms_between`` ms from keyframe to keyframe, at ``fps`` frames a second, seen from ``eye``.
    Each keyframe lists the RBTs of the sky camera, cube 1 and cube 2, in that order. With
    ``matrix_lerp`` the cubes are drawn with their lerped (squashed) matrices and the camera
    follows the linear method (a camera must stay rigid to be looked through).
    Limits: at most 900 frames, 50 million pixels over all frames (413), two renders at once (503)."""
    m = len(body.keyframes)
    if m < K.MIN_KEYFRAMES:
        raise _error(422, f"an animation needs at least {K.MIN_KEYFRAMES} keyframes (the first and last are "
                           f"control points only), got {m}", "out_of_range")
    max_side = min(MAX_ANIMATION_SIDE, request.app.state.settings.max_image_side)
    for name, v in (("width", body.width), ("height", body.height)):
        if v < drawlist.MIN_SIDE:
            raise _error(422, f"{name} must be at least {drawlist.MIN_SIDE} pixels, got {v}", "out_of_range")
        if v > max_side:
            raise _too_large(f"an animation is at most {max_side} pixels a side; asked for {body.width}x{body.height}")
    times = K.playback_times(m, body.ms_between, body.fps)
    pixels = len(times) * body.width * body.height
    if len(times) > MAX_FRAMES or pixels > MAX_ANIMATION_PIXELS:
        raise _too_large(f"this playback has {len(times)} frames of {body.width}x{body.height} "
                          f"({pixels:,} pixels); the limits are {MAX_FRAMES} frames and {MAX_ANIMATION_PIXELS:,} "
                          f"pixels: use fewer keyframes, a lower fps, a shorter ms_between or a smaller size")
    slots = _slots(request.app)
    if slots.locked():
        raise _error(503, f"{MAX_RENDERS} animations are being rendered; retry in {RETRY_AFTER_S} s",
                      "busy", {"Retry-After": str(RETRY_AFTER_S)})
    async with slots:
        try:
            states, models = await asyncio.to_thread(_scene_states, body, times)
        except QuatError as exc:
            raise _error(422, str(exc), exc.type)
        renderer = request.app.state.renderer
        client = render_client(request)
        frames: list = []
        # No EGL or a full queue: errors.render_refusal answers, as for every render.
        for start in range(0, len(states), RENDER_WINDOW):
            window = range(start, min(start + RENDER_WINDOW, len(states)))
            frames += await asyncio.gather(*(renderer.render_frame(
                drawlist.scene_frame(states[i], body.width, body.height, None, models and models[i]),
                fmt="rgb", client=client, backlog=HTTP_BACKLOG) for i in window))
        data = await asyncio.to_thread(_encode, frames, body.width, body.height, body.fps, body.format)
    return Response(data, media_type=_MEDIA[body.format],
                    headers={"Content-Disposition": f'inline; filename="quatlab-animation.{body.format}"',
                             "X-Frames": str(len(times))})


def _slots(app) -> asyncio.Semaphore:
    """The process's animation renders at once (one semaphore per app)."""
    slots = getattr(app.state, "keyframe_renders", None)
    if slots is None:
        slots = app.state.keyframe_renders = asyncio.Semaphore(MAX_RENDERS)
    return slots
