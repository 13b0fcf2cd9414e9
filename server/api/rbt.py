"""POST /rbt/*: rigid body transforms ``T(t) R(r)``, one ``quat_core.rbt`` call each."""

from __future__ import annotations

from pydantic import Field

from quat_core import rbt as R

from ._ops import operation
from .models import R30X, R90Y, Body, Cvec4, Cvec4Reply, Matrix, MatrixReply, Num, Rbt, RbtReply, ex, rbt_out

TAG = "rigid body transforms"

_A = {"t": [1, 2, 3], "r": R90Y}
_B = {"t": [0, 0, -1], "r": [1, 0, 0, 0]}
_C = {"t": [0, 1, 0], "r": R30X}


class RbtPair(Body):
    model_config = ex({"a": _A, "b": _B})
    a: Rbt
    b: Rbt


class RbtOne(Body):
    model_config = ex({"a": _A})
    a: Rbt


class RbtApplyBody(Body):
    model_config = ex({"a": _A, "v": [1, 0, 0, 1]})
    a: Rbt
    v: Cvec4


class RbtFromMatrix(Body):
    model_config = ex({"matrix": [[0, 0, 1, 1], [0, 1, 0, 2], [-1, 0, 0, 3], [0, 0, 0, 1]]})
    matrix: Matrix = Field(description="rigid 4x4 matrix, bottom row [0, 0, 0, 1]")


class MixedFrame(Body):
    model_config = ex({"o": _A, "e": _C})
    o: Rbt = Field(description="the object's frame O")
    e: Rbt = Field(description="the eye's frame E")


class DoMToOWrtA(Body):
    model_config = ex({"m": {"t": [0, 0, 0], "r": R90Y}, "o": _A, "a": {"t": [1, 2, 3], "r": [1, 0, 0, 0]}})
    m: Rbt = Field(description="the motion M, expressed in A")
    o: Rbt = Field(description="the frame O to move")
    a: Rbt = Field(description="the auxiliary frame A")


class Interpolate(Body):
    model_config = ex({"a0": _B, "a1": _A, "alpha": 0.5})
    a0: Rbt
    a1: Rbt
    alpha: Num


class CatmullRom(Body):
    model_config = ex({"k0": _B, "k1": _A, "k2": _C, "k3": _B, "alpha": 0.5})
    k0: Rbt
    k1: Rbt
    k2: Rbt
    k3: Rbt
    alpha: Num = Field(description="position on the segment k1 -> k2, 0 to 1")


@operation("/rbt/multiply", RbtPair, RbtReply, summary="product (t1 + r1 t2, r1 r2)", tag=TAG)
def multiply(body: RbtPair) -> dict:
    """``(t1, r1)(t2, r2) = (t1 + r1 t2, r1 r2)``: first b, then a."""
    return {"result": rbt_out(R.multiply(body.a.pair(), body.b.pair()))}


@operation("/rbt/inverse", RbtOne, RbtReply, summary="inverse (−r⁻¹t, r⁻¹)", tag=TAG)
def inverse(body: RbtOne) -> dict:
    """``(t, r)⁻¹ = (−r⁻¹ t, r⁻¹)``."""
    return {"result": rbt_out(R.inverse(body.a.pair()))}


@operation("/rbt/apply", RbtApplyBody, Cvec4Reply, summary="(t, r)[c, w] = [r c + w t, w]", tag=TAG)
def apply(body: RbtApplyBody) -> dict:
    """``(t, r) [c, w] = [r c + w t, w]``: a point (w = 1) turns and moves, a vector (w = 0) only turns."""
    return {"result": R.apply(body.a.pair(), body.v)}


@operation("/rbt/to_matrix", RbtOne, MatrixReply, summary="4×4 matrix T(t)·R(r)", tag=TAG)
def to_matrix(body: RbtOne) -> dict:
    """The 4×4 matrix ``T(t) R(r)``, row-major, translation in column 3."""
    return {"result": R.to_matrix(body.a.pair())}


@operation("/rbt/from_matrix", RbtFromMatrix, RbtReply, summary="RBT of a rigid 4×4 matrix", tag=TAG)
def from_matrix(body: RbtFromMatrix) -> dict:
    """``t`` from column 3, ``r`` as ``/quat/from_matrix`` gives it (``w ≥ 0``)."""
    return {"result": rbt_out(R.from_matrix(body.matrix))}


@operation("/rbt/mixed_frame", MixedFrame, RbtReply, summary="transFact(O)·linFact(E) = (O.t, E.r)", tag=TAG)
def mixed_frame(body: MixedFrame) -> dict:
    """``mixed_frame(O, E) = transFact(O)·linFact(E) = (O.t, E.r)``: O's origin, E's axes."""
    return {"result": rbt_out(R.mixed_frame(body.o.pair(), body.e.pair()))}


@operation("/rbt/do_m_to_o_wrt_a", DoMToOWrtA, RbtReply, summary="A M A⁻¹ O", tag=TAG)
def do_m_to_o_wrt_a(body: DoMToOWrtA) -> dict:
    """``do_m_to_o_wrt_a(M, O, A) = A M A⁻¹ O``: apply M to O as expressed in the frame A."""
    return {"result": rbt_out(R.do_m_to_o_wrt_a(body.m.pair(), body.o.pair(), body.a.pair()))}


@operation("/rbt/interpolate", Interpolate, RbtReply, summary="lerp of t, slerp of r", tag=TAG)
def interpolate(body: Interpolate) -> dict:
    """``((1−α) t0 + α t1, slerp(r0, r1, α))``."""
    return {"result": rbt_out(R.interpolate(body.a0.pair(), body.a1.pair(), body.alpha))}


@operation("/rbt/catmull_rom", CatmullRom, RbtReply, summary="Catmull-Rom point on k1 → k2", tag=TAG)
def catmull_rom(body: CatmullRom) -> dict:
    """The point at α on the Catmull-Rom segment k1 → k2: Bézier control points
    ``d = pow(cn(q2 q0⁻¹), 1/6) q1``, ``e = pow(cn(q3 q1⁻¹), 1/6)⁻¹ q2`` (and likewise
    ``t ± (Δt)/6``), then de Casteljau with slerp (r) and lerp (t)."""
    return {"result": rbt_out(R.catmull_rom(*(k.pair() for k in (body.k0, body.k1, body.k2, body.k3)),
                                            body.alpha))}
