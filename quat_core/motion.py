"""The motion callback: one mouse motion event moves one frame, as the course does it.

A drag is a stream of motion events. Each event turns a mouse delta into a
rigid motion ``M`` (a rotation for the left button, a translation for the
right or middle one), picks an auxiliary frame ``A`` to express it in, and
moves the target frame ``O`` to ``do_m_to_o_wrt_a(M, O, A) = A M A^-1 O``:

* **arcball_on_object** -- a cube moved while the eye is elsewhere.
  ``A = mixed_frame(O, E)``: at the cube's origin, with the eye's axes, so
  the cube turns about its own centre but about axes that look fixed on the
  screen.
* **arcball_on_world** -- the sky camera moved w.r.t. the world-sky frame.
  ``A = mixed_frame(identity, E)``: at the world origin, with the eye's axes.
  The camera orbits the world origin. ``M`` is inverted (rotation and
  translation), so the *picture* moves the way the mouse does.
* **ego** -- the eye moved w.r.t. itself (``O = E``, ``A = E``). Only the
  rotation is inverted: dragging right turns the view to the right, but
  moving the mouse right still moves the eye right.

Those rules live in the ``MODES`` table below, one row per mode, read by one
short function; nothing else branches on the mode.

Mouse deltas are in GL window coordinates: ``dx = x_to - x_from`` and
``dy = y_gl_to - y_gl_from`` with y up (the opposite sign of a browser's y).
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Optional

from . import quat as Q
from . import rbt as R
from ._num import PY
from .arcball import ArcballResult, arcball as _arcball, as_rbt, center_in_eye
from .errors import OutOfRangeError
from .projection import EYE_EPS, _viewport_size, check_fovy, course_fovy, screen_to_eye_scale, to_gl

#: Eye units per pixel for a translation when the arcball gives no scale (the course's 0.01).
DEFAULT_TRANSLATION_SCALE = 0.01
#: ``target`` must equal ``eye`` within this (``t`` element-wise, ``r`` up to sign) for ego motion.
EGO_TOL = 1e-9

BUTTONS = ("left", "right", "middle")


class Mode(NamedTuple):
    """One row of the modes table.

    ``aux(target, eye)`` is the auxiliary frame ``A``; ``center(target, eye)``
    the arcball's centre in world coordinates, or ``None`` where the mode has
    no arcball; ``invert_rotation`` / ``invert_translation`` say which part of
    ``M`` is inverted before it is applied.
    """

    aux: Callable
    center: Optional[Callable]
    invert_rotation: bool
    invert_translation: bool
    description: str


_ORIGIN = (0.0, 0.0, 0.0)

#: The course's motion modes: mode name -> how M is expressed and applied.
MODES = {
    "arcball_on_object": Mode(
        aux=lambda target, eye: R.mixed_frame(target, eye),
        center=lambda target, eye: target.t,
        invert_rotation=False, invert_translation=False,
        description="a cube moved while the eye is elsewhere: about its own origin, along the eye's axes"),
    "arcball_on_world": Mode(
        aux=lambda target, eye: R.mixed_frame(R.IDENTITY, eye),
        center=lambda target, eye: _ORIGIN,
        invert_rotation=True, invert_translation=True,
        description="the sky camera orbiting the world origin (the world-sky frame)"),
    "ego": Mode(
        aux=lambda target, eye: eye,
        center=None,
        invert_rotation=True, invert_translation=False,
        description="the eye moved w.r.t. itself (ego motion)"),
}


class MotionResult(NamedTuple):
    """What one motion event did.

    ``result`` is the moved target, ``m`` the motion after inversion, ``a`` the
    auxiliary frame, ``translation_scale`` the eye units per pixel used for a
    translation, ``arcball`` the arcball step (``None`` when the arcball is not
    in use). ``result == do_m_to_o_wrt_a(m, target, a)``.

    While the arcball is in use ``arcball`` is filled in for every button (the
    right and middle buttons take their scale from it); its ``quat`` is then
    the rotation a left drag would have made, before inversion.
    """

    result: R.RigTForm
    m: R.RigTForm
    a: R.RigTForm
    translation_scale: float
    arcball: Optional[ArcballResult]


def mouse_rotation(dx, dy):
    """``makeXRotation(-dy) makeYRotation(dx)``: the course's rotation without the arcball.

    One degree per pixel: a drag to the right turns about the eye's y axis,
    a drag up (dy > 0) about its x axis, tipping the top away.

    >>> [round(c, 4) for c in mouse_rotation(90, 0)]  # 90 px right: 90 degrees about y
    [0.7071, 0.0, 0.7071, 0.0]
    """
    return Q.multiply(Q.make_x_rotation(-dy), Q.make_y_rotation(dx))


def _check_choice(value, choices, name):
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(f'"{c}"' for c in choices)
        raise OutOfRangeError(f"{name} must be one of {listed}, got {value!r}")
    return value


def _same_frame(a: R.RigTForm, b: R.RigTForm) -> bool:
    """Equal within EGO_TOL: ``t`` element-wise, ``r`` up to sign (q and -q are one rotation)."""
    if any(abs(u - v) > EGO_TOL for u, v in zip(a.t, b.t)):
        return False
    same = all(abs(u - v) <= EGO_TOL for u, v in zip(a.r, b.r))
    flipped = all(abs(u + v) <= EGO_TOL for u, v in zip(a.r, b.r))
    return same or flipped


def _invert(m: R.RigTForm, rotation: bool, translation: bool) -> R.RigTForm:
    """Invert the rotation and/or translation part of M (M is one or the other)."""
    t = tuple(-c for c in m.t) if translation else m.t
    r = Q.conjugate(m.r) if rotation else m.r
    return R.RigTForm(t, r)


def motion(width, height, eye, target, mode, button, from_px, to_px,
           arcball=True, fovy_deg=None, translation_scale=None) -> MotionResult:
    """One motion event of the course's motion callback (the ``/motion`` endpoint).

    ``eye`` and ``target`` are world frames (RBTs); ``target`` is moved.
    ``mode`` is ``"arcball_on_object"``, ``"arcball_on_world"`` or ``"ego"``
    (see ``MODES``); ``button`` ``"left"`` (rotate), ``"right"`` (translate in
    eye x/y) or ``"middle"`` (translate in eye z); ``from_px``/``to_px`` are
    top-left pixels of the window ``width x height``.

    The arcball is *in use* when ``arcball`` is true, the mode has a centre
    and that centre is in front of the eye. Then the left button rotates by
    ``[0, v1][0, -v0]`` and translations move ``s`` = the course's
    ``getScreenToEyeScale`` at the centre's depth per pixel. Otherwise the
    rotation is ``makeXRotation(-dy) makeYRotation(dx)`` -- except that with
    ``arcball`` true and the centre behind the eye it is the identity -- and
    ``s = 0.01``. ``translation_scale``, when given, is ``s`` (any finite
    number; the course's ego-motion solution uses 0.02).

    Raises OutOfRangeError for an unknown mode or button, a window side < 1,
    or (in ego mode) a ``target`` that is not the ``eye``.

    >>> sky = ((0.0, 0.25, 4.0), (1.0, 0.0, 0.0, 0.0))
    >>> cube = ((-1.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    >>> res = motion(640, 480, sky, cube, "arcball_on_object", "right", (200, 240), (210, 240))
    >>> round(res.translation_scale, 6), [round(c, 6) for c in res.result.t]  # 10 px right
    (0.009623, [-0.903775, 0.0, 0.0])
    """
    w = _viewport_size(width, "width")
    h = _viewport_size(height, "height")
    rule = MODES[_check_choice(mode, tuple(MODES), "mode")]
    _check_choice(button, BUTTONS, "button")
    if not isinstance(arcball, bool):
        raise OutOfRangeError(f"arcball must be true or false, got {arcball!r}")
    e = as_rbt(eye, "eye")
    o = as_rbt(target, "target")
    if mode == "ego" and not _same_frame(o, e):
        raise OutOfRangeError(
            "ego motion moves the eye w.r.t. itself, so target must be the eye's frame "
            f"(equal within {EGO_TOL:g}, r up to sign); use arcball_on_object to move "
            "another frame, or send the eye as target")
    fovy = course_fovy(w, h) if fovy_deg is None else check_fovy(fovy_deg)
    p0, p1 = to_gl(from_px, h), to_gl(to_px, h)
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    use_arcball = arcball and rule.center is not None
    ball = None
    scale = DEFAULT_TRANSLATION_SCALE
    if use_arcball:
        center = rule.center(o, e)
        z = center_in_eye(e, center)[2]
        if z < -EYE_EPS:
            ball = _arcball(w, h, e, center, from_px, to_px, fovy)
            scale = screen_to_eye_scale(z, fovy, h)
    if translation_scale is not None:
        scale = PY.number(translation_scale, "translation_scale")

    if button == "left":
        if ball is not None:
            r = ball.quat
        elif use_arcball:  # arcball on, but its centre is behind the eye: no rotation
            r = Q.IDENTITY
        else:
            r = mouse_rotation(dx, dy)
        m = R.RigTForm((0.0, 0.0, 0.0), Q.normalize(r))
    elif button == "right":
        m = R.RigTForm((dx * scale, dy * scale, 0.0), Q.IDENTITY)
    else:
        m = R.RigTForm((0.0, 0.0, -dy * scale), Q.IDENTITY)

    m = _invert(m, rule.invert_rotation, rule.invert_translation)
    a = rule.aux(o, e)
    return MotionResult(R.do_m_to_o_wrt_a(m, o, a), m, a, scale, ball)
