"""The "Hello World 3D" scene of the course: a ground, two cubes and a sky camera.

The whole scene is one small, versioned state (``SceneState``), the same
object a URL, the page and the API carry::

    {"version": 1, "sky": RBT, "cube1": RBT, "cube2": RBT,
     "eye": "sky"|"cube1"|"cube2", "object": "sky"|"cube1"|"cube2",
     "sky_frame": "world-sky"|"sky-sky", "arcball": true}

``eye`` is the frame we look from, ``object`` the frame a drag moves. Which
motion mode a drag uses follows from those two and ``sky_frame``
(``drag_mode``); the keys ``v``, ``o``, ``m`` and ``a`` change them (``key``).
Everything here is pure: functions take a state and return a new one.

>>> s = default_state()
>>> describe(s)
'Editing cube 1 w.r.t. sky eye (arcball)'
>>> s, message = key(s, "o")
>>> message
'Object: cube 2. Editing cube 2 w.r.t. sky eye (arcball)'
>>> drag(s, 640, 480, "left", (400, 240), (440, 240)).state.cube2.t  # turned about its own origin
(1.0, 0.0, 0.0)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple, Optional

from . import rbt as R
from .arcball import as_rbt, center_in_eye, screen_radius
from .errors import OutOfRangeError, ShapeError
from .motion import MODES, MotionResult, motion
from .projection import EYE_EPS, check_fovy, course_fovy, screen_to_eye_scale

VERSION = 1
#: The frames of the scene, in the order ``v`` and ``o`` cycle through them.
FRAMES = ("sky", "cube1", "cube2")
SKY_FRAMES = ("world-sky", "sky-sky")
#: Names a student reads in messages.
LABELS = {"sky": "sky", "cube1": "cube 1", "cube2": "cube 2"}

#: The ground: a square in the plane y = GROUND_Y, from -GROUND_HALF_SIZE to +GROUND_HALF_SIZE in x and z.
GROUND_Y = -2.0
GROUND_HALF_SIZE = 10.0
#: Two point lights, in world coordinates (the course's g_light1, g_light2).
LIGHTS = ((2.0, 3.0, 14.0), (-2.0, -3.0, -5.0))

_IDENTITY_R = (1.0, 0.0, 0.0, 0.0)
DEFAULT_SKY = R.RigTForm((0.0, 0.25, 4.0), _IDENTITY_R)
DEFAULT_CUBE1 = R.RigTForm((-1.0, 0.0, 0.0), _IDENTITY_R)
DEFAULT_CUBE2 = R.RigTForm((1.0, 0.0, 0.0), _IDENTITY_R)


@dataclass(frozen=True)
class SceneState:
    """The scene: three frames (RBTs in world coordinates) and the interaction modes.

    ``SceneState()`` is the initial scene (``default_state()``): the sky
    camera at ``(0, 0.25, 4)`` looking down -z at the two cubes side by side
    at ``x = -1`` and ``x = +1``; the eye is the sky, a drag moves cube 1.
    """

    version: int = VERSION
    sky: R.RigTForm = DEFAULT_SKY
    cube1: R.RigTForm = DEFAULT_CUBE1
    cube2: R.RigTForm = DEFAULT_CUBE2
    eye: str = "sky"
    object: str = "cube1"
    sky_frame: str = "world-sky"
    arcball: bool = True


def default_state() -> SceneState:
    """The scene the course starts with."""
    return SceneState()


# ---------------------------------------------------------------- JSON form

_FIELDS = ("version", "sky", "cube1", "cube2", "eye", "object", "sky_frame", "arcball")


def _choice(d, key, choices):
    value = d[key]
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(f'"{c}"' for c in choices)
        raise OutOfRangeError(f"state.{key} must be one of {listed}, got {value!r}")
    return value


def _rbt_from_dict(value, name) -> R.RigTForm:
    if not isinstance(value, dict):
        raise ShapeError(f'{name} must be an RBT object {{"t": [x, y, z], "r": [w, x, y, z]}}')
    extra = sorted(set(value) - {"t", "r"})
    if extra or "t" not in value or "r" not in value:
        raise ShapeError(
            f'{name} must have exactly the keys "t" (a 3-vector) and "r" (a unit quaternion), '
            f"got {sorted(value)}")
    for key in ("t", "r"):
        part = value[key]
        if not isinstance(part, (list, tuple)) or any(isinstance(c, bool) or not isinstance(c, (int, float))
                                                      for c in part):
            raise ShapeError(f"{name}.{key} must be a list of numbers")
    return as_rbt((value["t"], value["r"]), name)


def state_from_dict(d) -> SceneState:
    """Read and validate the contract's JSON state object.

    Every field is required except ``arcball`` (default true); ``version``
    must be 1; unknown keys and unknown names are refused. Each RBT's ``r``
    must be a unit quaternion. Raises ShapeError (missing or malformed
    field), OutOfRangeError (unknown key, version or name) or the errors of
    ``rbt`` (``not_unit``, ``finite_number``).
    """
    if not isinstance(d, dict):
        raise ShapeError("the scene state must be a JSON object")
    unknown = sorted(str(k) for k in set(d) - set(_FIELDS))
    if unknown:
        raise OutOfRangeError(
            f"the scene state has unknown fields {unknown}; the fields are {list(_FIELDS)}")
    missing = [k for k in _FIELDS if k not in d and k != "arcball"]
    if missing:
        raise ShapeError(f"the scene state is missing {missing}; a state has the fields {list(_FIELDS)}")
    version = d["version"]
    if isinstance(version, bool) or version != VERSION:
        raise OutOfRangeError(f"state.version must be {VERSION} (the only version there is), got {version!r}")
    arcball = d.get("arcball", True)
    if not isinstance(arcball, bool):
        raise ShapeError(f"state.arcball must be true or false, got {arcball!r}")
    return SceneState(
        version=VERSION,
        sky=_rbt_from_dict(d["sky"], "state.sky"),
        cube1=_rbt_from_dict(d["cube1"], "state.cube1"),
        cube2=_rbt_from_dict(d["cube2"], "state.cube2"),
        eye=_choice(d, "eye", FRAMES),
        object=_choice(d, "object", FRAMES),
        sky_frame=_choice(d, "sky_frame", SKY_FRAMES),
        arcball=arcball,
    )


def rbt_to_dict(a: R.RigTForm) -> dict:
    """An RBT as the contract's JSON object ``{"t": [x, y, z], "r": [w, x, y, z]}`` (plain floats)."""
    return {"t": [float(c) for c in a.t], "r": [float(c) for c in a.r]}


def state_to_dict(s: SceneState) -> dict:
    """The contract's JSON state object (plain lists, floats and strings)."""
    return {"version": s.version, "sky": rbt_to_dict(s.sky), "cube1": rbt_to_dict(s.cube1),
            "cube2": rbt_to_dict(s.cube2), "eye": s.eye, "object": s.object, "sky_frame": s.sky_frame,
            "arcball": bool(s.arcball)}


# ---------------------------------------------------------------- modes

def frame(state: SceneState, name: str) -> R.RigTForm:
    """The world frame of ``"sky"``, ``"cube1"`` or ``"cube2"``."""
    if name not in FRAMES:
        raise OutOfRangeError(f'frame name must be one of "sky", "cube1", "cube2", got {name!r}')
    return getattr(state, name)


def drag_mode(state: SceneState) -> Optional[str]:
    """The motion mode a drag uses now, as the course chooses it; ``None`` if refused.

    * a cube moved while the eye is elsewhere: ``"arcball_on_object"``;
    * an object moved while it is the eye: ``"ego"`` -- except the sky with
      ``sky_frame == "world-sky"``, which orbits the world: ``"arcball_on_world"``;
    * the sky moved while the eye is a cube: ``None`` (the course does not
      allow it: the sky camera is not in view, so there is nothing to grab).
    """
    if state.object == state.eye:
        if state.object == "sky" and state.sky_frame == "world-sky":
            return "arcball_on_world"
        return "ego"
    if state.object == "sky":
        return None
    return "arcball_on_object"


def arcball_center(state: SceneState) -> Optional[tuple]:
    """Where the arcball is drawn (world point), or ``None`` when there is none.

    There is one when ``state.arcball`` is on, the drag mode has a centre
    (the object's origin, or the world origin for ``arcball_on_world``) and
    that centre is in front of the eye.
    """
    mode = drag_mode(state)
    if not state.arcball or mode is None or MODES[mode].center is None:
        return None
    target, eye = frame(state, state.object), frame(state, state.eye)
    center = tuple(float(c) for c in MODES[mode].center(target, eye))
    if not center_in_eye(eye, center)[2] < -EYE_EPS:
        return None
    return center


def arcball_radius(state: SceneState, width, height, fovy_deg=None) -> Optional[float]:
    """The drawn arcball's radius in world units (the course's ``arcballScale * screenRadius``).

    ``screen_to_eye_scale`` at the centre's depth times the screen radius, so
    the sphere's outline on the screen is the disc the mouse grabs; ``None``
    when ``arcball_center`` is ``None``.
    """
    center = arcball_center(state)
    if center is None:
        return None
    fovy = course_fovy(width, height) if fovy_deg is None else check_fovy(fovy_deg)
    z = center_in_eye(frame(state, state.eye), center)[2]
    return screen_to_eye_scale(z, fovy, height) * screen_radius(width, height)


def describe(state: SceneState) -> str:
    """One line saying what a drag does now, e.g. ``"Editing cube 1 w.r.t. sky eye (arcball)"``."""
    obj, eye = LABELS[state.object], LABELS[state.eye]
    mode = drag_mode(state)
    ball = " (arcball)" if arcball_center(state) is not None else ""
    if mode is None:
        return f"Cannot edit sky while the eye is {eye}: press v to make the sky the eye"
    if mode == "arcball_on_world":
        return f"Editing sky eye w.r.t. world-sky frame{ball}"
    if mode == "ego" and state.object == "sky":
        return "Editing sky eye w.r.t. sky-sky frame (ego motion)"
    if mode == "ego":
        return f"Editing {obj} eye w.r.t. itself (ego motion)"
    return f"Editing {obj} w.r.t. {eye} eye{ball}"


# ---------------------------------------------------------------- input

class DragResult(NamedTuple):
    """A drag's outcome: the new state, a message for the student, the motion (None if refused)."""

    state: SceneState
    message: str
    motion: Optional[MotionResult]


def drag(state: SceneState, width, height, button, from_px, to_px,
         translation_scale=None, fovy_deg=None) -> DragResult:
    """Apply one mouse motion event to the scene (``/scene/drag``).

    The mode comes from ``drag_mode``; the object's frame is moved by
    ``motion.motion`` with the eye's frame and ``state.arcball``. A refused
    move (the sky while the eye is a cube) returns the state unchanged,
    with a message saying why and what to do. ``fovy_deg`` defaults to the
    course's (``projection.course_fovy``), as the renderer must too.
    """
    mode = drag_mode(state)
    if mode is None:
        return DragResult(
            state,
            f"The sky camera cannot be moved while the eye is {LABELS[state.eye]}: "
            f"press v to look from the sky, or o to pick a cube to move",
            None)
    eye, target = frame(state, state.eye), frame(state, state.object)
    moved = motion(width, height, eye, target, mode, button, from_px, to_px,
                   arcball=state.arcball, fovy_deg=fovy_deg, translation_scale=translation_scale)
    new = replace(state, **{state.object: moved.result})
    return DragResult(new, describe(new), moved)


#: What each key does (the course's keyboard callback).
KEYS = {
    "v": "cycle the eye: sky, cube 1, cube 2",
    "o": "cycle the object to move: sky, cube 1, cube 2",
    "m": "toggle the sky camera's frame: world-sky / sky-sky",
    "a": "arcball on / off",
}


def _next(name):
    return FRAMES[(FRAMES.index(name) + 1) % len(FRAMES)]


def key(state: SceneState, key: str):
    """Apply a key press (``/scene/key``): returns ``(new_state, message)``.

    ``v`` cycles the eye sky -> cube 1 -> cube 2 -> sky, ``o`` cycles the
    object the same way, ``m`` toggles ``sky_frame``, ``a`` toggles the
    arcball. Any other key raises OutOfRangeError.
    """
    if key == "v":
        new = replace(state, eye=_next(state.eye))
        what = f"Eye: {LABELS[new.eye]}"
    elif key == "o":
        new = replace(state, object=_next(state.object))
        what = f"Object: {LABELS[new.object]}"
    elif key == "m":
        new = replace(state, sky_frame="sky-sky" if state.sky_frame == "world-sky" else "world-sky")
        what = f"Sky frame: {new.sky_frame}"
    elif key == "a":
        new = replace(state, arcball=not state.arcball)
        what = f"Arcball {'on' if new.arcball else 'off'}"
    else:
        keys = "; ".join(f"{k}: {v}" for k, v in KEYS.items())
        raise OutOfRangeError(f"unknown key {key!r}; the keys are {keys}")
    return new, f"{what}. {describe(new)}"
