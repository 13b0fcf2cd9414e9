"""Scene state -> draw list: everything about a frame except the pixels.

A pure function of its inputs, built from quat_core's RBTs exactly as the book
does it: for an object with frame ``O`` seen by an eye with frame ``E`` (both
world frames) the modelview matrix is ``MVM = E^-1 O``; the shader takes object
coordinates ``c`` to eye coordinates ``E^-1 O c`` and projects them with the
course's ``makeProjection``. Normals go to eye coordinates with the *normal
matrix*, the inverse transpose of the linear part of ``MVM`` (for a rigid
motion that is just its rotation; for the squashed matrices of the
interpolation panels it is not).

The GL side (``gl.py``) only sets these matrices as uniforms and draws, so
everything checked by the tests against quat_core happens here, in numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quat_core import quat as Q
from quat_core import rbt
from quat_core import scene as S
from quat_core.arcball import screen_radius
from quat_core.errors import OutOfRangeError
from quat_core.interpolation import interpolate
from quat_core.projection import course_fovy, make_projection

#: The smallest image side drawn: POST /render refuses less (422), the live view never asks for less.
MIN_SIDE = 16
#: The sky behind everything (the course's clear colour, 128/200/255).
CLEAR_COLOUR = (128 / 255, 200 / 255, 255 / 255)
#: The ground's colour (the course's 0.1, 0.95, 0.1).
GROUND_COLOUR = (0.1, 0.95, 0.1)
#: The two cubes: red and blue, told apart at a glance and by a test.
CUBE_COLOURS = {"cube1": (1.0, 0.0, 0.0), "cube2": (0.0, 0.0, 1.0)}
#: Side of each cube (the course's ``makeCube(1)``).
CUBE_SIZE = 1.0
#: The arcball's wireframe colour.
ARCBALL_COLOUR = (0.95, 0.95, 0.95)


@dataclass(frozen=True)
class Draw:
    """One mesh to draw: its name (a key of ``GLRenderer.meshes``), matrices, colour and shading.

    ``shading`` is ``"lit"`` (diffuse + specular from the two lights) or
    ``"solid"`` (the colour as is, the course's solid shader for the arcball).
    """

    mesh: str
    modelview: np.ndarray  # 4x4, E^-1 O
    normal_matrix: np.ndarray  # 3x3, inverse transpose of modelview[:3, :3]
    colour: tuple
    shading: str = "lit"


@dataclass(frozen=True)
class View:
    """One camera's picture in a rectangle of the image (x, y, w, h in GL window pixels)."""

    viewport: tuple
    projection: np.ndarray  # 4x4
    lights: tuple  # the two light positions, in *eye* coordinates
    draws: tuple


@dataclass(frozen=True)
class Frame:
    """A whole image: its size, background and the views drawn into it (in order)."""

    width: int
    height: int
    views: tuple
    clear_colour: tuple = CLEAR_COLOUR


def normal_matrix(linear: np.ndarray) -> np.ndarray:
    """Inverse transpose of a 3x3 linear map ``L``, for carrying normals.

    Computed as the cofactor matrix over the determinant: with ``a, b, c`` the
    rows of ``L``, ``L^-T`` has the rows ``(b x c, c x a, a x b) / det L``, and
    ``det L = a . (b x c)``. A tangent ``t`` of a surface goes to ``L t``; the
    normal must stay perpendicular to it, and ``(L^-T n) . (L t) = n . t = 0``.

    A singular map (matrix lerp halfway to a 180-degree turn collapses the
    cube to a segment) has no inverse; then the cofactor matrix alone is used:
    it still turns normals the right way wherever the surface keeps an area,
    and it is finite, so the picture is drawn, not a 500. (The shader
    normalizes, so the missing 1/det scale does not matter.)
    """
    # Plain floats, not np.cross: a 3x3 is too small for numpy's per-call overhead
    # (this runs for every draw of every frame; 10x faster so).
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = np.asarray(linear, dtype=float).tolist()
    cofactor = np.array([[b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0],   # b x c
                         [c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0],   # c x a
                         [a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0]])  # a x b
    with np.errstate(all="ignore"):
        det = float(a0 * cofactor[0, 0] + a1 * cofactor[0, 1] + a2 * cofactor[0, 2])
        n = cofactor / det if abs(det) > 1e-12 else cofactor
    return n if np.all(np.isfinite(n)) else np.eye(3)


#: Largest coordinate handed to GL (it computes in float32, whose range ends near 3.4e38).
MAX_GL_COORD = 1e30


def _gl_safe(m: np.ndarray) -> bool:
    """Finite and within float32 range (NaN fails the comparison too)."""
    return bool(np.abs(m).max() < MAX_GL_COORD)


def _draw(mesh, eye_inv, model, colour, shading="lit"):
    """The Draw of ``mesh`` with modelview ``E^-1 O``, or None if the numbers are out of GL's range
    (an object 1e300 units away is simply not drawn; the request still gets its picture).
    Callers run it under ``np.errstate(all="ignore")``: such overflows are expected."""
    mvm = eye_inv @ model
    if not _gl_safe(mvm):
        return None
    return Draw(mesh, mvm, normal_matrix(mvm[:3, :3]), tuple(colour), shading)


def _drawable(*draws) -> tuple:
    return tuple(d for d in draws if d is not None)


def _matrix(a) -> np.ndarray:
    return np.array(rbt.to_matrix(a), dtype=float)


def _scale(s: float) -> np.ndarray:
    return np.diag([s, s, s, 1.0])


def _eye_lights(eye_inv: np.ndarray, lights) -> tuple:
    """World light positions in eye coordinates, ``E^-1 p`` (the shader works in eye space),
    clamped to GL's float range."""
    eye = np.array([(eye_inv @ np.array([*p, 1.0]))[:3] for p in lights])
    if not _gl_safe(eye):
        eye = np.clip(np.nan_to_num(eye), -MAX_GL_COORD, MAX_GL_COORD)
    return tuple(tuple(float(c) for c in e) for e in eye)


def scene_frame(state, width: int, height: int, arcball_scale=None, models=None) -> Frame:
    """The draw list of the course's scene for ``state`` (a ``quat_core.scene.SceneState``).

    Ground, the two cubes, and the arcball where the course shows it: around
    ``arcball_center(state)`` (none in ego motion or with the arcball off),
    only when that centre is in front of the eye. ``arcball_scale`` (eye units per
    pixel), when given, replaces the one computed at the centre's depth: the course keeps
    the scale a z-drag started with, so the ball keeps its world size while it moves.
    ``models`` (``{"cube1": 4x4, "cube2": 4x4}``, either optional) draws a cube with that
    object matrix instead of its RBT: the animator's matrix lerp, not rigid, drawn as it is.
    """
    with np.errstate(all="ignore"):  # far-out (finite) inputs may overflow: _draw drops those
        return _scene_frame(state, width, height, arcball_scale, models or {})


def _scene_frame(state, width, height, arcball_scale, models) -> Frame:
    eye = S.frame(state, state.eye)
    eye_inv = _matrix(rbt.inverse(eye))
    fovy = course_fovy(width, height)
    projection = np.array(make_projection(fovy, width / height), dtype=float)
    identity = np.eye(4)
    draws = [_draw("ground", eye_inv, identity, GROUND_COLOUR)]
    for name in ("cube1", "cube2"):
        # The eye's own cube is seen from inside, where the course's back-face culling
        # leaves nothing of it: it is left out.
        if name != state.eye:
            model = models[name] if name in models else _matrix(getattr(state, name))
            draws.append(_draw("cube", eye_inv, np.asarray(model, dtype=float), CUBE_COLOURS[name]))
    center = S.arcball_center(state)  # None in ego motion, with the arcball off, or behind the eye
    if center is not None:
        # radius: the arcball scale (eye units per pixel at the centre's depth) times the
        # screen radius 0.25 min(w, h), so its outline is the disc a drag grabs
        if arcball_scale is None:
            radius = S.arcball_radius(state, width, height, fovy)
        else:
            radius = float(arcball_scale) * screen_radius(width, height)
        model = _matrix(rbt.RigTForm(tuple(center), Q.IDENTITY)) @ _scale(radius)
        draws.append(_draw("sphere", eye_inv, model, ARCBALL_COLOUR, "solid"))
    view = View((0, 0, width, height), projection, _eye_lights(eye_inv, S.LIGHTS), _drawable(*draws))
    return Frame(width, height, (view,))


#: The camera of the interpolation panels: looking at the cube at the origin from
#: above, right and in front, so that each face's turn can be seen.
PANEL_EYE_POSITION = (2.2, 1.8, 3.4)
PANEL_FOVY_DEG = 45.0
PANEL_LIGHTS = ((4.0, 6.0, 10.0), (-6.0, -2.0, -4.0))
PANEL_CUBE_SIZE = 1.4
PANEL_CLEAR_COLOUR = (0.93, 0.93, 0.95)
EDGE_COLOUR = (0.1, 0.1, 0.12)


def look_at(position, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)) -> rbt.RigTForm:
    """The eye frame at ``position`` whose -z axis points at ``target`` (y as close to ``up`` as possible)."""
    p, t, u = (np.array(v, dtype=float) for v in (position, target, up))
    z = p - t
    z /= np.linalg.norm(z)
    x = np.cross(u, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.column_stack([x, y, z])
    return rbt.RigTForm(tuple(float(c) for c in p), tuple(float(c) for c in Q.from_matrix(r.tolist())))


def panel_fovy(width: int, height: int) -> float:
    """The panels' vertical field of view: 45 degrees, widened in a portrait panel so the
    horizontal one stays 45 (as ``course_fovy`` does for 60): narrow panels still show the cube."""
    if width >= height:
        return PANEL_FOVY_DEG
    return math.degrees(2.0 * math.atan(math.tan(math.radians(PANEL_FOVY_DEG) / 2.0) * height / width))


def panel_layout(width: int, n: int) -> list:
    """``n`` panels side by side: ``(x, w)`` of each, the remainder given to the last."""
    w = width // n
    return [(i * w, w if i < n - 1 else width - w * (n - 1)) for i in range(n)]


def interpolation_frame(r0, r1, alpha, methods, width: int, height: int):
    """One panel per method, left to right: the cube under that method's 3x3 matrix at ``alpha``,
    drawn as it is (a matrix-lerp squash stays squashed). Returns ``(frame, results)`` with
    the ``quat_core.interpolation.InterpolationResult`` of each panel, for the labels."""
    with np.errstate(all="ignore"):
        return _interpolation_frame(r0, r1, alpha, methods, width, height)


def _interpolation_frame(r0, r1, alpha, methods, width, height):
    eye = look_at(PANEL_EYE_POSITION)
    eye_inv = _matrix(rbt.inverse(eye))
    lights = _eye_lights(eye_inv, PANEL_LIGHTS)
    views, results = [], []
    for (x, w), method in zip(panel_layout(width, len(methods)), methods):
        result = interpolate(r0, r1, alpha, method)
        if not _gl_safe(np.array(result.matrix, dtype=float)):
            raise OutOfRangeError(
                f"alpha = {float(alpha):g} makes the {method} matrix too large to draw (it overflows); "
                f"use an alpha of moderate size, such as one between 0 and 1")
        model = np.eye(4)
        model[:3, :3] = np.array(result.matrix, dtype=float) * PANEL_CUBE_SIZE
        projection = np.array(make_projection(panel_fovy(w, height), w / height), dtype=float)
        # The edges, a hair outside the faces so they win the depth test, keep a squashed
        # cube visible even where it has no area left (a segment at det = 0).
        edges = model @ _scale(1.004)
        views.append(View((x, 0, w, height), projection, lights,
                          _drawable(_draw("face_cube", eye_inv, model, (1.0, 1.0, 1.0)),
                                    _draw("cube_edges", eye_inv, edges, EDGE_COLOUR, "solid"))))
        results.append(result)
    return Frame(width, height, tuple(views), clear_colour=PANEL_CLEAR_COLOUR), results


def interpolation_labels(frame: Frame, methods, results) -> list:
    """``(x, y, text, max_width)`` per panel (top-left pixels): the method's name, and on a
    second line its matrix's determinant and whether it is still a rotation."""
    labels = []
    for view, method, r in zip(frame.views, methods, results):
        verdict = "rotation" if r.is_rotation else "NOT a rotation"
        det = f"{r.det:.2f}" if abs(r.det) < 1000 else f"{r.det:.3g}"
        labels.append((view.viewport[0] + 4, 3, f"{method}\ndet {det}, {verdict}", view.viewport[2] - 8))
    return labels


# --- lesson pictures: the cube, the axis k̂ as an arrow, the angle as an arc, -------------
# ghosted keyframes and in-betweens (POST /render/lesson, server/render/lesson_views.py)

#: Styles of a lesson cube: the lit, face-coloured cube; a keyframe's dark wire
#: cube; an in-between's light wire cube (ghosts: seen through, never hiding the cube).
LESSON_CUBE_STYLES = {"solid": ("face_cube", None), "keyframe": ("cube_edges", (0.1, 0.1, 0.12)),
                      "ghost": ("cube_edges", (0.45, 0.47, 0.52))}
LESSON_CUBE_SIZE = 1.0
#: The axis arrow's length and colour, the arc's radius and colour (orange: the lessons' c1).
AXIS_LENGTH = 1.5
AXIS_COLOUR = (0.85, 0.35, 0.05)
ARC_RADIUS = 1.05
#: Colours of extra vectors (a vector c and its image q c q⁻¹): blue, then purple.
VECTOR_COLOURS = ((0.05, 0.36, 0.68), (0.5, 0.13, 0.8), (0.08, 0.5, 0.2), (0.2, 0.2, 0.2))
#: One arc dot per this many degrees (an angle of 720° is 96 dots, a spiral of two turns).
ARC_STEP_DEG = 7.5


def _basis_along(k) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector ``k`` (the other two complete it)."""
    k = np.asarray(k, dtype=float)
    helper = np.array([0.0, 1.0, 0.0]) if abs(k[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, k)
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(k, u), k])


def _box(centre, rotation, sizes) -> np.ndarray:
    """The model matrix of a unit cube scaled by ``sizes`` (along the columns of ``rotation``) at ``centre``."""
    m = np.eye(4)
    m[:3, :3] = rotation @ np.diag(sizes)
    m[:3, 3] = centre
    return m


def _arrow(eye_inv, v, length, colour) -> list:
    """An arrow from the origin along ``v`` (a shaft and a head, both thin boxes)."""
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        return []
    k = np.asarray(v, dtype=float) / n
    rot = _basis_along(k)
    return [_draw("cube", eye_inv, _box(k * length / 2, rot, (0.04, 0.04, length)), colour),
            _draw("cube", eye_inv, _box(k * (length + 0.06), rot, (0.13, 0.13, 0.18)), colour)]


def _arc(eye_inv, axis, angle_deg) -> list:
    """The angle as dots on a circle about ``axis`` (right-handed), from a fixed start; past a
    whole turn the circle widens into a spiral, so 720° reads as two turns, not as none."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    rot = _basis_along(k)
    u, w = rot[:, 0], rot[:, 1]
    steps = max(1, int(math.ceil(abs(angle_deg) / ARC_STEP_DEG)))
    draws = [_draw("cube", eye_inv, _box(u * ARC_RADIUS, rot, (0.07, 0.07, 0.07)), EDGE_COLOUR, "solid")]
    for i in range(1, steps + 1):
        s = math.radians(angle_deg) * i / steps
        r = ARC_RADIUS + 0.1 * abs(s) / (2 * math.pi)
        size = 0.09 if i == steps else 0.05
        draws.append(_draw("cube", eye_inv, _box(r * (math.cos(s) * u + math.sin(s) * w), rot,
                                                 (size, size, size)), AXIS_COLOUR, "solid"))
    return draws


def _lesson_eye(panels, direction=None) -> tuple:
    """The panels' camera: looking at the origin from ``direction`` (PANEL_EYE_POSITION's by
    default), far enough back for every cube and vector. y is up, unless the camera looks
    along y (from above or below): then -z is up, so the picture is never undefined."""
    reach = max([float(np.linalg.norm(c["t"])) for p in panels for c in p["cubes"]]
                + [float(np.linalg.norm(v)) - 1.0 for p in panels for v in p.get("vectors", ())], default=0.0)
    direction = np.asarray(PANEL_EYE_POSITION if direction is None else direction, dtype=float)
    direction = direction / np.abs(direction).max()  # first to about 1: a huge or tiny one normalizes too
    direction = direction / np.linalg.norm(direction)
    distance = max(float(np.linalg.norm(PANEL_EYE_POSITION)),
                   (reach + 1.5) / math.tan(math.radians(PANEL_FOVY_DEG) / 2))
    up = (0.0, 1.0, 0.0) if abs(direction[1]) < 0.99 else (0.0, 0.0, -1.0)
    eye = look_at(tuple(direction * distance), up=up)
    return eye, _matrix(rbt.inverse(eye))


def lesson_frame(panels, width: int, height: int, eye_direction=None) -> Frame:
    """One view per panel, side by side. A panel is a dict: ``cubes`` (each ``{"r": unit
    quaternion, "t": 3-vector, "style": "solid" | "keyframe" | "ghost"}``), optional ``axis``
    (drawn as an arrow) and ``angle_deg`` (an arc about it), ``vectors`` (arrows from the
    origin). Quaternions are normalized here (a zero one is an error of the request).
    ``eye_direction``: where the camera looks from (see ``_lesson_eye``)."""
    with np.errstate(all="ignore"):
        eye, eye_inv = _lesson_eye(panels, eye_direction)
        lights = _eye_lights(eye_inv, PANEL_LIGHTS)
        views = []
        for (x, w), p in zip(panel_layout(width, len(panels)), panels):
            draws = []
            for c in p["cubes"]:
                mesh, colour = LESSON_CUBE_STYLES[c["style"]]
                model = _matrix(rbt.RigTForm(tuple(map(float, c["t"])), tuple(Q.normalize(c["r"]))))
                draws.append(_draw(mesh, eye_inv, model @ _scale(LESSON_CUBE_SIZE * (1.004 if colour else 1.0)),
                                   colour or (1.0, 1.0, 1.0), "solid" if colour else "lit"))
            axis = p.get("axis")
            if axis is not None and np.linalg.norm(axis) > 1e-9:
                draws += _arrow(eye_inv, axis, AXIS_LENGTH, AXIS_COLOUR)
                if p.get("angle_deg"):
                    draws += _arc(eye_inv, axis, float(p["angle_deg"]))
            for v, colour in zip(p.get("vectors", ()), VECTOR_COLOURS):
                draws += _arrow(eye_inv, v, float(np.linalg.norm(v)), colour)
            projection = np.array(make_projection(panel_fovy(w, height), w / height), dtype=float)
            views.append(View((x, 0, w, height), projection, lights, _drawable(*draws)))
        return Frame(width, height, tuple(views), clear_colour=PANEL_CLEAR_COLOUR)


def lesson_labels(frame: Frame, panels) -> list:
    """``(x, y, text, max_width)`` per labelled panel, at its top left."""
    return [(v.viewport[0] + 4, 3, p["label"], v.viewport[2] - 8)
            for v, p in zip(frame.views, panels) if p.get("label")]
