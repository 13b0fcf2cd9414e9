"""The course's perspective projection, and the pixels it maps eye-space points to.

Three coordinate systems meet here:

* **eye coordinates**: x right, y up, z towards the viewer, so everything the
  camera sees has ``z < 0``. A point counts as *in front of the eye* when
  ``z < -EYE_EPS``.
* **GL window coordinates** (``x_gl, y_gl``): pixels with the origin at the
  bottom-left pixel's centre and y up, as OpenGL numbers them.
* **top-left pixel coordinates** (``x, y``): origin at the top-left, y down,
  as a browser reports a mouse position. ``to_gl`` and ``from_gl`` convert:
  ``y_gl = height - 1 - y`` (the same formula both ways).

``make_projection`` is the course's ``makeProjection(fovy, aspect, zNear, zFar)``.
The course passes the near and far planes as the (negative) *z values* of the
planes, ``zNear = -0.1`` and ``zFar = -50``, not as positive distances as
``gluPerspective`` does. With those signs the near plane lands at
normalized depth +1 and the far plane at -1: nearer is *greater*, so the
course renders with ``glDepthFunc(GL_GREATER)`` and ``glClearDepth(0)``.

>>> p = make_projection(60.0, 1.0)
>>> screen_space_coord((0.0, 0.0, -5.0), p, 640, 480)  # the screen's centre
(319.5, 239.5)
"""

from __future__ import annotations

import math
import numbers

from ._num import PY
from .errors import OutOfRangeError, ShapeError

#: A point is in front of the eye when its eye-space ``z < -EYE_EPS`` (the course's CS175_EPS).
EYE_EPS = 1e-8
#: The course's near and far planes, as z values in eye coordinates (negative: in front).
Z_NEAR = -0.1
Z_FAR = -50.0
#: The course's vertical field of view for a landscape (or square) window, in degrees.
BASE_FOVY_DEG = 60.0


def _viewport_size(value, name: str) -> int:
    """A window side in pixels: a whole number >= 1 (an integral float is accepted)."""
    # bool is an int in Python, and "640" would pass float(): refuse both.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise OutOfRangeError(f"{name} must be a whole number of pixels >= 1, got {value!r}")
    f = float(value)
    if not math.isfinite(f) or f != math.floor(f) or f < 1:
        raise OutOfRangeError(f"{name} must be a whole number of pixels >= 1, got {value!r}")
    return int(f)


def check_fovy(fovy_deg) -> float:
    """A vertical field of view in degrees, strictly between 0 and 180."""
    f = PY.number(fovy_deg, "fovy_deg")
    if not 0.0 < f < 180.0:
        raise OutOfRangeError(
            f"fovy_deg must lie strictly between 0 and 180 degrees, got {f:g}; "
            f"the course uses 60")
    return f


def course_fovy(width, height) -> float:
    """The course's vertical field of view (degrees) for a ``width x height`` window.

    60 degrees when ``width >= height``. In a portrait window the course keeps
    the *horizontal* view of a square 60-degree window instead, widening the
    vertical angle: ``2 atan(tan(30 deg) height / width)``.

    >>> course_fovy(640, 480)
    60.0
    >>> round(course_fovy(480, 960), 6)  # tan(fovy/2) doubles
    98.213211
    """
    w = _viewport_size(width, "width")
    h = _viewport_size(height, "height")
    if w >= h:
        return BASE_FOVY_DEG
    half = math.radians(BASE_FOVY_DEG) / 2.0
    return math.degrees(2.0 * math.atan(math.tan(half) * h / w))


def make_projection(fovy_deg, aspect, z_near=Z_NEAR, z_far=Z_FAR):
    """The course's ``makeProjection(fovy, aspect, zNear, zFar)``: a 4x4 row-major tuple.

    With ``f = 1 / tan(fovy/2)``::

        [ f/aspect  0   0                      0                      ]
        [ 0         f   0                      0                      ]
        [ 0         0   (far+near)/(far-near)  -2 far near/(far-near) ]
        [ 0         0   -1                     0                      ]

    ``z_near`` and ``z_far`` are z values in eye coordinates (the course's
    ``-0.1`` and ``-50``), so depth comes out +1 at the near plane and -1 at
    the far plane: the course's depth test is GREATER with clear depth 0.
    Multiplying a point ``[x, y, z, 1]`` gives clip coordinates with
    ``w_clip = -z``; dividing by it is the perspective divide.
    """
    fovy = check_fovy(fovy_deg)
    a = PY.number(aspect, "aspect")
    n = PY.number(z_near, "z_near")
    far = PY.number(z_far, "z_far")
    if a <= 0.0:
        raise OutOfRangeError(f"aspect (width / height) must be positive, got {a:g}")
    if abs(far - n) <= EYE_EPS:
        raise OutOfRangeError("z_near and z_far must differ (they are the near and far planes)")
    f = 1.0 / math.tan(math.radians(fovy) / 2.0)
    return ((f / a, 0.0, 0.0, 0.0),
            (0.0, f, 0.0, 0.0),
            (0.0, 0.0, (far + n) / (far - n), -2.0 * far * n / (far - n)),
            (0.0, 0.0, -1.0, 0.0))


def _in_front(z: float, what: str) -> None:
    if not z < -EYE_EPS:
        raise OutOfRangeError(
            f"{what} has eye-space z = {z:g}, so it is not in front of the eye "
            f"(visible points have z < -{EYE_EPS:g}); it has no place on the screen")


def screen_space_coord(p_eye, projection, width, height):
    """The GL window pixel ``(x_gl, y_gl)`` where the eye-space point ``p_eye`` appears.

    The course's ``getScreenSpaceCoord``: project, divide by ``w`` (clip
    coordinates in [-1, 1] across the window), then scale to pixels::

        x_gl = clip_x * width / 2 + (width - 1) / 2
        y_gl = clip_y * height / 2 + (height - 1) / 2

    so the window's centre is ``((width-1)/2, (height-1)/2)``, between pixel
    centres when a side is even. ``projection`` is a 4x4 row-major matrix such
    as ``make_projection`` returns. A point not in front of the eye (z >= -1e-8)
    has no screen position: OutOfRangeError (the course printed a warning and
    returned the centre instead).
    """
    p = PY.vec(p_eye, 3, "p_eye")
    w = _viewport_size(width, "width")
    h = _viewport_size(height, "height")
    _in_front(p[2], "the point")
    try:
        rows = [PY.vec(r, 4, f"projection row {i}") for i, r in enumerate(projection)]
    except TypeError:
        rows = []
    if len(rows) != 4:
        raise ShapeError("projection must be a 4x4 matrix (a list of 4 rows of 4 numbers)")
    x, y, z = p
    q = [r[0] * x + r[1] * y + r[2] * z + r[3] for r in rows]
    if abs(q[3]) <= EYE_EPS:
        raise OutOfRangeError("the projection maps the point to w = 0; it has no screen position")
    return (q[0] / q[3] * w / 2.0 + (w - 1) / 2.0,
            q[1] / q[3] * h / 2.0 + (h - 1) / 2.0)


def screen_to_eye_scale(z_eye, fovy_deg, height) -> float:
    """Eye-space units per pixel at depth ``z_eye``: the course's ``getScreenToEyeScale``.

    ``-(z tan(fovy/2)) * 2 / height``: at depth z the window's height spans
    ``2 |z| tan(fovy/2)`` eye units. Moving a point at that depth by ``s * dx``
    in eye x (or y) moves its picture by ``dx`` pixels, which is why a drag
    that translates by this scale keeps the object under the mouse.
    Raises OutOfRangeError unless ``z_eye < -1e-8``.
    """
    z = PY.number(z_eye, "z_eye")
    fovy = check_fovy(fovy_deg)
    h = _viewport_size(height, "height")
    _in_front(z, "the depth")
    return -(z * math.tan(fovy * math.pi / 360.0)) * 2.0 / h


def to_gl(px, height):
    """Top-left pixel ``(x, y)`` (y down, as a browser gives it) to GL ``(x, height - 1 - y)``."""
    x, y = PY.vec(px, 2, "pixel")
    h = _viewport_size(height, "height")
    return (float(x), float(h - 1 - y))


def from_gl(p_gl, height):
    """GL window pixel ``(x_gl, y_gl)`` (y up) back to top-left ``(x, height - 1 - y_gl)``."""
    return to_gl(p_gl, height)
