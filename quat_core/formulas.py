"""The chapter's quaternion formulas on components, for both backends.

Each formula takes the backend ``xp`` first (``PY`` or ``NP``, see ``_num``),
then quaternions as component tuples ``(w, x, y, z)``, and returns components.
The public functions of ``quat`` validate their inputs and run one of these;
``rbt``, ``euler`` and ``interpolation`` compose them. A formula checks only what
its math needs (a zero norm, a unit input), with ``name`` for the message.

Big numbers (scale before squaring): ``w^2 + x^2 + y^2 + z^2`` overflows for
components beyond about 1e154 and loses precision below about 1e-154. Where a
formula needs that sum it scales the quaternion by a power of two whenever the
plain sum leaves ``[2^-960, 2^960]``. A power of two scales exactly, so the
answer is the one the plain formula gives wherever that one does not overflow,
and the right one where it would: ``normalize([1e155, 0, 0, 0]) = [1, 0, 0, 0]``.

>>> from quat_core._num import PY
>>> mul(PY, (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))    # i j = k
(0.0, 0.0, 0.0, 1.0)
>>> normalize(PY, (1e155, 0.0, 0.0, 0.0))
(1.0, 0.0, 0.0, 0.0)
"""

from __future__ import annotations

import math

from .errors import NotRotationError, NotUnitError, OutOfRangeError, UndefinedAxisError, ZeroNormError

#: ``|q| <= ZERO_NORM`` counts as zero (the course's ``norm2 <= 1e-16``).
ZERO_NORM = 1e-8
#: A unit quaternion has ``| |q| - 1 | <= UNIT_TOL``.
UNIT_TOL = 1e-6
#: A rotation matrix has ``max |R^T R - I| <= ROTATION_TOL`` and ``det R > 0``.
ROTATION_TOL = 1e-6

# | |q| - 1 | <= UNIT_TOL  <=>  (1 - UNIT_TOL)^2 <= |q|^2 <= (1 + UNIT_TOL)^2: no sqrt needed.
_UNIT_LO, _UNIT_HI = (1.0 - UNIT_TOL) ** 2, (1.0 + UNIT_TOL) ** 2
# A sum of squares in [_SQ_LO, _SQ_HI] is exact to rounding; outside it, scale first.
_SQ_LO, _SQ_HI = 2.0 ** -960, 2.0 ** 960
#: |alpha times an angle| (radians) beyond which its rounding (2^-53 of it) is over 8e-6:
#: pow and slerp answer OutOfRangeError there rather than a rotation by a rounding error.
ANGLE_LIMIT = 2.0 ** 36


def check_angle(xp, angle, what, limit=ANGLE_LIMIT):
    """OutOfRangeError where ``|angle| > limit`` (radians): its sine would be noise."""
    if not xp.all(xp.abs(angle) <= limit):
        raise OutOfRangeError(
            f"{what} is beyond {limit:.0f} radians, where a double no longer holds "
            f"the angle to {limit * 2.0 ** -53:.0e}; give a smaller alpha")


# ---------------------------------------------------------------- small helpers (no xp)

def _norm2(q):
    w, x, y, z = q
    return w * w + x * x + y * y + z * z


def _scale(q, s):
    w, x, y, z = q
    return (w * s, x * s, y * s, z * s)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def _scaled(xp, v, n2, small_too=False):
    """``(v 2^k, |v 2^k|^2, k)``: v scaled by a power of two where ``n2 = |v|^2`` overflowed.

    k is 0 where n2 lies in the safe range (and, unless ``small_too``, where it is
    small: a tiny v is a zero one to the callers that normalize or invert). Elsewhere
    2^k brings the largest component into [0.5, 1).
    """
    out = (n2 > _SQ_HI) | (n2 < _SQ_LO) if small_too else n2 > _SQ_HI
    if not xp.any(out):
        return v, n2, 0
    k = xp.where(out, -xp.pow2_exponent(xp.max_abs(*v)), 0)
    v = tuple(xp.ldexp(c, k) for c in v)
    return v, sum(c * c for c in v), k


# ---------------------------------------------------------------- checks

def check_nonzero(xp, n2, name, what="quaternion"):
    """ZeroNormError where ``n2 = |q|^2 <= 1e-16`` (``|q| <= 1e-8``)."""
    if xp.any(n2 <= ZERO_NORM * ZERO_NORM):
        raise ZeroNormError(
            f"{name} is (nearly) the zero {what}, which has no direction "
            f"(norm <= {ZERO_NORM:g}); it cannot be normalized or inverted")


def check_unit(xp, q, name):
    """NotUnitError unless ``| |q| - 1 | <= 1e-6`` everywhere."""
    n2 = _norm2(q)
    ok = (_UNIT_LO <= n2) & (n2 <= _UNIT_HI)
    if not xp.all(ok):
        norm = math.hypot(*xp.first_failing(q, ok))  # hypot: a norm of 1e200 is told as it is
        raise NotUnitError(
            f"{name} must be a unit quaternion (a rotation), but its norm is {norm:.9g}; "
            f"normalize it first (divide by its norm)")


def rotation_error(xp, rows):
    """(max |R^T R - I|, det R) of the 3x3 part of matrix ``rows``."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = (row[:3] for row in rows[:3])
    # R^T R is symmetric: its 6 entries on and above the diagonal are all of it.
    err = xp.max_abs(a0 * a0 + b0 * b0 + c0 * c0 - 1.0,
                     a1 * a1 + b1 * b1 + c1 * c1 - 1.0,
                     a2 * a2 + b2 * b2 + c2 * c2 - 1.0,
                     a0 * a1 + b0 * b1 + c0 * c1,
                     a0 * a2 + b0 * b2 + c0 * c2,
                     a1 * a2 + b1 * b2 + c1 * c2)
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return err, det


def check_rotation(xp, rows, name):
    """NotRotationError unless ``rows`` (3x3 or 4x4) are a rotation (a 4x4: rigid)."""
    err, det = rotation_error(xp, rows)
    # "all <=" rather than "any >": a NaN (inf - inf, for huge entries) is refused too.
    if not xp.all(err <= ROTATION_TOL) or not xp.all(det > 0):
        raise NotRotationError(
            f"{name} is not a rotation matrix: its columns must be orthonormal "
            f"(max |R^T R - I| <= {ROTATION_TOL:g}) with determinant +1 "
            f"(a reflection or a scaled matrix is not a rotation)")
    if len(rows) == 4:
        bottom = rows[3]
        bad = xp.abs(bottom[0]) + xp.abs(bottom[1]) + xp.abs(bottom[2]) + xp.abs(bottom[3] - 1.0)
        if xp.any(bad > ROTATION_TOL):
            raise NotRotationError(f"{name} must have the bottom row [0, 0, 0, 1]")


def half_angle(xp, angle_deg):
    """Half of ``angle_deg`` in radians, reduced mod 720 degrees first (fmod is exact).

    So a turn of 1e300 degrees is the turn it is: radians(1e300) would be off by more
    than a full turn. Below 720 degrees nothing changes.
    """
    return xp.radians(xp.fmod(angle_deg, 720.0)) * 0.5


# ---------------------------------------------------------------- the algebra

def mul(xp, a, b):
    """``[w1, c1][w2, c2] = [w1 w2 - c1.c2, w1 c2 + w2 c1 + c1 x c2]``."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2,
            w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2)


def conj(xp, q):
    """``[w, -x, -y, -z]``."""
    w, x, y, z = q
    return (w, -x, -y, -z)


def norm(xp, q):
    """``|q|``, scaled first where the squares would overflow or underflow."""
    v, n2, k = _scaled(xp, q, _norm2(q), small_too=True)
    n = xp.sqrt(n2)
    return xp.ldexp(n, -k) if xp.any(k) else n


def normalize(xp, q, name="q"):
    """``q / |q|``; ZeroNormError where ``|q| <= 1e-8``."""
    n2 = _norm2(q)
    check_nonzero(xp, n2, name)
    if xp.any(n2 > _SQ_HI):
        q, n2, _ = _scaled(xp, q, n2)  # q / |q| does not change when q is scaled
    return _scale(q, 1.0 / xp.sqrt(n2))


def inv(xp, q, name="q"):
    """``conj(q) / |q|^2``; ZeroNormError where ``|q| <= 1e-8``."""
    n2 = _norm2(q)
    check_nonzero(xp, n2, name)
    if xp.any(n2 > _SQ_HI):  # huge: (q 2^k)^-1 2^k = q^-1
        q, n2, k = _scaled(xp, q, n2)
        return tuple(xp.ldexp(c, k) for c in inv(xp, q, name))
    s = 1.0 / n2
    w, x, y, z = q
    return (w * s, -x * s, -y * s, -z * s)


def cn(xp, q):
    """Conditional negation: ``-q`` where ``w < 0`` (``w == 0`` is left alone)."""
    return _scale(q, xp.where(q[0] < 0, -1.0, 1.0))


def pow(xp, q, alpha, name="q"):  # noqa: A001 - the book's name
    """``q^alpha`` of a unit q: half-angle by atan2 (never acos), so tiny angles survive."""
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
    check_angle(xp, a, "alpha times the half-angle")
    # Axis first (each |x / s| <= 1), then its length sin(a): sin(a) / s would overflow
    # for a subnormal s. With no axis (x = y = z = 0) the result is [cos(alpha phi), 0, 0, 0]:
    # the identity for w > 0, cos(alpha pi) for w = -1.
    safe = xp.where(no_axis, 1.0, s)
    sa = xp.sin(a)
    return (xp.cos(a), x / safe * sa, y / safe * sa, z / safe * sa)


def _rotate_plain(q, v, n2):
    w, x, y, z = q
    vx, vy, vz = v
    s = 2.0 / n2
    # t = s (u x v);  v' = v + w t + u x t   (expanded q v q^-1)
    tx = s * (y * vz - z * vy)
    ty = s * (z * vx - x * vz)
    tz = s * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def rotate(xp, q, v, n2=None):
    """Vector part of ``q [0, v] q^-1`` for any non-zero q (a rotation by q/|q|).

    ``n2 = |q|^2`` if the caller has it. A huge q is scaled (the rotation does not
    change); a huge v (beyond ~1e307, where ``2 u x v`` overflows) is rotated scaled
    down and scaled back.
    """
    n2 = _norm2(q) if n2 is None else n2
    if xp.any(n2 > _SQ_HI):
        q, n2, _ = _scaled(xp, q, n2)
    out = _rotate_plain(q, v, n2)
    ok = xp.isfinite(out[0]) & xp.isfinite(out[1]) & xp.isfinite(out[2])
    if not xp.all(ok):
        e = xp.where(ok, 0, xp.pow2_exponent(xp.max_abs(*v)))
        small = _rotate_plain(q, tuple(xp.ldexp(c, -e) for c in v), n2)
        out = tuple(xp.ldexp(c, e) for c in small)
    return out


def matrix3(xp, q):
    """Rows of the 3x3 rotation matrix of any non-zero q (scaled by 2/|q|^2)."""
    n2 = _norm2(q)
    if xp.any(n2 > _SQ_HI):
        q, n2, _ = _scaled(xp, q, n2)
    w, x, y, z = q
    s = 2.0 / n2
    xx, yy, zz = x * x * s, y * y * s, z * z * s
    xy, xz, yz = x * y * s, x * z * s, y * z * s
    wx, wy, wz = w * x * s, w * y * s, w * z * s
    return ((1.0 - yy - zz, xy - wz, xz + wy),
            (xy + wz, 1.0 - xx - zz, yz - wx),
            (xz - wy, yz + wx, 1.0 - xx - yy))


def from_rows(xp, rows):
    """The unit quaternion of rotation matrix ``rows`` by Shepperd's method (sign: see below)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (r[:3] for r in rows[:3])
    t = m00 + m11 + m22
    # K[i][j] = 4 q_i q_j for q = (w, x, y, z): the diagonal from the trace, the rest
    # from sums and differences of opposite off-diagonal entries.
    c0, c1, c2, c3 = 1.0 + t, 1.0 + 2.0 * m00 - t, 1.0 + 2.0 * m11 - t, 1.0 + 2.0 * m22 - t
    d0, d1, d2 = m21 - m12, m02 - m20, m10 - m01  # 4wx, 4wy, 4wz
    s0, s1, s2 = m01 + m10, m02 + m20, m12 + m21  # 4xy, 4xz, 4yz
    k = ((c0, d0, d1, d2), (d0, c1, s0, s1), (d1, s0, c2, s2), (d2, s1, s2, c3))
    # Row i of K divided by 2 sqrt(K_ii) = 4 |q_i| is q (times the sign of q_i), and it is
    # accurate for the row with the largest diagonal (the first of equals): K_ii >= 1 there,
    # since sum K_ii = 4.
    row, big = k[0], c0
    for i in (1, 2, 3):
        take = k[i][i] > big
        row = tuple(xp.where(take, u, v) for u, v in zip(k[i], row))
        big = xp.fmax(big, k[i][i])
    q = _scale(row, 0.5 / xp.sqrt(big))
    return canonical_sign(xp, normalize(xp, q, "matrix"))


def canonical_sign(xp, q, eps=1e-12):
    """w >= 0; where |w| <= eps, the first of x, y, z with |.| > eps positive."""
    w, x, y, z = q
    small = xp.abs(w) <= eps
    lead = xp.where(small, xp.where(xp.abs(x) > eps, x, xp.where(xp.abs(y) > eps, y, z)), w)
    s = xp.where(lead < 0, -1.0, 1.0)
    # A w of size <= eps is noise: keep it >= 0 too, so that "w >= 0" holds everywhere.
    return (xp.where(small, xp.abs(w), w * s), x * s, y * s, z * s)


# ---------------------------------------------------------------- interpolation

def slerp_power(xp, q0, q1, alpha):
    """``pow(cn(q1 q0^-1), alpha) q0``; the transition is not re-checked for unit norm."""
    transition = cn(xp, mul(xp, q1, inv(xp, q0, "q0")))
    return mul(xp, pow(xp, transition, alpha, "q1 q0^-1"), q0)


def _lerp_sum(xp, q0, q1, alpha):
    """A vector along ``(1 - alpha) q0 + alpha q1``, for any alpha.

    Outside [0, 1] (extrapolation) it is ``(q0 + alpha (q1 - q0)) 2^-e``, with 2^e
    about ``|alpha (q1 - q0)|`` (at least 1): the same direction, without the
    cancellation of two large terms (``(1 - alpha) q0`` against ``alpha q1``) and
    without overflow (a power of two scales exactly).
    """
    out = tuple((1.0 - alpha) * u + alpha * v for u, v in zip(q0, q1))
    far = (alpha < 0.0) | (alpha > 1.0)
    if not xp.any(far):
        return out
    d = tuple(v - u for u, v in zip(q0, q1))
    md = xp.max_abs(*d)
    ea = xp.pow2_exponent(alpha)
    e = xp.where(md == 0.0, 0, xp.fmax(0, ea + xp.pow2_exponent(md)))
    k = xp.ldexp(alpha, -ea)  # alpha 2^-e = k 2^(ea - e)
    ext = tuple(xp.ldexp(u, -e) + k * xp.ldexp(c, ea - e) for u, c in zip(q0, d))
    return tuple(xp.where(far, f, o) for f, o in zip(ext, out))


def slerp_formula(xp, q0, q1, alpha):
    """``sin((1-a) W)/sin W q0 + sin(a W)/sin W q1`` on the short arc (q1 flipped if q0.q1 < 0).

    The formula holds for unit q0 and q1 only: inputs that are unit within the tolerance
    (1e-6) are taken as their directions, and the result scaled by ``|q0|``, which is what
    the power form gives (its angles come from atan2, blind to the norms). Without that
    the norms' difference was read as an angle, and the sine weights amplified it: q0 =
    [0.9999995, 0, 0, 0], q1 = [1.0000005, 0, 0, 0], alpha = 1e4 gave a norm of 1.0099.
    """
    n0 = xp.sqrt(_norm2(q0))
    q0 = _scale(q0, 1.0 / n0)
    q1 = _scale(q1, 1.0 / xp.sqrt(_norm2(q1)))
    return _scale(_slerp_unit(xp, q0, q1, alpha), n0)


def _slerp_unit(xp, q0, q1, alpha):
    d = _dot(q0, q1)
    q1 = _scale(q1, xp.where(d < 0, -1.0, 1.0))
    # W from a well-conditioned atan2 of |q1 - q0| and |q1 + q0| (acos loses small W).
    diff = tuple(u - v for u, v in zip(q1, q0))
    summ = tuple(u + v for u, v in zip(q1, q0))
    omega = 2.0 * xp.atan2(xp.sqrt(_norm2(diff)), xp.sqrt(_norm2(summ)))
    tiny = omega < 1e-6  # sin W ~ 0: lerp + normalize is exact to O(W^3)
    if xp.all(tiny):  # (a single value, or all of a block)
        return normalize(xp, _lerp_sum(xp, q0, q1, alpha), "the slerp")
    check_angle(xp, xp.where(tiny, 0.0, alpha * omega), "alpha times the angle between q0 and q1")
    so = xp.where(tiny, 1.0, xp.sin(omega))
    k0 = xp.where(tiny, 1.0 - alpha, xp.sin((1.0 - alpha) * omega) / so)
    k1 = xp.where(tiny, alpha, xp.sin(alpha * omega) / so)
    out = tuple(k0 * u + k1 * v for u, v in zip(q0, q1))
    wide = xp.abs(alpha * omega) > 2.0 ** 22  # the two sines drift apart: back onto the sphere
    if xp.any(wide):
        out = tuple(xp.where(wide, c, o) for c, o in zip(normalize(xp, out), out))
    if xp.any(tiny):
        near = _lerp_sum(xp, q0, q1, alpha)
        near, n2, _ = _scaled(xp, near, _norm2(near))
        near = _scale(near, 1.0 / xp.sqrt(n2))
        out = tuple(xp.where(tiny, n, o) for n, o in zip(near, out))
    return out


def lerp(xp, q0, q1, alpha, short_way=True):
    """``normalize((1 - alpha) q0 + alpha q1)``, q1 first negated where ``q0.q1 < 0`` (short_way).

    Outside [0, 1] the sum is taken as ``q0 + alpha (q1 - q0)``, scaled where it is
    huge (see ``_lerp_sum``), and the zero test is on the scaled sum.
    """
    if short_way:
        q1 = _scale(q1, xp.where(_dot(q0, q1) < 0, -1.0, 1.0))
    return normalize(xp, _lerp_sum(xp, q0, q1, alpha), "(1 - alpha) q0 + alpha q1")
