"""The arcball: turning a mouse drag into a rotation, as the course does it.

Picture a ball drawn around a centre point (a cube's origin, or the world's).
Its outline on the screen is a disc of radius ``r`` pixels around the centre's
screen position ``c``. A mouse position ``p`` inside the disc is lifted onto
the ball's front half: ``v = normalize(p - c, sqrt(r^2 - |p - c|^2))``, a unit
vector in eye coordinates (x right, y up, z towards the viewer). A position
outside the disc goes to the ball's silhouette, ``v = normalize(p - c, 0)``.

A drag from ``v0`` to ``v1`` gives the quaternion ``[0, v1] [0, -v0]``
``= [v0 . v1, v0 x v1]``: a rotation about ``v0 x v1`` by **twice** the angle
between ``v0`` and ``v1``. Because successive motion events share their
sphere points, the rotations of a whole drag telescope,
``[0, vn][0, -v(n-1)] ... [0, v1][0, -v0] = [0, vn][0, -v0]``: the result
depends only on where the drag starts and ends, so a closed loop returns the
object to where it began (up to the sign of the quaternion) -- whether the
mouse stays inside the disc or not. That needs the centre to stay put on the
screen during the drag, which rotating about it guarantees; a translation or
a window resize in mid-drag moves the disc and breaks the telescoping.

>>> q = arcball_quat((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))  # a quarter of the ball...
>>> [round(c, 6) + 0.0 for c in q]  # ...turns 180 degrees about y
[0.0, 0.0, 1.0, 0.0]
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional, Tuple

from . import rbt as R
from ._num import PY
from .errors import ZeroNormError
from .projection import (EYE_EPS, _viewport_size, check_fovy, course_fovy, from_gl,
                         make_projection, screen_space_coord, to_gl)

#: The sphere's screen radius is this fraction of the window's smaller side (at least 1 px).
SCREEN_RADIUS_FRACTION = 0.25


def screen_radius(width, height) -> float:
    """The arcball's screen radius in pixels: ``max(1, 0.25 * min(width, height))``."""
    w = _viewport_size(width, "width")
    h = _viewport_size(height, "height")
    return max(1.0, SCREEN_RADIUS_FRACTION * min(w, h))


def sphere_point(p_gl, center_gl, radius_px):
    """The unit vector (eye coordinates) of the arcball point under the pixel ``p_gl``.

    ``p_gl`` and ``center_gl`` are GL window pixels (y up). Inside the disc of
    ``radius_px`` the point is lifted onto the sphere,
    ``(dx, dy, sqrt(r^2 - dx^2 - dy^2))``; on or outside it goes to the
    silhouette ``(dx, dy, 0)``; either is then normalized (the course's
    ``getArcballDirection``).
    """
    px, py = PY.vec(p_gl, 2, "p_gl")
    cx, cy = PY.vec(center_gl, 2, "center_gl")
    r = float(radius_px)
    if not r > 0.0 or not math.isfinite(r):
        raise ZeroNormError(f"radius_px must be a positive number of pixels, got {radius_px!r}")
    dx, dy = px - cx, py - cy
    d2 = dx * dx + dy * dy
    z = math.sqrt(r * r - d2) if d2 < r * r else 0.0
    n = math.sqrt(d2 + z * z)  # >= r > 0 outside, == r inside
    return (dx / n, dy / n, z / n)


def arcball_quat(v0, v1):
    """``[0, v1] [0, -v0] = [v0 . v1, v0 x v1]``: the rotation taking v0 towards v1, twice.

    For unit v0, v1 at angle ``theta`` this is a unit quaternion turning by
    ``2 theta`` about ``v0 x v1``; ``v0 = v1`` gives the identity.
    """
    a = PY.vec(v0, 3, "v0")
    b = PY.vec(v1, 3, "v1")
    # [0, b][0, -a] = [b . a, b x (-a)] = [a . b, a x b]
    return (a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


class ArcballResult(NamedTuple):
    """One arcball step: the rotation (eye coordinates) and where the ball was.

    ``center_px`` is the centre's screen position in top-left pixel
    coordinates (like ``from`` and ``to``); ``center_px``, ``v0`` and ``v1``
    are ``None`` when the centre is not in front of the eye (then ``quat`` is
    the identity).
    """

    quat: Tuple[float, float, float, float]
    center_px: Optional[Tuple[float, float]]
    radius_px: float
    v0: Optional[Tuple[float, float, float]]
    v1: Optional[Tuple[float, float, float]]


def as_rbt(a, name: str) -> R.RigTForm:
    """A validated single RBT of float tuples (``r`` unit within 1e-6)."""
    return R.checked(a, name)


def center_in_eye(eye, center_world):
    """The world point ``center_world`` in eye coordinates: ``E^-1 [c, 1]``."""
    e = as_rbt(eye, "eye")
    c = PY.vec(center_world, 3, "center")
    return R.apply(R.inverse(e), (c[0], c[1], c[2], 1.0))[:3]


def arcball(width, height, eye, center_world, from_px, to_px, fovy_deg=None) -> ArcballResult:
    """The arcball rotation of a drag ``from_px -> to_px`` (the ``/arcball`` endpoint).

    ``eye`` is the eye's frame (an RBT in world coordinates), ``center_world``
    the ball's centre in world coordinates, ``from_px``/``to_px`` top-left
    pixels. The centre is projected with the course's projection
    (``fovy_deg`` defaults to ``course_fovy``) to the screen; the ball has a
    screen radius of ``max(1, 0.25 min(width, height))``. Returns the
    quaternion ``[0, v1][0, -v0]`` in eye coordinates, before any inversion.
    With the centre behind (or level with) the eye the rotation is the
    identity and ``center_px``, ``v0``, ``v1`` are ``None``.
    """
    w = _viewport_size(width, "width")
    h = _viewport_size(height, "height")
    fovy = course_fovy(w, h) if fovy_deg is None else check_fovy(fovy_deg)
    p0 = to_gl(from_px, h)
    p1 = to_gl(to_px, h)
    radius = screen_radius(w, h)
    c_eye = center_in_eye(eye, center_world)
    if not c_eye[2] < -EYE_EPS:
        return ArcballResult((1.0, 0.0, 0.0, 0.0), None, radius, None, None)
    c_gl = screen_space_coord(c_eye, make_projection(fovy, w / h), w, h)
    v0 = sphere_point(p0, c_gl, radius)
    v1 = sphere_point(p1, c_gl, radius)
    return ArcballResult(arcball_quat(v0, v1), from_gl(c_gl, h), radius, v0, v1)
