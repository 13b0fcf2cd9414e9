"""The JSON shapes of the API: pydantic types shared by every router.

The conventions of ``API.md`` in one place: quaternions ``[w, x, y, z]``,
Cvec4 ``[x, y, z, w]``, RBTs ``{"t", "r"}``, row-major matrices, pixels from
the top-left. Every number is a *finite JSON number*: ``Num`` is strict (a
string ``"1"`` or ``true`` is not a number) and refuses NaN and Infinity,
which Python's ``json`` would otherwise let through.
"""

from __future__ import annotations

from typing import Annotated, Any, Optional

from pydantic import BaseModel, ConfigDict, Field, Strict

#: A finite JSON number (ints are accepted; NaN, Infinity, strings and booleans are not).
Num = Annotated[float, Strict(), Field(allow_inf_nan=False)]


#: Graded answers: any JSON (server/api/compare.py reads them; an integer beyond a double's range
#: is an unreadable answer there, never a 500).
Answers = list[Any]
#: A whole number of pixels.
Pixels = Annotated[int, Strict(), Field(ge=1, le=1_000_000)]


def _vec(n: int, description: str):
    return Annotated[list[Num], Field(min_length=n, max_length=n, description=description)]


Quat = _vec(4, "quaternion [w, x, y, z], scalar first")
Vec3 = _vec(3, "3-vector [x, y, z]")
Cvec4 = _vec(4, "homogeneous coordinate vector [x, y, z, w]: w = 0 a vector, w = 1 a point")
Pixel = _vec(2, "pixel position [x, y], origin top-left, y down")
MatrixRow = Annotated[list[Num], Field(min_length=3, max_length=4)]
Matrix = Annotated[list[MatrixRow], Field(min_length=3, max_length=4,
                                          description="3x3 or 4x4 matrix, row-major m[row][col]")]


class Body(BaseModel):
    """Base of every request body: unknown fields are ignored."""

    model_config = ConfigDict(extra="ignore")


class Rbt(BaseModel):
    """A rigid body transform ``T(t) R(r)``: translation on the left."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"t": [1, 0, 0], "r": [1, 0, 0, 0]}]})
    t: Vec3
    r: Quat = Field(description="unit quaternion [w, x, y, z]")

    def pair(self):
        return (self.t, self.r)


class Viewport(BaseModel):
    width: Pixels
    height: Pixels


# Rotations the worked examples of several routers use.
R30X = [0.9659258262890683, 0.25881904510252074, 0.0, 0.0]  # makeXRotation(30)
R90Y = [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]  # makeYRotation(90)


def ex(*examples: dict) -> ConfigDict:
    """A model config carrying worked request examples for the OpenAPI document."""
    return ConfigDict(extra="ignore", json_schema_extra={"examples": list(examples)})


# ---------------------------------------------------------------- replies
# Output numbers are finite by construction: the reply is rendered with
# allow_nan=False and an overflow becomes a 422 (see pipeline.json_bytes).

Out = float
QuatOut = Annotated[list[Out], Field(min_length=4, max_length=4)]
Vec3Out = Annotated[list[Out], Field(min_length=3, max_length=3)]
Pixel2Out = Annotated[list[Out], Field(min_length=2, max_length=2)]
MatrixOut = list[list[Out]]


class RbtOut(BaseModel):
    t: Vec3Out
    r: QuatOut


class QuatReply(BaseModel):
    result: QuatOut


class NumberReply(BaseModel):
    result: Out


class Cvec4Reply(BaseModel):
    result: QuatOut


class MatrixReply(BaseModel):
    result: MatrixOut


class RbtReply(BaseModel):
    result: RbtOut


class AxisAngle(BaseModel):
    axis: Optional[Vec3Out] = Field(description="unit axis, null when x = y = z = 0")
    angle_deg: Out


class AxisAngleReply(BaseModel):
    result: AxisAngle


def rbt_out(a) -> dict:
    """A quat_core RigTForm as the contract's ``{"t", "r"}`` object."""
    return {"t": a.t, "r": a.r}

