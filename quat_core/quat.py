"""Quaternions ``[w, x, y, z]`` (scalar first, the book's ``[omega; c]``).

Gortler, *Foundations of 3D Computer Graphics*, chapter 7. A rotation by
``theta`` about the unit axis ``k`` is ``[cos(theta/2), sin(theta/2) k]``;
``q`` and ``-q`` are the same rotation.

Every function takes a single quaternion as a list/tuple (and returns a tuple
of floats) or numpy arrays of shape ``(..., 4)`` (and returns arrays,
broadcasting). Each is one template: pick the backend, validate the inputs,
run one formula of :mod:`quat_core.formulas` on their components. Inputs are
never modified; numbers of any finite magnitude give the right answer or an
``OutOfRangeError`` where the answer is beyond double precision.

>>> multiply(make_x_rotation(90), make_x_rotation(90))  # doctest: +ELLIPSIS
(2.2...e-16, 1.0, 0.0, 0.0)
"""

from __future__ import annotations

import numpy as np

from . import formulas as F
from ._doc import shared_doc
from ._num import NP, PY, backend
from .errors import OutOfRangeError
from .formulas import ROTATION_TOL, UNIT_TOL, ZERO_NORM  # noqa: F401 - part of this module's API

IDENTITY = (1.0, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------- basics

@shared_doc
def multiply(a, b):
    """The quaternion product ``a b`` (rotation ``a`` after rotation ``b``).

    ``[w1, c1][w2, c2] = [w1 w2 - c1.c2, w1 c2 + w2 c1 + c1 x c2]``. Not
    commutative: ``i j = k`` but ``j i = -k``. Any quaternions (unit or not);
    ``|a b| = |a| |b|``.

    Parameters
    ----------
    a, b : sequence of 4 floats, or array_like of shape (..., 4)
        Quaternions ``[w, x, y, z]``; arrays broadcast.

    %(returns_quat)s

    Examples
    --------
    >>> multiply([0, 1, 0, 0], [0, 0, 1, 0])    # i j = k
    (0.0, 0.0, 0.0, 1.0)
    >>> multiply(make_z_rotation(90), make_z_rotation(90))[3]   # 90 + 90 degrees about z
    1.0
    """
    xp = backend(a, b)
    return xp.run(F.mul, xp.vec(a, 4, "a"), xp.vec(b, 4, "b"))


@shared_doc
def conjugate(q):
    """``[w, -x, -y, -z]``: the inverse of a unit quaternion.

    %(params_q)s

    %(returns_quat)s

    Examples
    --------
    >>> conjugate([1, 2, 3, 4])
    (1.0, -2.0, -3.0, -4.0)
    """
    xp = backend(q)
    return xp.run(F.conj, xp.vec(q, 4, "q"))


@shared_doc
def norm(q):
    """``|q| = sqrt(w^2 + x^2 + y^2 + z^2)``, for components of any size.

    %(params_q)s

    %(returns_number)s

    Examples
    --------
    >>> norm([1, 2, 2, 4])
    5.0
    >>> norm([0, 3e200, 4e200, 0]) / 1e200     # scaled before squaring: no overflow
    5.0
    """
    xp = backend(q)
    return xp.run(F.norm, xp.vec(q, 4, "q"))


@shared_doc
def normalize(q):
    """``q / |q|``: the unit quaternion of the same rotation.

    Parameters
    ----------
    q : sequence of 4 floats, or array_like of shape (..., 4)
        Any quaternion with ``|q| > 1e-8``, however large.

    %(returns_quat)s

    %(raises_zero_norm)s

    Examples
    --------
    >>> normalize([1e155, 0, 0, 0])     # scaled before squaring: no overflow
    (1.0, 0.0, 0.0, 0.0)
    >>> [round(c, 15) for c in normalize([0, 3e200, 4e200, 0])]
    [0.0, 0.6, 0.8, 0.0]
    """
    xp = backend(q)
    return xp.run(F.normalize, xp.vec(q, 4, "q"))


@shared_doc
def inverse(q):
    """``conj(q) / |q|^2``: the multiplicative inverse, for unit and non-unit q.

    For a unit quaternion this is the conjugate ``[cos(theta/2), -sin(theta/2) k]``.

    %(params_q)s

    %(returns_quat)s

    %(raises_zero_norm)s

    Examples
    --------
    >>> inverse([1, 1, 1, 1])          # conj / |q|^2 = [1, -1, -1, -1] / 4
    (0.25, -0.25, -0.25, -0.25)
    """
    xp = backend(q)
    return xp.run(F.inv, xp.vec(q, 4, "q"))


@shared_doc
def cn(q):
    """Conditional negation: ``-q`` if ``w < 0``, else ``q`` (``w == 0`` is left alone).

    Same rotation, but with the half-angle in [-90, 90] degrees, so that ``pow``
    of the result turns the short way (at most 180 degrees).

    %(params_q)s

    %(returns_quat)s

    Examples
    --------
    >>> cn([-0.5, 0.5, 0.5, 0.5])
    (0.5, -0.5, -0.5, -0.5)
    """
    xp = backend(q)
    return xp.run(F.cn, xp.vec(q, 4, "q"))


def _apply(xp, q, c):
    n2 = F._norm2(q)
    F.check_nonzero(xp, n2, "q")
    return F.rotate(xp, q, c[:3], n2) + (c[3],)


@shared_doc
def apply(q, c):
    """``q * c`` for a Cvec4 ``c = [x, y, z, w]``: rotate, copying ``w`` through.

    The 3-vector part is the vector part of ``q [0, c] q^-1``. ``q`` need not
    be unit (the inverse cancels its length); ``w = 0`` is a vector, ``w = 1``
    a point, and a rotation moves both alike.

    Parameters
    ----------
    q : sequence of 4 floats, or array_like of shape (..., 4)
    c : sequence of 4 floats, or array_like of shape (..., 4)
        ``[x, y, z, w]``; broadcasts against q.

    %(returns_quat)s

    %(raises_zero_norm)s

    Examples
    --------
    >>> [round(c, 12) for c in apply(make_z_rotation(90), [1, 0, 0, 1])]   # x -> y
    [0.0, 1.0, 0.0, 1.0]
    """
    xp = backend(q, c)
    return xp.run(_apply, xp.vec(q, 4, "q"), xp.vec(c, 4, "v"))


# ---------------------------------------------------------------- making rotations

def _axis_rotation(xp, index, angle_deg):
    h = F.half_angle(xp, angle_deg)
    parts = [0.0 * h, 0.0 * h, 0.0 * h]
    parts[index] = xp.sin(h)
    return (xp.cos(h), *parts)


def _make(index, angle_deg):
    xp = backend(angle_deg)
    return xp.run(_axis_rotation, index, xp.number(angle_deg, "angle_deg"))


@shared_doc
def make_x_rotation(angle_deg):
    """The book's ``makeXRotation(deg)``: ``[cos(t/2), sin(t/2), 0, 0]``, t in degrees.

    Parameters
    ----------
    angle_deg : float, or array_like of shape (...)

    %(returns_quat)s

    Examples
    --------
    >>> make_x_rotation(180)   # doctest: +ELLIPSIS
    (6.1...e-17, 1.0, 0.0, 0.0)
    """
    return _make(0, angle_deg)


def make_y_rotation(angle_deg):
    """The book's ``makeYRotation(deg)``: ``[cos(t/2), 0, sin(t/2), 0]``; see make_x_rotation."""
    return _make(1, angle_deg)


def make_z_rotation(angle_deg):
    """The book's ``makeZRotation(deg)``: ``[cos(t/2), 0, 0, sin(t/2)]``; see make_x_rotation."""
    return _make(2, angle_deg)


@shared_doc
def make_rotation(axis: str, angle_deg):
    """``make_x/y/z_rotation`` chosen by name.

    Parameters
    ----------
    axis : {"x", "y", "z"}
    angle_deg : float, or array_like of shape (...)

    %(returns_quat)s

    Raises
    ------
    OutOfRangeError
        For any other axis.

    Examples
    --------
    >>> make_rotation("y", 0)
    (1.0, 0.0, 0.0, 0.0)
    """
    if not (isinstance(axis, str) and len(axis) == 1 and axis in "xyz"):
        raise OutOfRangeError(f'axis must be "x", "y" or "z", got {axis!r}')
    return _make("xyz".index(axis), angle_deg)


def _from_axis_angle(xp, k, angle_deg):
    n2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2]
    F.check_nonzero(xp, n2, "axis", what="vector")
    k, n2, _ = F._scaled(xp, k, n2)  # only the direction counts
    h = F.half_angle(xp, angle_deg)
    s = xp.sin(h) / xp.sqrt(n2)
    return (xp.cos(h), k[0] * s, k[1] * s, k[2] * s)


@shared_doc
def from_axis_angle(axis, angle_deg):
    """``[cos(theta/2), sin(theta/2) k]`` with ``k = axis/|axis|``; theta in degrees.

    Parameters
    ----------
    axis : sequence of 3 floats, or array_like of shape (..., 3)
        Any non-zero vector (of any size).
    angle_deg : float, or array_like of shape (...)

    %(returns_quat)s

    Raises
    ------
    ZeroNormError
        Where ``|axis| <= 1e-8``.

    Examples
    --------
    >>> [round(c, 12) for c in from_axis_angle([0, 0, 2], 90)]
    [0.707106781187, 0.0, 0.0, 0.707106781187]
    """
    xp = backend(axis, angle_deg)
    return xp.run(_from_axis_angle, xp.vec(axis, 3, "axis"), xp.number(angle_deg, "angle_deg"))


def _axis_angle(xp, q):
    F.check_unit(xp, q, "q")
    w, x, y, z = q
    s = xp.hypot3(x, y, z)  # no underflow: a subnormal vector part still has its axis
    safe = xp.where(s == 0.0, 1.0, s)
    return (x / safe, y / safe, z / safe, xp.degrees(2.0 * xp.atan2(s, w)))


def to_axis_angle(q):
    """The axis and angle of a unit q: ``theta = 2 atan2(|xyz|, w)`` in [0, 360] degrees.

    atan2, not acos: a 2e-8 rad turn survives. The axis is the unit vector part;
    a q with ``x = y = z = 0`` (the identity, or ``-1``: a turn of 360 degrees)
    has none.

    Parameters
    ----------
    q : sequence of 4 floats, or array_like of shape (..., 4)
        Unit quaternions.

    Returns
    -------
    axis : tuple of 3 floats or None, or ndarray of shape (..., 3)
        ``None`` (single value) or a row of NaN (arrays) where ``x = y = z = 0``.
    angle_deg : float, or ndarray of shape (...)

    Raises
    ------
    NotUnitError
        Unless ``| |q| - 1 | <= 1e-6``.

    Examples
    --------
    >>> axis, angle = to_axis_angle(make_z_rotation(90))
    >>> axis, round(angle, 9)
    ((0.0, 0.0, 1.0), 90.0)
    >>> to_axis_angle([1, 0, 0, 0])
    (None, 0.0)
    """
    xp = backend(q)
    axis, angle = xp.split(xp.run(_axis_angle, xp.vec(q, 4, "q")), 3)
    return xp.no_axis(axis), angle


# ---------------------------------------------------------------- matrices

def _to_matrix(xp, q):
    F.check_nonzero(xp, F._norm2(q), "q")
    r = F.matrix3(xp, q)
    return (r[0] + (0.0,), r[1] + (0.0,), r[2] + (0.0,), (0.0, 0.0, 0.0, 1.0))


@shared_doc
def to_matrix(q):
    """The 4x4 rotation matrix (row-major, column vectors) of the rotation ``q/|q|``.

    Any non-zero q is accepted; ``q`` and ``-q`` give the same matrix. With
    ``s = 2/|q|^2`` the 3x3 part is::

        [1 - s(y^2 + z^2)   s(xy - wz)          s(xz + wy)       ]
        [s(xy + wz)         1 - s(x^2 + z^2)    s(yz - wx)       ]
        [s(xz - wy)         s(yz + wx)          1 - s(x^2 + y^2) ]

    %(params_q)s

    Returns
    -------
    tuple of 4 row tuples, or ndarray of shape (..., 4, 4)

    %(raises_zero_norm)s

    Examples
    --------
    >>> to_matrix([0, 0, 0, 1])[0]       # 180 degrees about z: x -> -x
    (-1.0, 0.0, 0.0, 0.0)
    """
    xp = backend(q)
    return xp.run(_to_matrix, xp.vec(q, 4, "q"))


def _from_matrix(xp, rows):
    F.check_rotation(xp, rows, "matrix")
    return F.from_rows(xp, rows)


@shared_doc
def from_matrix(m):
    """The unit quaternion of a 3x3 or 4x4 rotation matrix (a 4x4's translation is ignored).

    Shepperd's method: take the square root of whichever of 4w^2, 4x^2, 4y^2,
    4z^2 is largest (never a small, inaccurate one), the other components by
    division. The sign is fixed so that ``w >= 0``; where ``|w| <= 1e-12``
    (a 180-degree turn) the first of x, y, z with magnitude > 1e-12 is positive.

    Parameters
    ----------
    m : 3x3 or 4x4 nested sequence, or array_like of shape (..., 3, 3) or (..., 4, 4)
        Row-major rotation matrices.

    %(returns_quat)s

    Raises
    ------
    NotRotationError
        Where ``max |R^T R - I| > 1e-6``, ``det R <= 0``, or a 4x4's bottom row is
        not ``[0, 0, 0, 1]``.

    Examples
    --------
    >>> from_matrix([[-1, 0, 0], [0, -1, 0], [0, 0, 1]])   # 180 degrees about z
    (0.0, 0.0, 0.0, 1.0)
    """
    xp = backend(m)
    rows, _ = xp.matrix(m, "matrix")
    return xp.run(_from_matrix, rows)


# ---------------------------------------------------------------- power and interpolation

def _pow(xp, q, alpha):
    F.check_unit(xp, q, "q")
    return F.pow(xp, q, alpha)


@shared_doc
def pow(q, alpha):  # noqa: A001 - the book's name
    """``q^alpha`` of a unit q: the same axis, ``alpha`` times the angle.

    Axis ``k = normalize(x, y, z)``, half-angle ``phi = atan2(|xyz|, w)`` in
    [0, pi] (atan2, not acos, so a 2e-8 rad rotation survives); the result is
    ``[cos(alpha phi), sin(alpha phi) k]``. With no axis (x = y = z = 0) the
    identity stays the identity. ``pow`` does not pick the short way: apply
    ``cn`` first for that. q is not normalized for you.

    Parameters
    ----------
    q : sequence of 4 floats, or array_like of shape (..., 4)
        Unit quaternions.
    alpha : float, or array_like of shape (...)

    %(returns_quat)s

    Raises
    ------
    NotUnitError
        Unless ``| |q| - 1 | <= 1e-6``.
    UndefinedAxisError
        For ``q = [-1, 0, 0, 0]`` (a 360-degree turn) and a non-integer alpha.

    Examples
    --------
    >>> [round(c, 12) for c in pow(make_x_rotation(90), 0.5)]   # half of 90 degrees
    [0.923879532511, 0.382683432365, 0.0, 0.0]
    >>> pow([-1, 0, 0, 0], 3)                                   # cos(3 pi)
    (-1.0, 0.0, 0.0, 0.0)
    """
    xp = backend(q, alpha)
    return xp.run(_pow, xp.vec(q, 4, "q"), xp.number(alpha, "alpha"))


def _slerp_power(xp, q0, q1, alpha):
    F.check_unit(xp, q0, "q0")
    F.check_unit(xp, q1, "q1")
    return F.slerp_power(xp, q0, q1, alpha)


def _slerp_formula(xp, q0, q1, alpha):
    F.check_unit(xp, q0, "q0")
    F.check_unit(xp, q1, "q1")
    return F.slerp_formula(xp, q0, q1, alpha)


_SLERP = {"power": _slerp_power, "formula": _slerp_formula}


@shared_doc
def slerp(q0, q1, alpha, method: str = "power"):
    """Spherical linear interpolation of unit quaternions, the short way.

    The frames in between two orientations q0 and q1 should turn about one
    fixed axis at constant speed, whatever the world frame (left invariance)
    and the object frame (right invariance). The *transition* ``q1 q0^-1``
    is the rotation that takes q0 to q1; doing a fraction alpha of it gives

        slerp(q0, q1, alpha) = pow(cn(q1 q0^-1), alpha) q0      (method="power")

    ``cn`` (conditional negation, ``w >= 0``) picks the short way: of the two
    quaternions of the transition, the one that turns at most 180 degrees.
    alpha = 0 gives q0, alpha = 1 gives q1 (or -q1, the same rotation);
    alpha may lie outside [0, 1] (extrapolation).

    The same frames lie on the great circle through q0 and q1 on the unit
    sphere of R^4: with ``W`` the angle between q0 and q1 (after negating q1
    when ``q0 . q1 < 0``),

        sin((1 - alpha) W) / sin W  q0  +  sin(alpha W) / sin W  q1     (method="formula")

    gives the same quaternion, sign included; near ``W = 0`` it falls back to
    lerp + normalize, which is exact there to O(W^3).

    Edge cases: ``slerp(q, q, a) = q``; ``slerp(q, -q, a) = q`` (the same
    rotation: no turn at all); a transition of exactly 180 degrees (``w = 0``,
    left alone by cn) turns the way its vector part points; tiny angles survive
    (pow uses atan2).

    Parameters
    ----------
    q0, q1 : sequence of 4 floats, or array_like of shape (..., 4)
        Unit quaternions; arrays broadcast.
    alpha : float, or array_like of shape (...)
    method : {"power", "formula"}

    %(returns_quat)s

    Raises
    ------
    NotUnitError
        Unless q0 and q1 are unit (within 1e-6).
    OutOfRangeError
        For an unknown method.

    Examples
    --------
    >>> q = slerp(make_z_rotation(0), make_z_rotation(90), 0.5)
    >>> [round(c, 12) for c in q]            # a 45-degree turn about z
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    >>> [round(c, 12) for c in slerp(make_z_rotation(0), make_z_rotation(90), 0.5, "formula")]
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    >>> slerp([1, 0, 0, 0], [-1, 0, 0, 0], 0.5)  # -1 is the identity: stay put
    (1.0, 0.0, 0.0, 0.0)
    """
    formula = _SLERP.get(method) if isinstance(method, str) else None
    if formula is None:
        raise OutOfRangeError(f'method must be "power" or "formula", got {method!r}')
    xp = backend(q0, q1, alpha)
    return xp.run(formula, xp.vec(q0, 4, "q0"), xp.vec(q1, 4, "q1"), xp.number(alpha, "alpha"))


def _lerp(xp, q0, q1, alpha, short_way):
    F.check_unit(xp, q0, "q0")
    F.check_unit(xp, q1, "q1")
    return F.lerp(xp, q0, q1, alpha, short_way)


@shared_doc
def lerp(q0, q1, alpha, short_way: bool = True):
    """``normalize((1 - alpha) q0 + alpha q1)``: the cheap stand-in for slerp.

    With ``short_way`` (the default) q1 is first negated when ``q0.q1 < 0``, so
    the blend follows the short arc. Same path as slerp, but not at constant
    speed.

    Parameters
    ----------
    q0, q1 : sequence of 4 floats, or array_like of shape (..., 4)
        Unit quaternions.
    alpha : float, or array_like of shape (...)
    short_way : bool

    %(returns_quat)s

    Raises
    ------
    NotUnitError
        Unless q0 and q1 are unit.
    ZeroNormError
        Where the blend passes through zero.

    Examples
    --------
    >>> [round(c, 12) for c in lerp(make_z_rotation(0), make_z_rotation(90), 0.5)]
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    """
    xp = backend(q0, q1, alpha)
    return xp.run(_lerp, xp.vec(q0, 4, "q0"), xp.vec(q1, 4, "q1"),
                  xp.number(alpha, "alpha"), bool(short_way))


def _blend(xp, q, w):
    """normalize(sum_i w_i s_i q_i) over the last axis of components q and weights w."""
    F.check_unit(xp, q, "quats")
    # Weights of any size: scaled by one power of two (the direction does not change).
    top = w.max(axis=-1, keepdims=True)
    w = np.ldexp(w, np.where(top > F._SQ_HI, -np.frexp(top)[1], 0))
    first = tuple(c[..., :1] for c in q)
    s = np.where(F._dot(q, first) < 0, -w, w)
    return F.normalize(xp, tuple((s * c).sum(axis=-1) for c in q), "the weighted sum")


def _blend_inputs(quats, weights):
    """(quats as an array (..., n, 4), weights (..., n)), checked."""
    from ._num import _array

    if not isinstance(quats, np.ndarray) and not isinstance(weights, np.ndarray):
        qs = [PY.vec(q, 4, f"quats[{i}]") for i, q in enumerate(quats)]
        try:
            ws = [float(w) for w in weights]
        except (TypeError, ValueError, OverflowError):
            raise OutOfRangeError("weights must be a list of finite numbers") from None
        if not qs or len(qs) != len(ws):
            raise OutOfRangeError(
                f"quats and weights must have the same length >= 1 (got {len(qs)} and {len(ws)})")
        quats, weights = qs, ws
    q = _array(quats, 4, "quats")
    w = np.asarray(weights, dtype=float)
    if q.ndim < 2 or w.shape != q.shape[:-1] or q.shape[-2] < 1:
        raise OutOfRangeError(f"weights must have shape {q.shape[:-1]} to match quats")
    if not np.isfinite(w).all() or (w < 0).any() or not (w.max(axis=-1) > 0).all():
        raise OutOfRangeError("weights must be finite, >= 0, and have a positive sum")
    return q, w


@shared_doc
def blend(quats, weights):
    """Weighted blend of n unit quaternions: ``normalize(sum w_i s_i q_i)``.

    Each ``q_i`` is first aligned in sign with the first (``s_i = -1`` where
    ``q_i . q_0 < 0``). The blend runs on numpy for single values too, so both
    kinds of input give the same numbers.

    Parameters
    ----------
    quats : list of n quaternions, or array_like of shape (..., n, 4)
        Unit quaternions, n >= 1.
    weights : list of n floats, or array_like of shape (..., n)
        Finite, >= 0, with a positive sum (of any size).

    %(returns_quat)s

    Raises
    ------
    OutOfRangeError
        For weights that do not match quats or are not >= 0 with a positive sum.
    NotUnitError
        Unless every q_i is unit.
    ZeroNormError
        Where the weighted sum is (nearly) zero.

    Examples
    --------
    >>> [round(c, 12) for c in blend([make_z_rotation(0), make_z_rotation(90)], [1, 1])]
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    """
    xp = backend(quats, weights)
    q, w = _blend_inputs(quats, weights)
    # A sum over the n axis, not an element-wise formula: it runs on whole arrays.
    out = np.stack(_blend(NP, tuple(q[..., i] for i in range(4)), w), axis=-1)
    if not np.isfinite(out).all():
        raise OutOfRangeError("the weighted sum is beyond the range of double precision")
    return tuple(map(float, out)) if xp is PY else out
