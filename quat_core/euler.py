"""XYZ Euler angles: the chapter's "bad idea 2" for interpolating rotations.

A rotation is factored into three angles ``(a, b, c)``, in degrees, with

    R = Rx(a) Ry(b) Rz(c)

(turn about z by c, then about y by b, then about x by a, all about the fixed
world axes; or read left to right, about the moving axes x, y', z''). The
matrix is

    [ cb cc             -cb sc             sb    ]
    [ ca sc + sa sb cc   ca cc - sa sb sc  -sa cb ]
    [ sa sc - ca sb cc   sa cc + ca sb sc   ca cb ]

with ``ca = cos a``, ``sb = sin b`` and so on. Reading the angles back off
the matrix (``b = asin R02``, ``a = atan2(-R12, R22)``, ...) loses accuracy
near gimbal lock, where those entries are tiny; ``to_euler_xyz`` reads them off
the quaternion instead. Multiplying out ``qx(a) qy(b) qz(c)`` with half angles
``A, B, C`` gives

    w + y = cos(A + C) (cos B + sin B)      w - y = cos(A - C) (cos B - sin B)
    x + z = sin(A + C) (cos B + sin B)      x - z = sin(A - C) (cos B - sin B)

so ``a + c = 2 atan2(x + z, w + y)``, ``a - c = 2 atan2(x - z, w - y)`` and,
with ``P = (w + y)^2 + (x + z)^2 = 1 + sin b`` and ``M = (w - y)^2 + (x - z)^2
= 1 - sin b``, ``b = atan2((P - M)/2, sqrt(P M))`` in [-90, 90]. ``a`` and
``c`` are wrapped into (-180, 180].

Gimbal lock: where ``cos b`` is (nearly) 0, only ``a + c`` (b = 90) or
``a - c`` (b = -90) is determined; ``to_euler_xyz`` then sets ``c = 0`` and
gives all of that turn to ``a``.

Interpolating the three numbers linearly (``euler_lerp``) does reach the right
end points, but the path depends on the world frame (it is not left-invariant)
and on the object frame, and near gimbal lock it swings wildly: compare it
with ``quat.slerp``.

>>> a, b, c = to_euler_xyz(from_euler_xyz(10, 20, 30))
>>> round(a, 9), round(b, 9), round(c, 9)
(10.0, 20.0, 30.0)
"""

from __future__ import annotations

from . import formulas as F
from ._num import backend

#: ``cos b`` below this counts as gimbal lock (then ``c = 0``).
GIMBAL_TOL = 1e-9
#: An interpolated angle beyond this many radians is refused (it is held to 8e-6 there).
EULER_LIMIT = 2.0 ** 36


def _wrap(deg):
    """An angle in degrees moved into (-180, 180]."""
    out = 180.0 - (180.0 - deg) % 360.0
    return out + 360.0 * (out <= -180.0)  # % can round up to 360 for a tiny negative


def _euler(xp, q):
    """(a, b, c) in degrees of a quaternion, by half-angle sums (see the module doc)."""
    w, x, y, z = q
    # With A, B, C the half angles:  w + y = cos(A + C)(cB + sB),  x + z = sin(A + C)(cB + sB),
    #                                w - y = cos(A - C)(cB - sB),  x - z = sin(A - C)(cB - sB).
    cp, sp, cm, sm = w + y, x + z, w - y, x - z
    p = cp * cp + sp * sp  # |q|^2 (1 + sin b)
    m = cm * cm + sm * sm  # |q|^2 (1 - sin b)
    cb = xp.sqrt(p * m)  # |q|^2 cos b, >= 0
    b = xp.atan2(0.5 * (p - m), cb)
    s = 2.0 * xp.atan2(sp, cp)  # a + c, ill-defined only at b = -90
    d = 2.0 * xp.atan2(sm, cm)  # a - c, ill-defined only at b = +90
    # Gimbal lock: c = 0 and a takes the whole turn that is still defined.
    locked = cb < GIMBAL_TOL
    a = xp.where(locked, xp.where(b > 0, s, d), 0.5 * (s + d))
    c = xp.where(locked, 0.0 * s, 0.5 * (s - d))
    return _wrap(xp.degrees(a)), xp.degrees(b), _wrap(xp.degrees(c))


def _quat(xp, a, b, c):
    """Rx(a) Ry(b) Rz(c) as a quaternion product, angles in degrees."""
    ha, hb, hc = F.half_angle(xp, a), F.half_angle(xp, b), F.half_angle(xp, c)
    z = 0.0 * (ha + hb + hc)
    qx = (xp.cos(ha) + z, xp.sin(ha) + z, z, z)
    qy = (xp.cos(hb) + z, z, xp.sin(hb) + z, z)
    qz = (xp.cos(hc) + z, z, z, xp.sin(hc) + z)
    return F.mul(xp, F.mul(xp, qx, qy), qz)


def to_euler_xyz(q):
    """The XYZ Euler angles ``(a, b, c)`` in degrees of the rotation of a unit q.

    ``R(q) = Rx(a) Ry(b) Rz(c)`` with ``b`` in [-90, 90] and ``a``, ``c`` in
    (-180, 180]. At gimbal lock (``cos b < 1e-9``) ``c`` is set to 0 and all of
    the turn about x goes into ``a``. q and -q give the same angles. Raises
    NotUnitError for a non-unit q. Arrays ``(..., 4)`` give three arrays ``(...)``.

    >>> to_euler_xyz([0.7071067811865476, 0.0, 0.7071067811865476, 0.0])  # Ry(90): locked
    (0.0, 90.0, 0.0)
    """
    xp = backend(q)
    return xp.unstack(xp.run(_to_euler, xp.vec(q, 4, "q")))


def _to_euler(xp, q):
    F.check_unit(xp, q, "q")
    return _euler(xp, q)


def from_euler_xyz(a, b, c):
    """The unit quaternion of ``Rx(a) Ry(b) Rz(c)``, angles in degrees.

    It is the product ``make_x_rotation(a) make_y_rotation(b) make_z_rotation(c)``.
    Angles may be arrays (they broadcast); the result then has shape ``(..., 4)``.

    >>> [round(v, 12) for v in from_euler_xyz(90, 0, 0)]  # = make_x_rotation(90)
    [0.707106781187, 0.707106781187, 0.0, 0.0]
    """
    xp = backend(a, b, c)
    return xp.run(_quat, xp.number(a, "a"), xp.number(b, "b"), xp.number(c, "c"))


def euler_lerp(q0, q1, alpha):
    """Bad idea 2: interpolate the XYZ Euler angles of q0 and q1 linearly.

    ``(a, b, c) = (1 - alpha) euler(q0) + alpha euler(q1)``, then back to a
    quaternion. No wrapping is done: from ``a = 170`` to ``a = -170`` it turns
    340 degrees the long way, as the naive method does. The end points are
    right, but the path changes with the choice of world frame: unlike
    ``slerp``, ``euler_lerp(l q0, l q1, alpha) != l euler_lerp(q0, q1, alpha)``.

    >>> from quat_core.quat import make_x_rotation
    >>> q = euler_lerp(make_x_rotation(0), make_x_rotation(90), 0.5)
    >>> round(to_euler_xyz(q)[0], 9)
    45.0
    """
    xp = backend(q0, q1, alpha)
    return xp.run(_euler_lerp, xp.vec(q0, 4, "q0"), xp.vec(q1, 4, "q1"), xp.number(alpha, "alpha"))


def _euler_lerp(xp, q0, q1, s):
    F.check_unit(xp, q0, "q0")
    F.check_unit(xp, q1, "q1")
    e0, e1 = _euler(xp, q0), _euler(xp, q1)
    angles = tuple((1.0 - s) * u + s * v for u, v in zip(e0, e1))
    for a in angles:  # (an Euler angle only moves the picture: a looser limit than pow's)
        F.check_angle(xp, xp.radians(a), "alpha: an interpolated Euler angle", EULER_LIMIT)
    return _quat(xp, *angles)
