"""POST /quat/*: the quaternion operations of chapter 7, one ``quat_core.quat`` call each."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from quat_core import quat as Q

from ._ops import operation
from .models import (R30X, R90Y, AxisAngleReply, Body, Flag, Cvec4, Cvec4Reply, Matrix, MatrixReply, Num, NumberReply,
                     Quat, QuatReply, Vec3, ex)

TAG = "quaternions"


class Two(Body):
    model_config = ex({"a": R30X, "b": R90Y})
    a: Quat
    b: Quat


class One(Body):
    model_config = ex({"q": [1, 2, 3, 4]})
    q: Quat


class UnitOne(Body):
    model_config = ex({"q": R90Y})
    q: Quat = Field(description="unit quaternion")


class AnyOne(Body):
    model_config = ex({"q": [-0.5, 0.5, 0.5, -0.5]})
    q: Quat


class ApplyBody(Body):
    model_config = ex({"q": R90Y, "v": [1, 0, 0, 1]})
    q: Quat
    v: Cvec4


class MakeRotation(Body):
    model_config = ex({"axis": "x", "angle_deg": 30})
    axis: Literal["x", "y", "z"]
    angle_deg: Num


class FromAxisAngle(Body):
    model_config = ex({"axis": [0, 0, 2], "angle_deg": 90})
    axis: Vec3 = Field(description="any non-zero axis; normalized for you")
    angle_deg: Num


class FromMatrix(Body):
    model_config = ex({"matrix": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]})
    matrix: Matrix


class PowBody(Body):
    model_config = ex({"q": R90Y, "alpha": 0.5})
    q: Quat = Field(description="unit quaternion (not normalized for you)")
    alpha: Num


class SlerpBody(Body):
    model_config = ex({"q0": [1, 0, 0, 0], "q1": R90Y, "alpha": 0.5, "method": "power"})
    q0: Quat
    q1: Quat
    alpha: Num = Field(description="0 gives q0, 1 gives q1 (as cn picks its sign); may lie outside [0, 1]")
    method: Literal["power", "formula"] = "power"


class LerpBody(Body):
    model_config = ex({"q0": [1, 0, 0, 0], "q1": R90Y, "alpha": 0.5, "short_way": True})
    q0: Quat
    q1: Quat
    alpha: Num
    short_way: Flag = True


class BlendBody(Body):
    model_config = ex({"quats": [[1, 0, 0, 0], R90Y], "weights": [1, 1]})
    quats: list[Quat] = Field(min_length=1, max_length=10_000)
    weights: list[Num] = Field(min_length=1, max_length=10_000)


@operation("/quat/multiply", Two, QuatReply, summary="product a·b (rotation a after b)", tag=TAG)
def multiply(body: Two) -> dict:
    """The quaternion product ``a·b = [w1w2 − c1·c2, w1c2 + w2c1 + c1×c2]``.

    As rotations: first ``b``, then ``a``. Not commutative."""
    return {"result": Q.multiply(body.a, body.b)}


@operation("/quat/inverse", One, QuatReply, summary="inverse conj(q)/|q|²", tag=TAG)
def inverse(body: One) -> dict:
    """``q⁻¹ = conj(q)/|q|²``, for unit and non-unit q. A zero q (``|q| ≤ 1e-8``) is ``zero_norm``."""
    return {"result": Q.inverse(body.q)}


@operation("/quat/conjugate", One, QuatReply, summary="conjugate [w, −x, −y, −z]", tag=TAG)
def conjugate(body: One) -> dict:
    """``[w, −x, −y, −z]``: the inverse of a unit quaternion."""
    return {"result": Q.conjugate(body.q)}


@operation("/quat/norm", One, NumberReply, summary="norm |q|", tag=TAG)
def norm(body: One) -> dict:
    """``|q| = sqrt(w² + x² + y² + z²)``."""
    return {"result": Q.norm(body.q)}


@operation("/quat/normalize", One, QuatReply, summary="unit quaternion q/|q|", tag=TAG)
def normalize(body: One) -> dict:
    """``q/|q|``; a zero q is ``zero_norm``."""
    return {"result": Q.normalize(body.q)}


@operation("/quat/apply", ApplyBody, Cvec4Reply, summary="rotate a Cvec4: q * [c, w]", tag=TAG)
def apply(body: ApplyBody) -> dict:
    """The vector part of ``q [0, c] q⁻¹`` for ``v = [c, w]``, with ``w`` copied through.

    ``q`` need not be unit (the inverse cancels its length)."""
    return {"result": Q.apply(body.q, body.v)}


@operation("/quat/make_rotation", MakeRotation, QuatReply, summary="the book's makeX/Y/ZRotation(deg)", tag=TAG)
def make_rotation(body: MakeRotation) -> dict:
    """``makeXRotation(θ) = [cos θ/2, sin θ/2, 0, 0]`` (and likewise for y, z); θ in degrees."""
    return {"result": Q.make_rotation(body.axis, body.angle_deg)}


@operation("/quat/from_axis_angle", FromAxisAngle, QuatReply, summary="[cos θ/2, sin θ/2 · k]", tag=TAG)
def from_axis_angle(body: FromAxisAngle) -> dict:
    """``[cos θ/2, sin θ/2 · axis/|axis|]``; a zero axis is ``zero_norm``."""
    return {"result": Q.from_axis_angle(body.axis, body.angle_deg)}


@operation("/quat/to_axis_angle", UnitOne, AxisAngleReply, summary="axis and angle of a unit q", tag=TAG)
def to_axis_angle(body: UnitOne) -> dict:
    """``θ = 2·atan2(|xyz|, w)`` in [0, 360] and the unit axis; ``axis`` is null when x = y = z = 0."""
    axis, angle = Q.to_axis_angle(body.q)
    return {"result": {"axis": axis, "angle_deg": angle}}


@operation("/quat/to_matrix", AnyOne, MatrixReply, summary="4×4 rotation matrix of q/|q|", tag=TAG)
def to_matrix(body: AnyOne) -> dict:
    """The 4×4 matrix (row-major, column vectors) of the rotation ``q/|q|``; q and −q agree."""
    return {"result": Q.to_matrix(body.q)}


@operation("/quat/from_matrix", FromMatrix, QuatReply, summary="unit quaternion of a rotation matrix", tag=TAG)
def from_matrix(body: FromMatrix) -> dict:
    """The unit quaternion of a 3×3 or 4×4 rotation (a 4×4's translation is ignored), with ``w ≥ 0``.

    Where ``|w| ≤ 1e-12`` the first of x, y, z larger than 1e-12 is positive.
    Not a rotation (``max |RᵀR − I| > 1e-6``, ``det ≤ 0``): ``not_rotation``."""
    return {"result": Q.from_matrix(body.matrix)}


@operation("/quat/cn", One, QuatReply, summary="conditional negation cn(q)", tag=TAG)
def cn(body: One) -> dict:
    """``−q`` if ``w < 0``, else ``q``: the same rotation, by the short way (half-angle ≤ 90°)."""
    return {"result": Q.cn(body.q)}


@operation("/quat/pow", PowBody, QuatReply, summary="power q^α of a unit q", tag=TAG)
def pow(body: PowBody) -> dict:  # noqa: A001 - the book's name
    """``[cos αφ, sin αφ · k]`` with ``φ = atan2(|xyz|, w)``: α times the angle about the same axis.

    ``[−1, 0, 0, 0]`` has no axis: ``undefined_axis`` unless α is a whole number."""
    return {"result": Q.pow(body.q, body.alpha)}


@operation("/quat/slerp", SlerpBody, QuatReply, summary="slerp(q0, q1, α) = pow(cn(q1 q0⁻¹), α) q0", tag=TAG)
def slerp(body: SlerpBody) -> dict:
    """Spherical linear interpolation, the short way: ``pow(cn(q1 q0⁻¹), α) · q0``.

    ``method: "formula"`` uses ``sin((1−α)Ω)/sin Ω · q0 + sin(αΩ)/sin Ω · q1`` (q1 flipped
    when ``q0·q1 < 0``): the same result, sign included."""
    return {"result": Q.slerp(body.q0, body.q1, body.alpha, method=body.method)}


@operation("/quat/lerp", LerpBody, QuatReply, summary="normalize((1−α) q0 + α q1)", tag=TAG)
def lerp(body: LerpBody) -> dict:
    """``normalize((1−α) q0 + α q1)``, q1 first negated when ``q0·q1 < 0`` unless ``short_way`` is false."""
    return {"result": Q.lerp(body.q0, body.q1, body.alpha, short_way=body.short_way)}


@operation("/quat/blend", BlendBody, QuatReply, summary="normalized weighted sum of unit quaternions", tag=TAG)
def blend(body: BlendBody) -> dict:
    """``normalize(Σ wᵢ sᵢ qᵢ)``, each ``qᵢ`` aligned in sign with the first.

    Weights ≥ 0 with a positive sum, as many as quaternions (else ``out_of_range``)."""
    return {"result": Q.blend(body.quats, body.weights)}

