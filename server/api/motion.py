"""POST /interpolate, /motion and /arcball: the chapter's comparisons and the motion callback."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, Field

from quat_core import arcball as A
from quat_core import interpolation as I
from quat_core import motion as M

from ._ops import operation
from .models import (R90Y, Body, Flag, MatrixOut, Num, Out, Pixel, Pixel2Out, Quat, QuatOut, Rbt, RbtOut, Vec3, Vec3Out,
                     Viewport, ex, rbt_out)

TAG = "interpolation and motion"

_EYE = {"t": [0, 0.25, 4], "r": [1, 0, 0, 0]}
_CUBE = {"t": [-1, 0, 0], "r": [1, 0, 0, 0]}


# ---------------------------------------------------------------- /interpolate

class InterpolateBody(Body):
    model_config = ex({"r0": [1, 0, 0, 0], "r1": R90Y, "alpha": 0.5, "method": "matrix_lerp"})
    r0: Quat = Field(description="unit quaternion at alpha = 0")
    r1: Quat = Field(description="unit quaternion at alpha = 1")
    alpha: Num
    method: Literal["matrix_lerp", "euler_xyz", "slerp", "lerp"]
    left: Optional[Quat] = Field(None, description="unit quaternion: a change of world frame")
    right: Optional[Quat] = Field(None, description="unit quaternion: a change of object frame")


class Interpolated(BaseModel):
    matrix: MatrixOut = Field(description="3x3, row-major, as the method computed it (never repaired)")
    is_rotation: bool
    det: Out
    orthogonality_error: Out = Field(description="max |RᵀR − I|")
    quat: Optional[QuatOut] = Field(description="the matrix as a unit quaternion (w ≥ 0), null if not a rotation")


class InterpolateReply(BaseModel):
    result: Interpolated


@operation("/interpolate", InterpolateBody, InterpolateReply,
           summary="one in-between frame by matrix lerp, Euler angles, slerp or lerp", tag=TAG)
def interpolate(body: InterpolateBody) -> dict:
    """Interpolate from r0 to r1 by ``method`` and report whether the result is still a rotation.

    ``matrix_lerp`` blends the matrices (not a rotation in between: see ``det`` and
    ``orthogonality_error``); ``euler_xyz`` blends the angles of ``Rx(a)·Ry(b)·Rz(c)`` (a
    rotation, but its path depends on the frames); ``slerp`` and ``lerp`` blend quaternions.
    With ``left``/``right`` the method runs between ``left·r0·right`` and ``left·r1·right`` and
    the matrix is mapped back, so an invariant method answers the same for any ``left``/``right``."""
    res = I.interpolate(body.r0, body.r1, body.alpha, body.method, left=body.left, right=body.right)
    return {"result": {"matrix": res.matrix, "is_rotation": res.is_rotation, "det": res.det,
                       "orthogonality_error": res.orthogonality_error, "quat": res.quat}}


# ---------------------------------------------------------------- /arcball and /motion

class ArcballOut(BaseModel):
    center_px: Optional[Pixel2Out] = Field(description="the centre on screen (top-left pixels); null if behind the eye")
    radius_px: Out
    v0: Optional[Vec3Out] = Field(description="sphere point of `from`, eye coordinates")
    v1: Optional[Vec3Out] = Field(description="sphere point of `to`, eye coordinates")


def _ball(b) -> dict:
    return {"center_px": b.center_px, "radius_px": b.radius_px, "v0": b.v0, "v1": b.v1}


class ArcballBody(Body):
    model_config = ex({"viewport": {"width": 640, "height": 480}, "eye": _EYE, "center": [-1, 0, 0],
                       "from": [200, 240], "to": [220, 230]})
    viewport: Viewport
    fovy_deg: Optional[Num] = Field(None, description="vertical field of view; default the course's")
    eye: Rbt = Field(description="the eye's frame, in world coordinates")
    center: Vec3 = Field(description="the ball's centre, world coordinates")
    from_: Pixel = Field(alias="from")
    to: Pixel


class ArcballReply(ArcballOut):
    result: QuatOut = Field(description="[0, v1][0, −v0] in eye coordinates (identity if the centre is behind)")


@operation("/arcball", ArcballBody, ArcballReply, summary="the arcball rotation of one drag", tag=TAG)
def arcball(body: ArcballBody) -> dict:
    """The arcball rotation ``[0, v1][0, −v0]`` of a drag ``from → to``, in eye coordinates.

    The sphere has a screen radius of ``max(1, 0.25·min(width, height))`` pixels around the
    projection of ``center``; a point outside it goes to the silhouette. With the centre
    behind the eye the rotation is the identity and ``center_px``, ``v0``, ``v1`` are null."""
    b = A.arcball(body.viewport.width, body.viewport.height, body.eye.pair(), body.center,
                  body.from_, body.to, fovy_deg=body.fovy_deg)
    return {"result": b.quat, **_ball(b)}


class MotionBody(Body):
    model_config = ex({"viewport": {"width": 640, "height": 480}, "eye": _EYE, "target": _CUBE,
                       "mode": "arcball_on_object", "button": "left", "from": [200, 240], "to": [220, 230]})
    viewport: Viewport
    fovy_deg: Optional[Num] = Field(None, description="vertical field of view; default the course's")
    eye: Rbt = Field(description="the eye's frame, in world coordinates")
    target: Rbt = Field(description="the frame being moved, in world coordinates")
    mode: Literal["arcball_on_object", "arcball_on_world", "ego"]
    arcball: Flag = True
    button: Literal["left", "right", "middle"]
    from_: Pixel = Field(alias="from")
    to: Pixel
    translation_scale: Optional[Num] = Field(
        None, description="eye units per pixel for translations (default: the arcball's, else 0.01)")


class MotionReply(BaseModel):
    result: RbtOut = Field(description="the moved target")
    m: RbtOut = Field(description="the motion M, after inversion")
    a: RbtOut = Field(description="the auxiliary frame A")
    translation_scale: Out
    arcball: Optional[ArcballOut] = Field(description="null when the arcball is not in use")


@operation("/motion", MotionBody, MotionReply, summary="one event of the course's motion callback", tag=TAG)
def motion(body: MotionBody) -> dict:
    """Move ``target`` by one mouse motion event: build M from the drag, pick A by the mode,
    and return ``do_m_to_o_wrt_a(M, target, A)``.

    | mode | A | arcball centre | M inverted |
    |---|---|---|---|
    | arcball_on_object | mixed_frame(target, eye) | target's origin | no |
    | arcball_on_world | mixed_frame(identity, eye) | world origin | rotation and translation |
    | ego (target = eye) | eye | none | rotation only |

    Left button rotates (arcball, or ``makeXRotation(−dy)·makeYRotation(dx)``), right
    translates in eye x/y, middle in eye z, by ``translation_scale`` eye units per pixel."""
    res = M.motion(body.viewport.width, body.viewport.height, body.eye.pair(), body.target.pair(),
                   body.mode, body.button, body.from_, body.to, arcball=body.arcball,
                   fovy_deg=body.fovy_deg, translation_scale=body.translation_scale)
    return {"result": rbt_out(res.result), "m": rbt_out(res.m), "a": rbt_out(res.a),
            "translation_scale": res.translation_scale,
            "arcball": None if res.arcball is None else _ball(res.arcball)}
