"""Keyframe animation: the course's animator (asst5/asst6), and the bad ideas beside it.

A *keyframe* is the list of every object's RBT at one moment (in the live
view: the sky camera, cube 1, cube 2). With keyframes ``k_0 ... k_{m-1}``
(``m >= 4``) the course plays from ``k_1`` to ``k_{m-2}``: the first and last
are control points only. A time ``t`` in ``[1, m - 2]`` is read as
``t = i + alpha`` (segment ``i``, ``0 <= alpha < 1``), and each object's frame
at ``t`` is, by method:

* ``linear``      -- ``lerp(k_i, k_{i+1}, alpha)``: the translation lerped, the
  rotation slerped (``rbt.interpolate``).
* ``catmull_rom`` -- the course's Catmull-Rom through ``k_{i-1}, k_i, k_{i+1},
  k_{i+2}`` (``rbt.catmull_rom``): Bezier control points
  ``d = c1 + (c2 - c0)/6``, ``e = c2 - (c3 - c1)/6`` for translations and
  ``d = pow(cn(q2 q0^-1), 1/6) q1``, ``e = pow(cn(q3 q1^-1), 1/6)^-1 q2`` for
  rotations, then de Casteljau (lerp / slerp). Its velocity is continuous
  across keyframes.
* ``euler_xyz``   -- bad idea 2: the translation lerped, the XYZ Euler angles
  of the rotation lerped (``euler.euler_lerp``). A rotation, but a
  frame-dependent path.
* ``matrix_lerp`` -- bad idea 1: ``(1 - alpha) M_i + alpha M_{i+1}`` of the 4x4
  matrices. Not an RBT in between (the cube shrinks), so only
  :func:`matrices` gives it.

Every call is vectorized over the times and the objects: one numpy pass for a
whole animation. The last time ``t = m - 2`` is the end (``alpha = 1``) of the
last segment; the keyframes themselves come back at integer times (up to the
sign of the quaternion at ``t = m - 2``, where slerp's ``cn`` may land on -q).

>>> import quat_core as qc
>>> k = [[qc.RigTForm((float(x), 0.0, 0.0), qc.IDENTITY)] for x in range(4)]
>>> [round(float(f[0].t[0]), 12) for f in sample(k, [1, 1.5, 2], "catmull_rom")]
[1.0, 1.5, 2.0]
"""

from __future__ import annotations

import math

import numpy as np

from . import euler as E
from . import quat as Q
from . import rbt as R
from .errors import NonFiniteError, NotUnitError, OutOfRangeError, ShapeError

#: The methods :func:`sample` knows (rigid ones: every result is an RBT).
RIGID_METHODS = ("linear", "catmull_rom", "euler_xyz")
#: Every method :func:`matrices` knows, the bad idea that is not rigid included.
METHODS = RIGID_METHODS + ("matrix_lerp",)
#: Fewest keyframes to play (the first and last are control points only).
MIN_KEYFRAMES = 4


def _arrays(keyframes):
    """(T of shape (m, n, 3), Q of shape (m, n, 4)) from m keyframes of n RBTs each, checked."""
    try:
        frames = [list(k) for k in keyframes]
    except TypeError:
        raise ShapeError("keyframes must be a list of keyframes, each a list of RBTs") from None
    m = len(frames)
    if m < MIN_KEYFRAMES:
        raise OutOfRangeError(f"an animation needs at least {MIN_KEYFRAMES} keyframes (the first and last "
                              f"are control points only), got {m}")
    n = len(frames[0])
    if n == 0:
        raise ShapeError("each keyframe must hold at least one RBT")
    for i, k in enumerate(frames):
        if len(k) != n:
            raise ShapeError(f"every keyframe must hold the same number of RBTs: keyframe 0 has {n}, "
                             f"keyframe {i} has {len(k)}")
    try:
        t = np.array([[a[0] for a in k] for k in frames], dtype=float)
        r = np.array([[a[1] for a in k] for k in frames], dtype=float)
    except (TypeError, ValueError, IndexError):
        raise ShapeError("each RBT must be a pair (t, r) of a 3-vector and a quaternion [w, x, y, z]") from None
    if t.shape != (m, n, 3) or r.shape != (m, n, 4):
        raise ShapeError("each RBT must be a pair (t, r) of a 3-vector and a quaternion [w, x, y, z]")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise NonFiniteError("every number of a keyframe must be finite")
    norm = np.linalg.norm(r, axis=-1)
    bad = np.abs(norm - 1.0) > Q.UNIT_TOL  # the contract's unit test, as quat_core applies it
    if np.any(bad):
        j, k = (int(x) for x in np.argwhere(bad)[0])
        raise NotUnitError(f"keyframe {j}, RBT {k}: r must be a unit quaternion (a rotation), but its norm "
                           f"is {norm[j, k]:.9g}; normalize it first (divide by its norm)")
    return t, r


def _segments(times, m: int, lowest: int):
    """(i, alpha) arrays for the times: ``t = i + alpha`` with ``lowest <= i <= m - 3``, alpha in [0, 1]."""
    try:
        s = np.array(times, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ShapeError("t must be a list of numbers") from None
    if not np.all(np.isfinite(s)):
        raise OutOfRangeError("every t must be a finite number")
    bad = (s < 1) | (s > m - 2)
    if np.any(bad):
        first = float(s[np.argmax(bad)])
        raise OutOfRangeError(f"t = {first:g} is outside the playback [1, {m - 2}] of {m} keyframes "
                              f"(playback runs from keyframe 1 to keyframe m - 2)")
    i = np.clip(np.floor(s), lowest, m - 3).astype(int)
    return i, s - i


def _rigid(keyframes, times, method):
    if method not in METHODS:
        raise OutOfRangeError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    t, r = _arrays(keyframes)
    i, alpha = _segments(times, t.shape[0], 1)
    a = np.repeat(alpha[:, None], t.shape[1], axis=1)  # one alpha per (time, object)

    def k(offset):
        return R.RigTForm(t[i + offset], r[i + offset])

    if method == "catmull_rom":
        return R.catmull_rom(k(-1), k(0), k(1), k(2), a)
    if method == "euler_xyz":
        k0, k1 = k(0), k(1)
        return R.RigTForm((1.0 - a)[..., None] * k0.t + a[..., None] * k1.t, E.euler_lerp(k0.r, k1.r, a))
    return R.interpolate(k(0), k(1), a)  # linear (and the rigid part of matrix_lerp)


def sample_arrays(keyframes, times, method: str = "linear") -> R.RigTForm:
    """:func:`sample` as one ``RigTForm`` of arrays: ``t`` of shape ``(len(times), n, 3)``,
    ``r`` of shape ``(len(times), n, 4)``. ``matrix_lerp`` gives its rigid part, the linear
    method's frames (the same translations; see :func:`matrices` for its matrices)."""
    return _rigid(keyframes, times, method)


def sample(keyframes, times, method: str = "linear") -> list:
    """Each object's frame at each time: ``[[RigTForm per object] per t]``.

    ``keyframes``: m >= 4 keyframes, each a list of n RBTs ``(t, r)`` (the same n
    in each); ``times``: numbers in ``[1, m - 2]``; ``method``: one of
    :data:`RIGID_METHODS`. Raises OutOfRangeError (too few keyframes, a time
    outside the playback, an unknown method), ShapeError (uneven keyframes) or
    NotUnitError (a rotation that is not unit).

    >>> import quat_core as qc
    >>> k = [[qc.RigTForm((0.0, 0.0, 0.0), qc.make_z_rotation(90 * j))] for j in range(4)]
    >>> [round(c, 12) for c in sample(k, [1.5], "linear")[0][0].r]   # halfway from 90 to 180
    [0.382683432365, 0.0, 0.0, 0.923879532511]
    """
    if method not in RIGID_METHODS:
        raise OutOfRangeError(f"method must be one of {', '.join(RIGID_METHODS)} (matrix_lerp is not rigid: "
                              f"use matrices()); got {method!r}")
    out = _rigid(keyframes, times, method)
    return [[R.RigTForm(tuple(float(c) for c in tj), tuple(float(c) for c in rj))
             for tj, rj in zip(tk, rk)] for tk, rk in zip(out.t, out.r)]


def matrices(keyframes, times, method: str = "linear") -> np.ndarray:
    """Each object's 4x4 matrix at each time, shape ``(len(times), n, 4, 4)``, row-major.

    For the rigid methods it is ``T(t) R(r)`` of :func:`sample`'s frames; for
    ``matrix_lerp`` it is ``(1 - alpha) M_i + alpha M_{i+1}``, never repaired:
    between two keyframes half a turn apart the cube flattens (det 0).

    >>> import quat_core as qc
    >>> k = [[qc.RigTForm((0.0, 0.0, 0.0), qc.make_z_rotation(180 * j))] for j in range(4)]
    >>> m = matrices(k, [1.5], "matrix_lerp")[0, 0]
    >>> round(float(abs(np.linalg.det(m[:3, :3]))), 12)   # squashed flat
    0.0
    """
    if method == "matrix_lerp":
        t, r = _arrays(keyframes)
        i, alpha = _segments(times, t.shape[0], 1)
        mats = np.asarray(R.to_matrix(R.RigTForm(t, r)))  # (m, n, 4, 4)
        a = alpha[:, None, None, None]
        return (1.0 - a) * mats[i] + a * mats[i + 1]
    return np.asarray(R.to_matrix(_rigid(keyframes, times, method)))


def playback_times(m: int, ms_between: float, fps: float = 60.0) -> np.ndarray:
    """The times of the course's playback at ``fps`` frames a second, ``ms_between`` ms
    from keyframe to keyframe: from 1 to m - 2 in steps of ``1000 / (fps ms_between)``,
    the last keyframe included.

    >>> playback_times(4, 2000, 2).tolist()    # 2 s a segment, 2 frames a second
    [1.0, 1.25, 1.5, 1.75, 2.0]
    """
    if m < MIN_KEYFRAMES:
        raise OutOfRangeError(f"an animation needs at least {MIN_KEYFRAMES} keyframes, got {m}")
    if not (math.isfinite(ms_between) and ms_between > 0 and math.isfinite(fps) and fps > 0):
        raise OutOfRangeError("ms_between and fps must be positive numbers")
    per_segment = max(1, round(fps * ms_between / 1000.0))
    count = (m - 3) * per_segment
    return 1.0 + np.arange(count + 1) / per_segment
