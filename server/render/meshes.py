"""The geometry of the scene, as the course's ``geometrymaker.h`` makes it.

Every mesh is a flat float32 array of vertices, each ``(x, y, z, nx, ny, nz,
r, g, b)``: position and normal in the object's own frame, and a per-vertex
colour that the shader multiplies with the draw's colour (white, i.e. no
change, except on :func:`face_cube`). Triangles are listed vertex by vertex
(no index buffer: the meshes are tiny and a plain list is easiest to read).

Pure numpy, no GL: the GL side (``gl.py``) uploads these arrays once.
"""

from __future__ import annotations

import math

import numpy as np

WHITE = (1.0, 1.0, 1.0)

# The six faces of a cube: (normal, first in-face axis, second in-face axis),
# the two axes chosen so that (a, b, n) is right-handed (counter-clockwise
# seen from outside, as OpenGL expects front faces).
_FACES = (
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
)

#: Face colours of :func:`face_cube` (+x, -x, +y, -y, +z, -z): the interpolation
#: panels need a cube whose orientation can be read off at a glance.
FACE_COLOURS = (
    (0.95, 0.25, 0.2),   # +x red
    (0.35, 0.1, 0.08),   # -x dark red
    (0.3, 0.85, 0.3),    # +y green
    (0.08, 0.3, 0.1),    # -y dark green
    (0.25, 0.45, 1.0),   # +z blue
    (0.08, 0.12, 0.35),  # -z dark blue
)


def _quad(corners, normal, colour):
    """Two triangles (0, 1, 2), (0, 2, 3) of a quad given counter-clockwise."""
    return [(*corners[i], *normal, *colour) for i in (0, 1, 2, 0, 2, 3)]


def cube(size: float = 1.0, colours=None) -> np.ndarray:
    """The course's ``makeCube(size)``: an axis-aligned cube of side ``size`` about the origin."""
    h = size / 2.0
    rows = []
    for k, (n, a, b) in enumerate(_FACES):
        n_, a_, b_ = (np.array(v, dtype=float) for v in (n, a, b))
        centre = n_ * h
        corners = [centre + h * (sa * a_ + sb * b_) for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        rows += _quad(corners, n, colours[k] if colours else WHITE)
    return np.array(rows, dtype="f4")


def face_cube(size: float = 1.0) -> np.ndarray:
    """A cube with one colour per face (:data:`FACE_COLOURS`)."""
    return cube(size, FACE_COLOURS)


def ground(y: float, half_size: float) -> np.ndarray:
    """The course's ground: the square ``|x|, |z| <= half_size`` at height ``y``, normal +y."""
    g = half_size
    corners = [(-g, y, -g), (-g, y, g), (g, y, g), (g, y, -g)]
    return np.array(_quad(corners, (0, 1, 0), WHITE), dtype="f4")


def wire_sphere(slices: int = 20, stacks: int = 12) -> np.ndarray:
    """A unit sphere as line segments (``GL_LINES``): ``stacks - 1`` latitude circles and
    ``slices`` meridians. The course draws its arcball as a wireframe of ``makeSphere(1, 20,
    20)``; lines along latitudes and longitudes read the same, without the triangle diagonals.
    Each segment costs llvmpipe a fixed setup: 460 of them draw in about 0.28 ms, 744
    (24 x 16) in 0.38 ms, which matters in a 3 ms frame."""
    rows = []

    def point(theta, phi):  # theta: polar angle from +y, phi: azimuth
        p = (math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi))
        return (*p, *p, *WHITE)  # on a unit sphere the normal is the position

    for i in range(1, stacks):
        theta = math.pi * i / stacks
        for j in range(slices):
            rows += [point(theta, 2 * math.pi * j / slices), point(theta, 2 * math.pi * (j + 1) / slices)]
    for j in range(slices):
        phi = 2 * math.pi * j / slices
        for i in range(stacks):
            rows += [point(math.pi * i / stacks, phi), point(math.pi * (i + 1) / stacks, phi)]
    return np.array(rows, dtype="f4")


def cube_edges(size: float = 1.0) -> np.ndarray:
    """The 12 edges of :func:`cube` as line segments (``GL_LINES``)."""
    h = size / 2.0
    rows = []
    corners = [(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            if sum(u != v for u, v in zip(a, b)) == 1:  # differ in one coordinate: an edge
                rows += [(*a, 0.0, 0.0, 1.0, *WHITE), (*b, 0.0, 0.0, 1.0, *WHITE)]
    return np.array(rows, dtype="f4")
