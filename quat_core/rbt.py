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

from . import quat as Q
from ._num import backend, components, matrix_cells, scalar
from .errors import ShapeError


class RigTForm(NamedTuple):
    """``T(t) R(r)``: translation ``t = (x, y, z)`` after rotation ``r = (w, x, y, z)``."""

    t: Any = (0.0, 0.0, 0.0)
    r: Any = Q.IDENTITY


IDENTITY = RigTForm()


def _parts(a, name, xp):
    """(t components, r components) of an RBT, its r checked to be unit."""
    try:
        t, r = a
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be an RBT: a pair (t, r) of a 3-vector and a quaternion") from None
    t = components(t, 3, f"{name}.t", xp)
    r = components(r, 4, f"{name}.r", xp)
    Q._check_unit(r, f"{name}.r", xp)
    return t, r


def _backend(*rbts):
    return backend(*(x for a in rbts for x in (a if isinstance(a, tuple) else (a,))))


def _make(t, r, xp):
    return RigTForm(xp.join(t), xp.join(r))


def _mul(a, b):
    (t1, r1), (t2, r2) = a, b
    rt = Q._rotate(r1, t2)
    return (tuple(u + v for u, v in zip(t1, rt)), Q._mul(r1, r2))


def _inv(a, xp):
    t, r = a
    ri = Q._inv(r, "r", xp)
    return (tuple(-c for c in Q._rotate(ri, t)), ri)


def multiply(a, b):
    """``(t1, r1)(t2, r2) = (t1 + r1 t2, r1 r2)``: do b, then a.

    It is the product of the 4x4 matrices ``T(t1) R(r1) T(t2) R(r2)``: b's
    translation is turned by a's rotation before a's translation is added.

    >>> a = RigTForm((1.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> b = RigTForm((1.0, 0.0, 0.0), Q.IDENTITY)
    >>> [round(c, 12) for c in multiply(a, b).t]    # (1,0,0) + Rz(90) (1,0,0)
    [1.0, 1.0, 0.0]
    """
    xp = _backend(a, b)
    return _make(*_mul(_parts(a, "a", xp), _parts(b, "b", xp)), xp)


def inverse(a):
    """``(t, r)^-1 = (-r^-1 t, r^-1)``: undo the translation, then the rotation.

    >>> inverse(RigTForm((1.0, 2.0, 3.0), Q.IDENTITY)).t
    (-1.0, -2.0, -3.0)
    """
    xp = _backend(a)
    return _make(*_inv(_parts(a, "a", xp), xp), xp)


def apply(a, c):
    """``(t, r) [c, w] = [r c + w t, w]`` for a Cvec4 ``c`` (w = 1 a point, 0 a vector)."""
    xp = _backend(a, c)
    t, r = _parts(a, "a", xp)
    c = components(c, 4, "v", xp)
    w = c[3]
    rc = Q._rotate(r, c[:3])
    return xp.join(tuple(u + w * v for u, v in zip(rc, t)) + (w,))


def to_matrix(a):
    """The 4x4 matrix ``T(t) R(r)``, row-major, translation in column 3."""
    xp = _backend(a)
    t, r = _parts(a, "a", xp)
    m = Q._matrix3(r)
    z = 0.0 * r[0]
    return xp.join_matrix(tuple(m[i] + (t[i] + z,) for i in range(3)) + ((z, z, z, z + 1.0),))


def from_matrix(m):
    """The RBT of a rigid 4x4 matrix: ``r`` as ``quat.from_matrix`` gives it, ``t`` column 3.

    Raises NotRotationError unless the 3x3 part is a rotation and the bottom
    row is ``[0, 0, 0, 1]``.
    """
    xp = backend(m)
    rows, n = matrix_cells(m, "matrix", xp, sizes=(4,))
    r = Q.from_matrix(m)
    return RigTForm(xp.join((rows[0][3], rows[1][3], rows[2][3])), r)


def trans_fact(a):
    """The translation factor ``T(t)`` of ``a = T R`` (the book's ``transFact``)."""
    xp = _backend(a)
    t, r = _parts(a, "a", xp)
    z = 0.0 * r[0]
    return _make(t, (z + 1.0, z, z, z), xp)


def lin_fact(a):
    """The linear (rotation) factor ``R(r)`` of ``a = T R`` (the book's ``linFact``)."""
    xp = _backend(a)
    t, r = _parts(a, "a", xp)
    z = 0.0 * t[0]
    return _make((z, z, z), r, xp)


def mixed_frame(o, e):
    """``transFact(O) linFact(E) = (O.t, E.r)``: at O's origin, with E's axes.

    The course's auxiliary frame for moving an object O as seen from the eye E.
    """
    xp = _backend(o, e)
    (t, _), (_, r) = _parts(o, "o", xp), _parts(e, "e", xp)
    return _make(t, r, xp)


def do_m_to_o_wrt_a(m, o, a):
    """``A M A^-1 O``: apply the motion M to the frame O, as expressed in the frame A.

    Read right to left: ``A^-1 O`` is O's matrix relative to A, M moves it
    there, and A brings the result back to world coordinates. With
    ``A = mixed_frame(O, E)`` a rotation M spins O about its own origin, along
    the eye's axes: the course's way of moving an object with the mouse.

    >>> o = RigTForm((2.0, 0.0, 0.0), Q.IDENTITY)
    >>> spin = RigTForm((0.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> do_m_to_o_wrt_a(spin, o, mixed_frame(o, IDENTITY)).t      # turns in place
    (2.0, 0.0, 0.0)
    >>> [round(c, 12) for c in do_m_to_o_wrt_a(spin, o, IDENTITY).t]  # swings about the world origin
    [0.0, 2.0, 0.0]
    """
    xp = _backend(m, o, a)
    m, o, a = _parts(m, "m", xp), _parts(o, "o", xp), _parts(a, "a", xp)
    return _make(*_mul(_mul(a, m), _mul(_inv(a, xp), o)), xp)


def interpolate(a0, a1, alpha):
    """Frames in between: ``((1 - alpha) t0 + alpha t1, slerp(r0, r1, alpha))``.

    Left-invariant: ``interpolate(L a0, L a1) = L interpolate(a0, a1)`` for
    any RBT L (a change of world frame). Not right-invariant: the origin moves
    on a straight line, so a change of object frame (a different point taken
    as "the origin") changes the path.

    >>> a1 = RigTForm((2.0, 0.0, 0.0), Q.make_z_rotation(90))
    >>> mid = interpolate(IDENTITY, a1, 0.5)
    >>> mid.t, [round(c, 12) for c in mid.r]
    ((1.0, 0.0, 0.0), [0.923879532511, 0.0, 0.0, 0.382683432365])
    """
    xp = _backend(a0, a1, alpha)
    (t0, r0), (t1, r1) = _parts(a0, "a0", xp), _parts(a1, "a1", xp)
    s = scalar(alpha, "alpha", xp)
    t = tuple((1.0 - s) * u + s * v for u, v in zip(t0, t1))
    return _make(t, Q._slerp_power(r0, r1, s, xp), xp)


def catmull_rom(k0, k1, k2, k3, alpha):
    """The point at ``alpha`` in [0, 1] on the Catmull-Rom segment from k1 to k2.

    Translations: Bezier control points ``d = k1 + (k2 - k0)/6`` and
    ``e = k2 - (k3 - k1)/6``. Rotations, as the book does them:
    ``d = pow(cn(q2 q0^-1), 1/6) q1`` and ``e = pow(cn(q3 q1^-1), 1/6)^-1 q2``.
    Then de Casteljau's construction with lerp (t) and slerp (r).
    """
    xp = _backend(k0, k1, k2, k3, alpha)
    (t0, q0), (t1, q1), (t2, q2), (t3, q3) = (
        _parts(k, f"k{i}", xp) for i, k in enumerate((k0, k1, k2, k3)))
    s = scalar(alpha, "alpha", xp)
    td = tuple(b + (c - a) / 6.0 for a, b, c in zip(t0, t1, t2))
    te = tuple(c - (d - b) / 6.0 for b, c, d in zip(t1, t2, t3))

    def pow6(p, q):  # pow(cn(p q^-1), 1/6)
        return Q._pow(Q._cn(Q._mul(p, Q._inv(q, "k", xp)), xp), 1.0 / 6.0, "transition", xp)

    qd = Q._mul(pow6(q2, q0), q1)
    qe = Q._mul(Q._inv(pow6(q3, q1), "k", xp), q2)

    def lerp(u, v):
        return tuple((1.0 - s) * x + s * y for x, y in zip(u, v))

    def slerp(u, v):
        return Q._slerp_power(u, v, s, xp)

    def casteljau(p0, p1, p2, p3, mix):
        a, b, c = mix(p0, p1), mix(p1, p2), mix(p2, p3)
        return mix(mix(a, b), mix(b, c))

    return _make(casteljau(t1, td, te, t2, lerp), casteljau(q1, qd, qe, q2, slerp), xp)
