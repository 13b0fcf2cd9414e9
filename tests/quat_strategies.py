"""Hypothesis strategies and scipy conversions shared by the quat_core tests.

scipy's ``Rotation`` stores quaternions scalar-LAST, ``[x, y, z, w]``;
quat_core is scalar-first ``[w, x, y, z]``. ``to_scipy``/``from_scipy`` are
the only places the tests convert, so the convention is handled once.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

coord = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
alpha = st.floats(-1.5, 2.5, allow_nan=False, allow_infinity=False)
unit_alpha = st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)
angle_deg = st.floats(-720.0, 720.0, allow_nan=False, allow_infinity=False)

#: Any quaternion not too close to zero (norm >= 0.1), as a tuple.
quats = st.tuples(coord, coord, coord, coord).filter(
    lambda q: math.sqrt(sum(c * c for c in q)) >= 0.1)

#: Unit quaternions (rotations), as tuples, both signs of w.
units = quats.map(lambda q: tuple(c / math.sqrt(sum(u * u for u in q)) for c in q))

#: 3-vectors and Cvec4s with w = 0 (a vector) or 1 (a point).
vec3 = st.tuples(coord, coord, coord)
cvec4 = st.tuples(coord, coord, coord, st.sampled_from([0.0, 1.0]))


def to_scipy(q) -> Rotation:
    """A quat_core quaternion ``[w, x, y, z]`` (or array ``(..., 4)``) as a scipy Rotation."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def from_scipy(r: Rotation) -> np.ndarray:
    """A scipy Rotation as quat_core quaternions ``[w, x, y, z]``."""
    xyzw = r.as_quat()
    return np.concatenate([xyzw[..., 3:], xyzw[..., :3]], axis=-1)


def close(a, b, tol=1e-9) -> bool:
    """a = b component-wise, within tol absolute and relative."""
    return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), atol=tol, rtol=tol))


def same_rotation(p, q, tol=1e-9) -> bool:
    """p = q or p = -q, component-wise within tol."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    return bool(np.allclose(p, q, atol=tol, rtol=0) or np.allclose(p, -q, atol=tol, rtol=0))


def same_rbt(a, b, tol=1e-9) -> bool:
    """Two RBTs (t, r) alike: t within tol (absolute and relative), r the same rotation."""
    return close(a.t, b.t, tol) and same_rotation(a.r, b.r, tol)


def angle_between(p, q) -> float:
    """The angle (radians, in [0, pi]) of the rotation that takes unit p to unit q.

    The 4D angle W between p and q has |p - q| = 2 sin(W/2), |p + q| = 2 cos(W/2),
    and the rotation angle is 2W on the short side (q and -q are one rotation).
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    d, s = np.linalg.norm(p - q), np.linalg.norm(p + q)
    return 4.0 * math.atan2(min(d, s), max(d, s))
