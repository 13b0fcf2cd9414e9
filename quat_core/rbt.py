"""Rigid body transforms: a translation and a rotation, ``T(t) R(r)``.

The book's ``RigTForm``: ``A = T R`` acts on a Cvec4 ``c = [x, y, z, w]`` as
``A c = [r c + w t, w]`` (a point moves and turns, a vector only turns). The
rotation is a unit quaternion ``[w, x, y, z]``.

A single RBT is a ``RigTForm(t=(x, y, z), r=(w, x, y, z))`` of plain tuples;
a batch is a ``RigTForm`` whose ``t`` has shape ``(..., 3)`` and ``r`` shape
``(..., 4)``. Functions return the same kind they are given; inputs are
never modified.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from . import formulas as F
from . import quat as Q
from ._doc import shared_doc
from ._num import backend
from .errors import ShapeError


class RigTForm(NamedTuple):
    """``T(t) R(r)``: translation ``t = (x, y, z)`` after rotation ``r = (w, x, y, z)``."""

    t: Any = (0.0, 0.0, 0.0)
    r: Any = Q.IDENTITY


IDENTITY = RigTForm()


def _pair(a, name):
    try:
        t, r = a
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be an RBT: a pair (t, r) of a 3-vector and a quaternion") from None
    return t, r


def _inputs(*named):
    """(backend, formula arguments) of (value, name, kind) triples: kind "rbt", "vec4" or "number"."""
    values = []
    for value, name, kind in named:
        values.extend(_pair(value, name) if kind == "rbt" else (value,))
    xp = backend(*values)
    args = []
    for value, name, kind in named:
        if kind == "rbt":
            t, r = _pair(value, name)
            args += [xp.vec(t, 3, f"{name}.t"), xp.vec(r, 4, f"{name}.r")]
        elif kind == "vec4":
            args.append(xp.vec(value, 4, name))
        else:
            args.append(xp.number(value, name))
    return xp, args


def _rbt(xp, components):
    """The RigTForm of the 7 components ``t + r`` a formula returned."""
    return RigTForm(*xp.split(components, 3))


# ---------------------------------------------------------------- formulas on components
# Each takes the backend first, then t and r of each RBT (r checked unit here).

def _mul(xp, t1, r1, t2, r2):
    """(t1 + r1 t2, r1 r2)."""
    return tuple(u + v for u, v in zip(t1, F.rotate(xp, r1, t2))) + F.mul(xp, r1, r2)


def _inv(xp, t, r):
    """(-r^-1 t, r^-1)."""
    ri = F.inv(xp, r, "r")
    return tuple(-c for c in F.rotate(xp, ri, t)) + ri


def _multiply(xp, t1, r1, t2, r2):
    F.check_unit(xp, r1, "a.r")
    F.check_unit(xp, r2, "b.r")
    return _mul(xp, t1, r1, t2, r2)


def _inverse(xp, t, r):
    F.check_unit(xp, r, "a.r")
    return _inv(xp, t, r)


def _apply(xp, t, r, c):
    F.check_unit(xp, r, "a.r")
    w = c[3]
    return tuple(u + w * v for u, v in zip(F.rotate(xp, r, c[:3]), t)) + (w,)


def _to_matrix(xp, t, r):
    F.check_unit(xp, r, "a.r")
    m = F.matrix3(xp, r)
    return tuple(m[i] + (t[i],) for i in range(3)) + ((0.0, 0.0, 0.0, 1.0),)


def _from_matrix(xp, rows):
    F.check_rotation(xp, rows, "matrix")
    return (rows[0][3], rows[1][3], rows[2][3]) + F.from_rows(xp, rows)


def _trans_fact(xp, t, r):
    F.check_unit(xp, r, "a.r")
    return t + (1.0, 0.0, 0.0, 0.0)


def _lin_fact(xp, t, r):
    F.check_unit(xp, r, "a.r")
    return (0.0, 0.0, 0.0) + r


def _mixed_frame(xp, to, ro, te, re):
    F.check_unit(xp, ro, "o.r")
    F.check_unit(xp, re, "e.r")
    return to + re


def _do_m_to_o_wrt_a(xp, tm, rm, to, ro, ta, ra):
    for r, name in ((rm, "m.r"), (ro, "o.r"), (ra, "a.r")):
        F.check_unit(xp, r, name)
    am = _mul(xp, ta, ra, tm, rm)
    ai_o = _mul(xp, *_split7(_inv(xp, ta, ra)), to, ro)
    return _mul(xp, *_split7(am), *_split7(ai_o))


def _split7(c):
    return c[:3], c[3:]


def _lerp3(s, u, v):
    return tuple((1.0 - s) * x + s * y for x, y in zip(u, v))


def _interpolate(xp, t0, r0, t1, r1, s):
    F.check_unit(xp, r0, "a0.r")
    F.check_unit(xp, r1, "a1.r")
    return _lerp3(s, t0, t1) + F.slerp_power(xp, r0, r1, s)


def _catmull_rom(xp, t0, q0, t1, q1, t2, q2, t3, q3, s):
    for i, q in enumerate((q0, q1, q2, q3)):
        F.check_unit(xp, q, f"k{i}.r")
    td = tuple(b + (c - a) / 6.0 for a, b, c in zip(t0, t1, t2))
    te = tuple(c - (d - b) / 6.0 for b, c, d in zip(t1, t2, t3))

    def pow6(p, q):  # pow(cn(p q^-1), 1/6)
        return F.pow(xp, F.cn(xp, F.mul(xp, p, F.inv(xp, q, "k"))), 1.0 / 6.0, "transition")

    qd = F.mul(xp, pow6(q2, q0), q1)
    qe = F.mul(xp, F.inv(xp, pow6(q3, q1), "k"), q2)

    def casteljau(p0, p1, p2, p3, mix):
        a, b, c = mix(p0, p1), mix(p1, p2), mix(p2, p3)
        return mix(mix(a, b), mix(b, c))

    return (casteljau(t1, td, te, t2, lambda u, v: _lerp3(s, u, v))
            + casteljau(q1, qd, qe, q2, lambda u, v: F.slerp_power(xp, u, v, s)))


# ---------------------------------------------------------------- the public functions

def checked(a, name: str = "a") -> RigTForm:
    """``a`` as a RigTForm of floats (tuples, or arrays), its ``r`` checked to be unit.

    Examples
    --------
    >>> checked(([1, 2, 3], [1, 0, 0, 0]))
    RigTForm(t=(1.0, 2.0, 3.0), r=(1.0, 0.0, 0.0, 0.0))
    """
    def same(xp, t, r):
        F.check_unit(xp, r, f"{name}.r")
        return t + r

    xp, args = _inputs((a, name, "rbt"))
    return _rbt(xp, xp.run(same, *args))


@shared_doc
def multiply(a, b):
    """``(t1, r1)(t2, r2) = (t1 + r1 t2, r1 r2)``: do b, then a.

    It is the product of the 4x4 matrices ``T(t1) R(r1) T(t2) R(r2)``: b's
    translation is turned by a's rotation before a's translation is added.

    Parameters
    ----------
    a, b : RigTForm
        ``t`` of shape (3,) or (..., 3), ``r`` unit, of shape (4,) or (..., 4).

    %(returns_rbt)s

    Raises
    ------
    NotUnitError
        Unless ``a.r`` and ``b.r`` are unit.

    Examples
    --------
    >>> a = RigTForm((1.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> b = RigTForm((1.0, 0.0, 0.0), Q.IDENTITY)
    >>> [round(c, 12) for c in multiply(a, b).t]    # (1,0,0) + Rz(90) (1,0,0)
    [1.0, 1.0, 0.0]
    """
    xp, args = _inputs((a, "a", "rbt"), (b, "b", "rbt"))
    return _rbt(xp, xp.run(_multiply, *args))


@shared_doc
def inverse(a):
    """``(t, r)^-1 = (-r^-1 t, r^-1)``: undo the translation, then the rotation.

    Parameters
    ----------
    a : RigTForm

    %(returns_rbt)s

    Examples
    --------
    >>> inverse(RigTForm((1.0, 2.0, 3.0), Q.IDENTITY)).t
    (-1.0, -2.0, -3.0)
    """
    xp, args = _inputs((a, "a", "rbt"))
    return _rbt(xp, xp.run(_inverse, *args))


@shared_doc
def apply(a, c):
    """``(t, r) [c, w] = [r c + w t, w]`` for a Cvec4 ``c`` (w = 1 a point, 0 a vector).

    Parameters
    ----------
    a : RigTForm
    c : sequence of 4 floats, or array_like of shape (..., 4)

    %(returns_quat)s

    Examples
    --------
    >>> apply(RigTForm((1.0, 2.0, 3.0), Q.IDENTITY), [1, 1, 1, 0])   # a vector: no translation
    (1.0, 1.0, 1.0, 0.0)
    """
    xp, args = _inputs((a, "a", "rbt"), (c, "v", "vec4"))
    return xp.run(_apply, *args)


def to_matrix(a):
    """The 4x4 matrix ``T(t) R(r)``, row-major, translation in column 3.

    Parameters
    ----------
    a : RigTForm

    Returns
    -------
    tuple of 4 row tuples, or ndarray of shape (..., 4, 4)

    Examples
    --------
    >>> to_matrix(RigTForm((1.0, 2.0, 3.0), Q.IDENTITY))[0]
    (1.0, 0.0, 0.0, 1.0)
    """
    xp, args = _inputs((a, "a", "rbt"))
    return xp.run(_to_matrix, *args)


@shared_doc
def from_matrix(m):
    """The RBT of a rigid 4x4 matrix: ``r`` as ``quat.from_matrix`` gives it, ``t`` column 3.

    Parameters
    ----------
    m : 4x4 nested sequence, or array_like of shape (..., 4, 4)

    %(returns_rbt)s

    Raises
    ------
    NotRotationError
        Unless the 3x3 part is a rotation and the bottom row is ``[0, 0, 0, 1]``.

    Examples
    --------
    >>> from_matrix([[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    RigTForm(t=(5.0, 0.0, 0.0), r=(1.0, 0.0, 0.0, 0.0))
    """
    xp = backend(m)
    rows, _ = xp.matrix(m, "matrix", sizes=(4,))
    return _rbt(xp, xp.run(_from_matrix, rows))


def trans_fact(a):
    """The translation factor ``T(t)`` of ``a = T R`` (the book's ``transFact``).

    Examples
    --------
    >>> trans_fact(RigTForm((1.0, 2.0, 3.0), Q.make_x_rotation(90)))
    RigTForm(t=(1.0, 2.0, 3.0), r=(1.0, 0.0, 0.0, 0.0))
    """
    xp, args = _inputs((a, "a", "rbt"))
    return _rbt(xp, xp.run(_trans_fact, *args))


def lin_fact(a):
    """The linear (rotation) factor ``R(r)`` of ``a = T R`` (the book's ``linFact``).

    Examples
    --------
    >>> lin_fact(RigTForm((1.0, 2.0, 3.0), Q.IDENTITY))
    RigTForm(t=(0.0, 0.0, 0.0), r=(1.0, 0.0, 0.0, 0.0))
    """
    xp, args = _inputs((a, "a", "rbt"))
    return _rbt(xp, xp.run(_lin_fact, *args))


def mixed_frame(o, e):
    """``transFact(O) linFact(E) = (O.t, E.r)``: at O's origin, with E's axes.

    The course's auxiliary frame for moving an object O as seen from the eye E.

    Examples
    --------
    >>> mixed_frame(RigTForm((1.0, 0.0, 0.0)), RigTForm((0.0, 0.0, 4.0), (0.0, 1.0, 0.0, 0.0)))
    RigTForm(t=(1.0, 0.0, 0.0), r=(0.0, 1.0, 0.0, 0.0))
    """
    xp, args = _inputs((o, "o", "rbt"), (e, "e", "rbt"))
    return _rbt(xp, xp.run(_mixed_frame, *args))


@shared_doc
def do_m_to_o_wrt_a(m, o, a):
    """``A M A^-1 O``: apply the motion M to the frame O, as expressed in the frame A.

    Read right to left: ``A^-1 O`` is O's matrix relative to A, M moves it
    there, and A brings the result back to world coordinates. With
    ``A = mixed_frame(O, E)`` a rotation M spins O about its own origin, along
    the eye's axes: the course's way of moving an object with the mouse.

    Parameters
    ----------
    m, o, a : RigTForm

    %(returns_rbt)s

    Examples
    --------
    >>> o = RigTForm((2.0, 0.0, 0.0), Q.IDENTITY)
    >>> spin = RigTForm((0.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> do_m_to_o_wrt_a(spin, o, mixed_frame(o, IDENTITY)).t      # turns in place
    (2.0, 0.0, 0.0)
    >>> [round(c, 12) for c in do_m_to_o_wrt_a(spin, o, IDENTITY).t]  # swings about the world origin
    [0.0, 2.0, 0.0]
    """
    xp, args = _inputs((m, "m", "rbt"), (o, "o", "rbt"), (a, "a", "rbt"))
    return _rbt(xp, xp.run(_do_m_to_o_wrt_a, *args))


@shared_doc
def interpolate(a0, a1, alpha):
    """Frames in between: ``((1 - alpha) t0 + alpha t1, slerp(r0, r1, alpha))``.

    Left-invariant: ``interpolate(L a0, L a1) = L interpolate(a0, a1)`` for
    any RBT L (a change of world frame). Not right-invariant: the origin moves
    on a straight line, so a change of object frame (a different point taken
    as "the origin") changes the path.

    Parameters
    ----------
    a0, a1 : RigTForm
    alpha : float, or array_like of shape (...)

    %(returns_rbt)s

    Examples
    --------
    >>> a1 = RigTForm((2.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> mid = interpolate(IDENTITY, a1, 0.5)
    >>> mid.t, [round(c, 12) for c in mid.r]
    ((1.0, 0.0, 0.0), [0.923879532511, 0.0, 0.0, 0.382683432365])
    """
    xp, args = _inputs((a0, "a0", "rbt"), (a1, "a1", "rbt"), (alpha, "alpha", "number"))
    return _rbt(xp, xp.run(_interpolate, *args))


@shared_doc
def catmull_rom(k0, k1, k2, k3, alpha):
    """The point at ``alpha`` in [0, 1] on the Catmull-Rom segment from k1 to k2.

    Translations: Bezier control points ``d = k1 + (k2 - k0)/6`` and
    ``e = k2 - (k3 - k1)/6``. Rotations, as the book does them:
    ``d = pow(cn(q2 q0^-1), 1/6) q1`` and ``e = pow(cn(q3 q1^-1), 1/6)^-1 q2``.
    Then de Casteljau's construction with lerp (t) and slerp (r).

    Parameters
    ----------
    k0, k1, k2, k3 : RigTForm
        Four keyframes; the segment runs from k1 (alpha = 0) to k2 (alpha = 1).
    alpha : float, or array_like of shape (...)

    %(returns_rbt)s

    Examples
    --------
    >>> k = [RigTForm((float(i), 0.0, 0.0)) for i in range(4)]
    >>> catmull_rom(*k, 0.5).t     # evenly spaced keys: the midpoint
    (1.5, 0.0, 0.0)
    """
    xp, args = _inputs(*((k, f"k{i}", "rbt") for i, k in enumerate((k0, k1, k2, k3))),
                       (alpha, "alpha", "number"))
    return _rbt(xp, xp.run(_catmull_rom, *args))
