"""Four ways to go from rotation R0 to rotation R1, two bad and two good.

The chapter's comparison (Gortler 7.1-7.4):

* ``matrix_lerp`` -- bad idea 1: ``(1 - alpha) R0 + alpha R1``, entry by
  entry. Each basis vector moves on a straight line, so the in-between
  matrices are not rotations: they shrink (at alpha = 1/2 between R and a
  180-degree turn of R the determinant drops to 0) and their columns stop
  being orthonormal. Shown as it is, never repaired.
* ``euler_xyz`` -- bad idea 2: interpolate the XYZ Euler angles linearly
  (``euler.euler_lerp``). Always a rotation, but the path depends on the
  coordinate frames: it is neither left- nor right-invariant.
* ``slerp`` -- ``pow(cn(q1 q0^-1), alpha) q0``: one fixed axis, constant
  angular speed, left- and right-invariant.
* ``lerp`` -- ``normalize((1 - alpha) q0 + alpha q1)``: the same path as
  slerp (also invariant), only not at constant speed.

*Invariance* is checked with :func:`change_frames`: an interpolation method
``I`` is left-invariant when ``I(L R0, L R1, alpha) = L I(R0, R1, alpha)``
for every rotation L (a change of the world frame), and right-invariant when
``I(R0 R, R1 R, alpha) = I(R0, R1, alpha) R`` (a change of the object frame).
:func:`interpolate` runs a method between ``L R0 R`` and ``L R1 R`` and maps
its answer back by ``L^-1 . R^-1``, so an invariant method gives the same
answer for every ``left`` and ``right``.

>>> from quat_core.quat import make_z_rotation
>>> r = interpolate(make_z_rotation(0), make_z_rotation(180), 0.5, "matrix_lerp")
>>> r.is_rotation, round(r.det, 12), r.quat
(False, 0.0, None)
>>> r = interpolate(make_z_rotation(0), make_z_rotation(180), 0.5, "slerp")
>>> r.is_rotation, [round(c, 12) for c in r.quat]
(True, [0.707106781187, 0.0, 0.0, 0.707106781187])
"""

from __future__ import annotations

from typing import NamedTuple, Optional

from . import euler as E
from . import formulas as F
from . import quat as Q
from ._doc import shared_doc
from ._num import PY, backend
from .errors import OutOfRangeError

#: The methods :func:`interpolate` knows, bad ones first.
METHODS = ("matrix_lerp", "euler_xyz", "slerp", "lerp")

Matrix3 = tuple  # a 3x3 matrix as a tuple of three row tuples


class InterpolationResult(NamedTuple):
    """What one step of an interpolation method gives, and whether it is still a rotation."""

    matrix: Matrix3  #: the 3x3 matrix, row-major, as the method computed it (never repaired)
    is_rotation: bool  #: orthogonality error <= 1e-6 and det > 0
    det: float  #: determinant (1 for a rotation)
    orthogonality_error: float  #: max |R^T R - I| (0 for a rotation)
    quat: Optional[tuple]  #: from_matrix(matrix) (w >= 0), or None when not a rotation


def _matrix3(xp, value, name):
    rows, _ = xp.matrix(value, name, sizes=(3,))
    return rows


def matrix_lerp(r0, r1, alpha):
    """Bad idea 1: ``(1 - alpha) R0 + alpha R1`` element-wise, for 3x3 matrices.

    The result is *not* repaired: check it with :func:`orthogonality_error`
    and :func:`determinant`. Matrices are row-major lists of rows (or arrays
    ``(..., 3, 3)``).

    >>> half = matrix_lerp([[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    ...                    [[-1, 0, 0], [0, -1, 0], [0, 0, 1]], 0.5)
    >>> half
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    >>> determinant(half), orthogonality_error(half)
    (0.0, 1.0)
    """
    xp = backend(r0, r1, alpha)
    return xp.run(_matrix_lerp, _matrix3(xp, r0, "r0"), _matrix3(xp, r1, "r1"),
                  xp.number(alpha, "alpha"))


def _matrix_lerp(xp, m0, m1, s):
    return tuple(tuple((1.0 - s) * u + s * v for u, v in zip(a, b)) for a, b in zip(m0, m1))


@shared_doc
def orthogonality_error(m):
    """``max |M^T M - I|`` over the 9 entries: 0 exactly when the columns are orthonormal.

    %(params_m3)s

    %(returns_number)s

    Examples
    --------
    >>> orthogonality_error([[2, 0, 0], [0, 1, 0], [0, 0, 1]])    # |column 0|^2 - 1
    3.0
    """
    xp = backend(m)
    return xp.run(lambda xp, rows: F.rotation_error(xp, rows)[0], _matrix3(xp, m, "matrix"))


@shared_doc
def determinant(m):
    """The determinant of a 3x3 matrix: +1 for a rotation, -1 for a reflection.

    %(params_m3)s

    %(returns_number)s

    Examples
    --------
    >>> determinant([[1, 0, 0], [0, 1, 0], [0, 0, -1]])
    -1.0
    """
    xp = backend(m)
    return xp.run(lambda xp, rows: F.rotation_error(xp, rows)[1], _matrix3(xp, m, "matrix"))


def change_frames(q, left=None, right=None):
    """``left q right``: q seen after a change of world frame (left) and object frame (right).

    ``None`` stands for the identity. All three are quaternions; ``q`` is not
    required to be unit, ``left`` and ``right`` must be (they are rotations).

    >>> from quat_core.quat import make_x_rotation, make_y_rotation
    >>> change_frames(make_x_rotation(90), right=make_y_rotation(0))  # doctest: +ELLIPSIS
    (0.7071..., 0.7071..., 0.0, 0.0)
    """
    xp = backend(q, left, right)
    args = [xp.vec(q, 4, "q")] + [None if f is None else xp.vec(f, 4, name)
                                  for f, name in ((left, "left"), (right, "right"))]
    return xp.run(_change_frames, *args)


def _change_frames(xp, q, left, right):
    if left is not None:
        F.check_unit(xp, left, "left")
        q = F.mul(xp, left, q)
    if right is not None:
        F.check_unit(xp, right, "right")
        q = F.mul(xp, q, right)
    return q


def _mat_mul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3))
                 for i in range(3))


def _method(xp, method, q0, q1, s):
    """The 3x3 matrix one method gives at s between unit q0 and q1."""
    if method == "matrix_lerp":
        return matrix_lerp(F.matrix3(xp, q0), F.matrix3(xp, q1), s)
    if method == "slerp":
        return F.matrix3(xp, xp.run(F.slerp_power, q0, q1, s))
    q = Q.lerp(q0, q1, s) if method == "lerp" else E.euler_lerp(q0, q1, s)
    return F.matrix3(xp, q)


def interpolate(r0, r1, alpha, method, left=None, right=None) -> InterpolationResult:
    """One in-between frame from unit quaternion r0 to r1 by ``method``, seen in changed frames.

    ``method`` is one of :data:`METHODS`. The method runs between
    ``q0 = left r0 right`` and ``q1 = left r1 right`` (``None`` = identity) and
    gives a 3x3 matrix ``R'``, which is mapped back as
    ``R = M(left)^-1 R' M(right)^-1``. A left-invariant method gives the same
    ``R`` for any ``left``, a right-invariant one for any ``right``;
    ``matrix_lerp`` happens to be both (it is linear), but is not a rotation;
    ``euler_xyz`` is a rotation but neither. Single values only (lists in,
    tuples out). Raises OutOfRangeError for an unknown method.

    >>> from quat_core.quat import make_x_rotation, make_y_rotation, make_z_rotation
    >>> a = interpolate(make_x_rotation(0), make_y_rotation(90), 0.5, "euler_xyz")
    >>> b = interpolate(make_x_rotation(0), make_y_rotation(90), 0.5, "euler_xyz",
    ...                 left=make_z_rotation(60))
    >>> max(abs(u - v) for u, v in zip(a.quat, b.quat)) > 0.01   # not left-invariant
    True
    """
    if method not in METHODS:
        raise OutOfRangeError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    xp = PY
    a0, a1 = xp.vec(r0, 4, "r0"), xp.vec(r1, 4, "r1")
    s = xp.number(alpha, "alpha")
    F.check_unit(xp, a0, "r0")
    F.check_unit(xp, a1, "r1")
    # Each input may be off unit by up to 1e-6; their product by three times that, so
    # it is normalized before a method that checks for unit input sees it.
    q0 = F.normalize(xp, change_frames(a0, left, right), "left r0 right")
    q1 = F.normalize(xp, change_frames(a1, left, right), "left r1 right")
    # Back to the original frames: R = L^-1 R' R^-1. The matrix of conj(q) is exactly the
    # inverse rotation of the matrix of q, even for a q a little off unit length.
    back_left = None if left is None else F.matrix3(xp, F.conj(xp, xp.vec(left, 4, "left")))
    back_right = None if right is None else F.matrix3(xp, F.conj(xp, xp.vec(right, 4, "right")))
    try:  # r0 and r1 are rotations: only alpha can be out of range here
        m = _method(xp, method, q0, q1, s)
        if back_left is not None:
            m = _mat_mul(back_left, m)
        if back_right is not None:
            m = _mat_mul(m, back_right)
        err, det = xp.run(F.rotation_error, m)
    except OutOfRangeError as exc:
        raise OutOfRangeError(f"alpha = {s:g} is too large for {method}: {exc}") from None
    is_rot = err <= F.ROTATION_TOL and det > 0
    return InterpolationResult(m, bool(is_rot), det, err, Q.from_matrix(m) if is_rot else None)
