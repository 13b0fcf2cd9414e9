"""Quaternions ``[w, x, y, z]`` (scalar first, the book's ``[omega; c]``).

Gortler, *Foundations of 3D Computer Graphics*, chapter 7. A rotation by
``theta`` about the unit axis ``k`` is ``[cos(theta/2), sin(theta/2) k]``;
``q`` and ``-q`` are the same rotation.

Every function takes a single quaternion as a list/tuple (and returns a tuple
of floats, on a plain-Python path) or numpy arrays of shape ``(..., 4)`` (and
returns arrays, broadcasting). Inputs are never modified.

>>> multiply(make_x_rotation(90), make_x_rotation(90))  # doctest: +ELLIPSIS
(2.2...e-16, 1.0, 0.0, 0.0)
"""

from __future__ import annotations

import math

from ._num import _PLAIN, NP, PY, _array, _single, backend, components, matrix_array, matrix_cells, scalar
from .errors import NotRotationError, NotUnitError, OutOfRangeError, UndefinedAxisError, ZeroNormError

#: ``|q| <= ZERO_NORM`` counts as zero (the course's ``norm2 <= 1e-16``).
ZERO_NORM = 1e-8
#: A unit quaternion has ``| |q| - 1 | <= UNIT_TOL``.
UNIT_TOL = 1e-6
#: A rotation matrix has ``max |R^T R - I| <= ROTATION_TOL`` and ``det R > 0``.
ROTATION_TOL = 1e-6

IDENTITY = (1.0, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------- formulas
# Private helpers work on component tuples and run unchanged on floats or
# arrays; the public functions below validate, pick the backend and join.

def _mul(a, b):
    # [w1, c1][w2, c2] = [w1 w2 - c1.c2, w1 c2 + w2 c1 + c1 x c2]
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2,
            w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2)


def _norm2(q):
    w, x, y, z = q
    return w * w + x * x + y * y + z * z


def _conj(q):
    w, x, y, z = q
    return (w, -x, -y, -z)


def _neg(q):
    w, x, y, z = q
    return (-w, -x, -y, -z)


def _scale(q, s):
    w, x, y, z = q
    return (w * s, x * s, y * s, z * s)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def _check_nonzero(n2, name, xp, what="quaternion"):
    if xp.any(n2 <= ZERO_NORM * ZERO_NORM):
        raise ZeroNormError(
            f"{name} is (nearly) the zero {what}, which has no direction "
            f"(norm <= {ZERO_NORM:g}); it cannot be normalized or inverted")


# | |q| - 1 | <= UNIT_TOL  <=>  (1 - UNIT_TOL)^2 <= |q|^2 <= (1 + UNIT_TOL)^2: no sqrt needed.
_UNIT_LO, _UNIT_HI = (1.0 - UNIT_TOL) ** 2, (1.0 + UNIT_TOL) ** 2


def _check_unit(q, name, xp):
    n2 = _norm2(q)
    bad = (n2 < _UNIT_LO) | (n2 > _UNIT_HI)
    if xp.any(bad):
        n2 = n2 if xp is PY else n2[bad].flat[0]
        raise NotUnitError(
            f"{name} must be a unit quaternion (a rotation), but its norm is {math.sqrt(n2):.9g}; "
            f"normalize it first (divide by its norm)")


def _normalize(q, name, xp):
    n2 = _norm2(q)
    _check_nonzero(n2, name, xp)
    return _scale(q, 1.0 / xp.sqrt(n2))


def _inv(q, name, xp):
    n2 = _norm2(q)
    _check_nonzero(n2, name, xp)
    k = 1.0 / n2
    w, x, y, z = q
    return (w * k, -x * k, -y * k, -z * k)


def _cn(q, xp):
    w = q[0]
    s = xp.where(w < 0, -1.0, 1.0)
    return _scale(q, s)


def _pow(q, alpha, name, xp):
    """q^alpha for a unit q: half-angle by atan2 (never acos), so tiny angles survive."""
    w, x, y, z = q
    # |xyz| by hypot, which does not underflow: only an exactly zero vector part has no axis.
    s = xp.hypot3(x, y, z)
    no_axis = s == 0.0
    undefined = no_axis & (w < 0)
    if xp.any(undefined) and xp.any(undefined & (alpha != xp.floor(alpha))):
        raise UndefinedAxisError(
            f"{name} = [-1, 0, 0, 0] is a full turn about no particular axis, so "
            f"q^alpha is only defined for whole-number alpha; apply cn first "
            f"if you meant the identity")
    phi = xp.atan2(s, w)  # half-angle in [0, pi]
    a = alpha * phi
    # Axis first (each |x / s| <= 1), then its length sin(a): sin(a) / s would overflow
    # for a subnormal s. With no axis (x = y = z = 0) the result is [cos(alpha phi), 0, 0, 0]:
    # the identity for w > 0, cos(alpha pi) for w = -1.
    safe = xp.where(no_axis, 1.0, s)
    sa = xp.sin(a)
    return (xp.cos(a), x / safe * sa, y / safe * sa, z / safe * sa)


def _rotate(q, v, n2=None):
    """Vector part of q [0,v] q^-1, for any non-zero q (rotation by q/|q|); n2 = |q|^2 if known."""
    w, x, y, z = q
    vx, vy, vz = v
    s = 2.0 / (_norm2(q) if n2 is None else n2)
    # t = s (u x v);  v' = v + w t + u x t   (expanded q v q^-1)
    tx = s * (y * vz - z * vy)
    ty = s * (z * vx - x * vz)
    tz = s * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def _matrix3(q):
    """Rows of the 3x3 rotation matrix of any non-zero q (scaled by 2/|q|^2)."""
    w, x, y, z = q
    s = 2.0 / _norm2(q)
    xx, yy, zz = x * x * s, y * y * s, z * z * s
    xy, xz, yz = x * y * s, x * z * s, y * z * s
    wx, wy, wz = w * x * s, w * y * s, w * z * s
    return ((1.0 - yy - zz, xy - wz, xz + wy),
            (xy + wz, 1.0 - xx - zz, yz - wx),
            (xz - wy, yz + wx, 1.0 - xx - yy))


# ---------------------------------------------------------------- arguments for NP.map

def _q(value, name, n=4):
    """(validated array, n): an argument of NP.map split into n components."""
    return _array(value, n, name), n


def _s(value):
    """A scalar parameter as an NP.map argument: per-element array, or one float."""
    return (value, 0) if hasattr(value, "shape") else (value, None)


# ---------------------------------------------------------------- basics

def multiply(a, b):
    """The quaternion product ``a b`` (rotation ``a`` after rotation ``b``).

    ``[w1, c1][w2, c2] = [w1 w2 - c1.c2, w1 c2 + w2 c1 + c1 x c2]``. Not
    commutative: ``multiply(i, j) = k`` but ``multiply(j, i) = -k``. Any
    quaternions (unit or not); ``|a b| = |a| |b|``.

    >>> multiply([0, 1, 0, 0], [0, 0, 1, 0])    # i j = k
    (0, 0, 0, 1)
    >>> multiply(make_z_rotation(90), make_z_rotation(90))[3]   # 90 + 90 degrees about z
    1.0
    """
    # The single-value path, tested inline first: it is the hot case.
    if (type(a) in _PLAIN and type(b) in _PLAIN) or backend(a, b) is PY:
        return _mul(_single(a, 4, "a"), _single(b, 4, "b"))
    return NP.map(_mul, _q(a, "a"), _q(b, "b"))


def conjugate(q):
    """``[w, -x, -y, -z]``: the inverse of a unit quaternion."""
    xp = backend(q)
    q = components(q, 4, "q", xp)
    return xp.join(_conj(q))


def norm(q):
    """``sqrt(w^2 + x^2 + y^2 + z^2)``; a float, or an array of shape ``(...)``."""
    xp = backend(q)
    q = components(q, 4, "q", xp)
    return xp.sqrt(_norm2(q))


def normalize(q):
    """``q / |q|``. Raises ZeroNormError when ``|q| <= 1e-8``."""
    if backend(q) is PY:
        return _normalize(_single(q, 4, "q"), "q", PY)
    return NP.map(lambda c: _normalize(c, "q", NP), _q(q, "q"))


def inverse(q):
    """``conj(q) / |q|^2``: the multiplicative inverse, for unit and non-unit q.

    For a unit quaternion this is the conjugate ``[cos(theta/2), -sin(theta/2) k]``.
    Raises ZeroNormError for a zero quaternion (``|q| <= 1e-8``).

    >>> inverse([2, 0, 0, 2])          # conj / |q|^2 = [2, 0, 0, -2] / 8
    (0.25, 0.0, 0.0, -0.25)
    """
    if backend(q) is PY:
        return _inv(_single(q, 4, "q"), "q", PY)
    return NP.map(lambda c: _inv(c, "q", NP), _q(q, "q"))


def cn(q):
    """Conditional negation: ``-q`` if ``w < 0``, else ``q`` (``w == 0`` is left alone).

    Same rotation, but with the half-angle in [-90, 90] degrees, so that ``pow``
    of the result turns the short way (at most 180 degrees).
    """
    xp = backend(q)
    q = components(q, 4, "q", xp)
    return xp.join(_cn(q, xp))


def apply(q, c):
    """``q * c`` for a Cvec4 ``c = [x, y, z, w]``: rotate, copying ``w`` through.

    The 3-vector part is the vector part of ``q [0, c] q^-1``. ``q`` need not
    be unit (the inverse cancels its length); ``w = 0`` is a vector, ``w = 1``
    a point, and a rotation moves both alike. Raises ZeroNormError for a zero q.

    >>> [round(c, 12) for c in apply(make_z_rotation(90), [1, 0, 0, 1])]   # x -> y
    [0.0, 1.0, 0.0, 1]
    """
    if (type(q) in _PLAIN and type(c) in _PLAIN) or backend(q, c) is PY:
        return _apply(_single(q, 4, "q"), _single(c, 4, "v"), PY)
    return NP.map(lambda u, v: _apply(u, v, NP), _q(q, "q"), _q(c, "v"))


def _apply(q, c, xp):
    n2 = _norm2(q)
    _check_nonzero(n2, "q", xp)
    return _rotate(q, c[:3], n2) + (c[3],)


# ---------------------------------------------------------------- making rotations

def _axis_rotation(index, angle_deg):
    xp = backend(angle_deg)
    a = scalar(angle_deg, "angle_deg", xp)
    h = xp.radians(a) * 0.5
    parts = [0.0 * h, 0.0 * h, 0.0 * h]
    parts[index] = xp.sin(h)
    return xp.join((xp.cos(h), *parts))


def make_x_rotation(angle_deg):
    """The book's ``makeXRotation(deg)``: ``[cos(t/2), sin(t/2), 0, 0]``, t in degrees."""
    return _axis_rotation(0, angle_deg)


def make_y_rotation(angle_deg):
    """The book's ``makeYRotation(deg)``: ``[cos(t/2), 0, sin(t/2), 0]``."""
    return _axis_rotation(1, angle_deg)


def make_z_rotation(angle_deg):
    """The book's ``makeZRotation(deg)``: ``[cos(t/2), 0, 0, sin(t/2)]``."""
    return _axis_rotation(2, angle_deg)


def make_rotation(axis: str, angle_deg):
    """``make_x/y/z_rotation`` chosen by name: ``axis`` is ``"x"``, ``"y"`` or ``"z"``."""
    try:
        index = "xyz".index(axis) if isinstance(axis, str) and len(axis) == 1 else -1
    except ValueError:
        index = -1
    if index < 0:
        raise OutOfRangeError(f'axis must be "x", "y" or "z", got {axis!r}')
    return _axis_rotation(index, angle_deg)


def from_axis_angle(axis, angle_deg):
    """``[cos(theta/2), sin(theta/2) k]`` with ``k = axis/|axis|``; theta in degrees.

    Raises ZeroNormError for a zero axis.
    """
    xp = backend(axis, angle_deg)
    k = components(axis, 3, "axis", xp)
    a = scalar(angle_deg, "angle_deg", xp)
    n2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2]
    _check_nonzero(n2, "axis", xp, what="vector")
    h = xp.radians(a) * 0.5
    s = xp.sin(h) / xp.sqrt(n2)
    return xp.join((xp.cos(h), k[0] * s, k[1] * s, k[2] * s))


def to_axis_angle(q):
    """``(axis, angle_deg)`` of a unit q, with ``theta = 2 atan2(|xyz|, w)`` in [0, 360].

    ``axis`` is the unit vector part, or ``None`` when ``x = y = z = 0``
    (the identity, or ``-1``: a turn of 360 degrees). For arrays, rows with
    no axis get ``[0, 0, 0]``. atan2, not acos: a 2e-8 rad turn survives.
    """
    xp = backend(q)
    q = components(q, 4, "q", xp)
    _check_unit(q, "q", xp)
    w, x, y, z = q
    s = xp.hypot3(x, y, z)  # no underflow: a subnormal vector part still has its axis
    angle = xp.degrees(2.0 * xp.atan2(s, w))
    if xp is PY:
        return (None if s == 0.0 else (x / s, y / s, z / s)), angle
    safe = xp.where(s == 0.0, 1.0, s)
    return xp.join((x / safe, y / safe, z / safe)), angle


# ---------------------------------------------------------------- matrices

def to_matrix(q):
    """The 4x4 rotation matrix (row-major, column vectors) of the rotation ``q/|q|``.

    Any non-zero q is accepted; ``q`` and ``-q`` give the same matrix. With
    ``s = 2/|q|^2`` the 3x3 part is::

        [1 - s(y^2 + z^2)   s(xy - wz)          s(xz + wy)       ]
        [s(xy + wz)         1 - s(x^2 + z^2)    s(yz - wx)       ]
        [s(xz - wy)         s(yz + wx)          1 - s(x^2 + y^2) ]

    >>> to_matrix([0, 0, 0, 1])[0]       # 180 degrees about z: x -> -x
    (-1.0, 0.0, 0.0, 0.0)
    """
    if backend(q) is PY:
        q = _single(q, 4, "q")
        _check_nonzero(_norm2(q), "q", PY)
        r = _matrix3(q)
        return (r[0] + (0.0,), r[1] + (0.0,), r[2] + (0.0,), (0.0, 0.0, 0.0, 1.0))
    arr = _array(q, 4, "q")

    def cells(q):
        _check_nonzero(_norm2(q), "q", NP)
        r = _matrix3(q)
        return r[0] + (0.0,) + r[1] + (0.0,) + r[2] + (0.0, 0.0, 0.0, 0.0, 1.0)

    return NP.map(cells, (arr, 4)).reshape(arr.shape[:-1] + (4, 4))


def rotation_error(m, xp):
    """(max |R^T R - I|, det R) of the 3x3 part of matrix rows ``m``."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = (row[:3] for row in m[:3])
    # R^T R is symmetric: its 6 entries on and above the diagonal are all of it.
    err = xp.max_abs(a0 * a0 + b0 * b0 + c0 * c0 - 1.0,
                     a1 * a1 + b1 * b1 + c1 * c1 - 1.0,
                     a2 * a2 + b2 * b2 + c2 * c2 - 1.0,
                     a0 * a1 + b0 * b1 + c0 * c1,
                     a0 * a2 + b0 * b2 + c0 * c2,
                     a1 * a2 + b1 * b2 + c1 * c2)
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return err, det


def check_rotation(m, n, name, xp):
    """Raise NotRotationError unless rows ``m`` (n x n) are a rotation (4x4: rigid)."""
    err, det = rotation_error(m, xp)
    if xp.any(err > ROTATION_TOL) or xp.any(det <= 0):
        raise NotRotationError(
            f"{name} is not a rotation matrix: its columns must be orthonormal "
            f"(max |R^T R - I| <= {ROTATION_TOL:g}) with determinant +1 "
            f"(a reflection or a scaled matrix is not a rotation)")
    if n == 4:
        bottom = m[3]
        bad = xp.abs(bottom[0]) + xp.abs(bottom[1]) + xp.abs(bottom[2]) + xp.abs(bottom[3] - 1.0)
        if xp.any(bad > ROTATION_TOL):
            raise NotRotationError(f"{name} must have the bottom row [0, 0, 0, 1]")


def from_matrix(m):
    """The unit quaternion of a 3x3 or 4x4 rotation matrix (a 4x4's translation is ignored).

    Shepperd's method: take the square root of whichever of 4w^2, 4x^2, 4y^2,
    4z^2 is largest (never a small, inaccurate one), the other components by
    division. The sign is fixed so that ``w >= 0``; where ``|w| <= 1e-12``
    (a 180-degree turn) the first of x, y, z with magnitude > 1e-12 is positive.
    Raises NotRotationError for anything that is not a rotation
    (``max |R^T R - I| > 1e-6``, ``det R <= 0``, or a 4x4 bottom row other
    than ``[0, 0, 0, 1]``).

    >>> from_matrix([[-1, 0, 0], [0, -1, 0], [0, 0, 1]])   # 180 degrees about z
    (0.0, 0.0, 0.0, 1.0)
    """
    if backend(m) is PY:
        rows, n = matrix_cells(m, "matrix", PY)
        check_rotation(rows, n, "matrix", PY)
        return _from_rows(rows, PY)
    arr, n = matrix_array(m, "matrix")

    def body(cells):
        rows = tuple(cells[i * n:(i + 1) * n] for i in range(n))
        check_rotation(rows, n, "matrix", NP)
        return _from_rows(rows, NP)

    return NP.map(body, (arr.reshape(arr.shape[:-2] + (n * n,)), n * n))


def _from_rows(rows, xp):
    """Shepperd's method on the rows of a rotation matrix."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (r[:3] for r in rows[:3])
    t = m00 + m11 + m22
    # K[i][j] = 4 q_i q_j for q = (w, x, y, z): the diagonal from the trace, the rest
    # from sums and differences of opposite off-diagonal entries.
    c0, c1, c2, c3 = 1.0 + t, 1.0 + 2.0 * m00 - t, 1.0 + 2.0 * m11 - t, 1.0 + 2.0 * m22 - t
    d0, d1, d2 = m21 - m12, m02 - m20, m10 - m01  # 4wx, 4wy, 4wz
    s0, s1, s2 = m01 + m10, m02 + m20, m12 + m21  # 4xy, 4xz, 4yz
    k = ((c0, d0, d1, d2), (d0, c1, s0, s1), (d1, s0, c2, s2), (d2, s1, s2, c3))
    # Row i of K divided by 2 sqrt(K_ii) = 4 |q_i| is q (times the sign of q_i), and it is
    # accurate for the row with the largest diagonal: K_ii >= 1 there, since sum K_ii = 4.
    if xp is PY:
        row = k[max(range(4), key=(c0, c1, c2, c3).__getitem__)]
        big = max(c0, c1, c2, c3)
    else:
        row, big = k[0], c0
        for i in (1, 2, 3):
            take = k[i][i] > big
            row = tuple(xp.where(take, u, v) for u, v in zip(k[i], row))
            big = xp.fmax(big, k[i][i])
    q = _scale(row, 0.5 / xp.sqrt(big))
    return _canonical_sign(_normalize(q, "matrix", xp), xp)


def _canonical_sign(q, xp, eps=1e-12):
    """w >= 0; where |w| <= eps, the first of x, y, z with |.| > eps positive."""
    w, x, y, z = q
    small = xp.abs(w) <= eps
    lead = xp.where(small, xp.where(xp.abs(x) > eps, x, xp.where(xp.abs(y) > eps, y, z)), w)
    s = xp.where(lead < 0, -1.0, 1.0)
    # A w of size <= eps is noise: keep it >= 0 too, so that "w >= 0" holds everywhere.
    return (xp.where(small, xp.abs(w), w * s), x * s, y * s, z * s)


# ---------------------------------------------------------------- power and interpolation

def pow(q, alpha):  # noqa: A001 - the book's name
    """``q^alpha`` of a unit q: the same axis, ``alpha`` times the angle.

    Axis ``k = normalize(x, y, z)``, half-angle ``phi = atan2(|xyz|, w)`` in
    [0, pi] (atan2, not acos, so a 2e-8 rad rotation survives); the result is
    ``[cos(alpha phi), sin(alpha phi) k]``. With no axis (x = y = z = 0) the
    identity stays the identity, and ``[-1, 0, 0, 0]`` (a 360-degree turn)
    raises UndefinedAxisError unless alpha is a whole number. ``pow`` does
    not pick the short way: apply ``cn`` first for that. Raises NotUnitError
    for a non-unit q (it is not normalized for you).

    >>> [round(c, 12) for c in pow(make_x_rotation(90), 0.5)]   # half of 90 degrees
    [0.923879532511, 0.382683432365, 0.0, 0.0]
    >>> pow([-1, 0, 0, 0], 3)                                   # cos(3 pi)
    (-1.0, 0.0, 0.0, 0.0)
    """
    xp = backend(q, alpha)
    a = scalar(alpha, "alpha", xp)
    if xp is PY:
        return _pow_checked(_single(q, 4, "q"), a, PY)
    return NP.map(lambda c, s: _pow_checked(c, s, NP), _q(q, "q"), _s(a))


def _pow_checked(q, a, xp):
    _check_unit(q, "q", xp)
    return _pow(q, a, "q", xp)


def _slerp_power(q0, q1, a, xp):
    # slerp(q0, q1, a) = pow(cn(q1 q0^-1), a) q0 ; the transition is not re-checked.
    transition = _cn(_mul(q1, _inv(q0, "q0", xp)), xp)
    return _mul(_pow(transition, a, "q1 q0^-1", xp), q0)


def _slerp_formula(q0, q1, a, xp):
    # sin((1-a) W)/sin W q0 + sin(a W)/sin W q1, on the short arc (q1 flipped when q0.q1 < 0).
    d = _dot(q0, q1)
    q1 = _scale(q1, xp.where(d < 0, -1.0, 1.0))
    # W from a well-conditioned atan2 of |q1 - q0| and |q1 + q0| (acos loses small W).
    diff = tuple(u - v for u, v in zip(q1, q0))
    summ = tuple(u + v for u, v in zip(q1, q0))
    omega = 2.0 * xp.atan2(xp.sqrt(_norm2(diff)), xp.sqrt(_norm2(summ)))
    tiny = omega < 1e-6  # sin W ~ 0: lerp + normalize is exact to O(W^3)
    so = xp.where(tiny, 1.0, xp.sin(omega))
    k0 = xp.where(tiny, 1.0 - a, xp.sin((1.0 - a) * omega) / so)
    k1 = xp.where(tiny, a, xp.sin(a * omega) / so)
    out = tuple(k0 * u + k1 * v for u, v in zip(q0, q1))
    return _scale(out, xp.where(tiny, 1.0 / xp.sqrt(_norm2(out)), 1.0))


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
    (pow uses atan2). q0 and q1 must be unit (NotUnitError otherwise).
    Arrays ``(..., 4)`` and an alpha of shape ``(...)`` broadcast.

    >>> q = slerp(make_z_rotation(0), make_z_rotation(90), 0.5)
    >>> [round(c, 12) for c in q]            # a 45-degree turn about z
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    >>> [round(c, 12) for c in slerp(make_z_rotation(0), make_z_rotation(90), 0.5, "formula")]
    [0.923879532511, 0.0, 0.0, 0.382683432365]
    >>> slerp([1, 0, 0, 0], [-1, 0, 0, 0], 0.5)  # -1 is the identity: stay put
    (1.0, 0.0, 0.0, 0.0)
    """
    if method == "power":
        how = _slerp_power
    elif method == "formula":
        how = _slerp_formula
    else:
        raise OutOfRangeError(f'method must be "power" or "formula", got {method!r}')
    xp = backend(q0, q1, alpha)
    a = scalar(alpha, "alpha", xp)
    if xp is PY:
        return _slerp_checked(_single(q0, 4, "q0"), _single(q1, 4, "q1"), a, how, PY)
    return NP.map(lambda u, v, s: _slerp_checked(u, v, s, how, NP), _q(q0, "q0"), _q(q1, "q1"), _s(a))


def _slerp_checked(q0, q1, alpha, how, xp):
    _check_unit(q0, "q0", xp)
    _check_unit(q1, "q1", xp)
    return how(q0, q1, alpha, xp)


def lerp(q0, q1, alpha, short_way: bool = True):
    """``normalize((1 - alpha) q0 + alpha q1)``: the cheap stand-in for slerp.

    With ``short_way`` (the default) q1 is first negated when ``q0.q1 < 0``, so
    the blend follows the short arc. Same path as slerp, but not at constant
    speed. Raises ZeroNormError where the blend passes through zero.
    """
    xp = backend(q0, q1, alpha)
    a = scalar(alpha, "alpha", xp)

    def body(a0, a1, s):
        _check_unit(a0, "q0", xp)
        _check_unit(a1, "q1", xp)
        if short_way:
            a1 = _scale(a1, xp.where(_dot(a0, a1) < 0, -1.0, 1.0))
        out = tuple((1.0 - s) * u + s * v for u, v in zip(a0, a1))
        return _normalize(out, "(1 - alpha) q0 + alpha q1", xp)

    if xp is PY:
        return body(_single(q0, 4, "q0"), _single(q1, 4, "q1"), a)
    return NP.map(body, _q(q0, "q0"), _q(q1, "q1"), _s(a))


def blend(quats, weights):
    """Weighted blend of n unit quaternions: ``normalize(sum w_i s_i q_i)``.

    Each ``q_i`` is first aligned in sign with the first (``s_i = -1`` where
    ``q_i . q_0 < 0``). Weights must be >= 0 with a positive sum. ``quats`` is a
    list of quaternions (or an array ``(..., n, 4)`` with weights ``(..., n)``).
    """
    import numpy as np

    if not isinstance(quats, np.ndarray) and not isinstance(weights, np.ndarray):
        qs = [components(q, 4, f"quats[{i}]", PY) for i, q in enumerate(quats)]
        try:
            ws = [float(w) for w in weights]
        except (TypeError, ValueError):
            raise OutOfRangeError("weights must be a list of numbers") from None
        if not qs or len(qs) != len(ws):
            raise OutOfRangeError(
                f"quats and weights must have the same length >= 1 (got {len(qs)} and {len(ws)})")
        if any(not math.isfinite(w) or w < 0 for w in ws) or sum(ws) <= 0:
            raise OutOfRangeError("weights must be finite, >= 0, and have a positive sum")
        for i, q in enumerate(qs):
            _check_unit(q, f"quats[{i}]", PY)
        acc = [0.0] * 4
        for q, w in zip(qs, ws):
            s = -w if _dot(q, qs[0]) < 0 else w
            acc = [c + s * u for c, u in zip(acc, q)]
        return PY.join(_normalize(tuple(acc), "the weighted sum", PY))
    from ._num import NP, _array
    q = _array(quats, 4, "quats")
    w = np.asarray(weights, dtype=float)
    if q.ndim < 2 or w.shape != q.shape[:-1] or q.shape[-2] < 1:
        raise OutOfRangeError(f"weights must have shape {q.shape[:-1]} to match quats")
    if not np.isfinite(w).all() or (w < 0).any() or (w.sum(axis=-1) <= 0).any():
        raise OutOfRangeError("weights must be finite, >= 0, and have a positive sum")
    comps = tuple(q[..., i] for i in range(4))
    _check_unit(comps, "quats", NP)
    first = tuple(c[..., :1] for c in comps)
    s = np.where(_dot(comps, first) < 0, -w, w)
    acc = tuple((s * c).sum(axis=-1) for c in comps)
    return NP.join(_normalize(acc, "the weighted sum", NP))
