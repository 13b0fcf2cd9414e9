"""One viewer's scene: the state a WebSocket connection owns, and how input changes it.

A ``ViewSession`` is the course's program for one student or lecturer: the
scene state, the window size, and the drag in progress. ``apply(batch)``
runs a batch of checked client messages through ``quat_core.scene`` in the
order they arrived -- drags one motion event at a time, exactly as the
course's motion callback sees them -- and says what the batch needs drawn.
It does no I/O: ``server/view/stream.py`` feeds it and renders what it asks.

Why a batch: while a frame is being drawn, more mouse events arrive. They are
not queued as frames; they are applied together before the next frame, so the
picture always shows the newest state and a fast mouse never builds a queue.
Applying them one by one (rather than adding up the pixel deltas into one
big drag) keeps the result identical to the course's: an arcball drag from
a to b and on to c is not the arcball drag from a to c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from quat_core import rbt
from quat_core import scene
from quat_core.errors import QuatError
from quat_core.motion import MODES

from ..render.drawlist import MIN_SIDE  # the smallest side drawn, as POST /render
from .protocol import Message, ProtocolError

#: The viewport a connection starts with, until the page sends its own.
DEFAULT_VIEWPORT = (640, 480, 1.0)


def _finite(value) -> bool:
    """Every number in a JSON-like value is finite (what json.dumps(allow_nan=False) needs)."""
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


@dataclass(frozen=True)
class Viewport:
    """The view's size in CSS pixels and the device pixel ratio.

    Drags are in CSS pixels (what the browser reports), so a drag turns the
    cube by the same angle on any screen; frames are rendered at device
    pixels (``render_size``) so they are sharp on a high-density display.
    """

    width: int = DEFAULT_VIEWPORT[0]
    height: int = DEFAULT_VIEWPORT[1]
    dpr: float = DEFAULT_VIEWPORT[2]

    def render_size(self, max_side: int) -> tuple[int, int]:
        """Device pixels ``(round(width*dpr), round(height*dpr))``, scaled down to fit ``max_side``."""
        w, h = self.width * self.dpr, self.height * self.dpr
        shrink = min(1.0, max_side / max(w, h))
        return (min(max_side, max(MIN_SIDE, round(w * shrink))),
                min(max_side, max(MIN_SIDE, round(h * shrink))))


@dataclass
class Step:
    """What one batch of messages did, for the stream to act on.

    ``moving``: the last change was a drag and the pointer is still down
    (draw a quick JPEG, a still later); ``input``: the id of the last message
    applied so far (this batch's or an earlier one's): the state includes every
    message up to it; ``message``: the scene's last word for the
    student (a key's effect, a refused move); ``errors``: messages refused;
    ``asked``: a message wants a reply even if nothing changed (``still``, ``up``:
    the client learns that the still it has is the current one).
    """

    moving: bool = False
    input: int | None = None
    message: str | None = None
    errors: list[ProtocolError] = field(default_factory=list)
    asked: bool = False


@dataclass
class _Gesture:
    """The drag in progress: its button, and the translation scale of its first event."""

    button: str
    translation_scale: float | None = None


class ViewSession:
    """The scene, viewport and drag state of one connection (never shared)."""

    def __init__(self, max_side: int):
        self.max_side = max_side
        self.state = scene.default_state()
        self.viewport = Viewport()
        self.viewport_known = False  # no frame is drawn before the client says its size (see stream.py)
        self.gesture: _Gesture | None = None
        #: Object matrices drawn instead of the cubes' RBTs: a frame of the animator's matrix
        #: lerp (a state message's "matrices"); any other change of the scene drops them.
        self.models: dict = {}
        self.last_input: int | None = None  # the id of the last message applied
        self._frames = None  # (state, frames()) of the last state whose frames were computed

    # ------------------------------------------------------------- input

    def apply(self, batch: list) -> Step:
        """Apply a batch of ``Message`` (or ``ProtocolError``, passed through) in order."""
        step = Step(input=self.last_input)
        for item in batch:
            if isinstance(item, ProtocolError):
                step.errors.append(item)
                continue
            if item.id is not None:
                step.input = self.last_input = item.id
            before = self.state
            try:
                moved = self._apply_one(item, step)
                if self.state is not before and not _finite(self.frames()):
                    raise OverflowError("the result")
            except QuatError as e:  # a bad state object: quat_core says what is wrong
                self.state = before
                step.errors.append(ProtocolError(e.type, str(e)))
                continue
            except (ArithmeticError, ValueError):  # OverflowError: beyond a double, e.g. 10**400
                # Any state the REST API accepts is welcome here, but numbers whose motion or
                # matrices overflow a double cannot be drawn or sent (JSON has no infinity).
                self.state = before
                step.errors.append(ProtocolError(
                    "out_of_range", f"a {item.type} message gave numbers too large to compute with "
                    "(beyond a double's range); the scene is unchanged"))
                continue
            if moved is not None:
                step.moving = moved
        return step

    def _apply_one(self, m: Message, step: Step):
        """Apply one message; return True (a drag moved something), False (a still is due) or None."""
        kind = m.type
        if kind in ("drag", "key", "reset", "state"):
            self.models = {}
        if kind == "drag":
            button = m["button"]
            if self.gesture is None or self.gesture.button != button:
                self.gesture = _Gesture(button)  # a new drag (or a new button): a new scale
            result = scene.drag(self.state, self.viewport.width, self.viewport.height, button,
                                m["from"], m["to"], translation_scale=self.gesture.translation_scale)
            if result.motion is not None and self.gesture.translation_scale is None:
                # The arcball's z-translation keeps the scale it started with: the
                # course freezes it while the middle button is down, otherwise the
                # cube would speed up or slow down as it approaches the eye.
                self.gesture.translation_scale = result.motion.translation_scale
            if result.state == self.state:
                step.message = result.message  # refused: the sky while the eye is a cube
                return None
            self.state = result.state
            return True
        if kind == "down":
            self.gesture = _Gesture(m["button"])
            return None
        if kind == "up":
            # A still follows at once; if the pointer rested long enough for it to be sent
            # already, a reply without an image says so (else this id would go unanswered).
            self.gesture = None
            step.asked = True
            return False
        if kind == "viewport":
            self.viewport = Viewport(m["width"], m["height"], m["dpr"])
            self.viewport_known = True
        elif kind == "key":
            self.state, step.message = scene.key(self.state, m["key"])
        elif kind == "reset":
            self.state = scene.default_state()
            step.message = "Reset to the initial scene"
        elif kind == "state":
            self.state = scene.state_from_dict(m["state"])
            self.models = m.fields.get("matrices", {})
        elif kind == "still":
            step.asked = True
        # key, reset, state, viewport, still: the next drag event starts afresh
        if self.gesture is not None:
            self.gesture.translation_scale = None
        # A playback frame ("moving": true) is drawn like a drag: quick now, a still when it stops.
        return kind == "state" and m.fields.get("moving", False)

    # ------------------------------------------------------------- output

    def render_size(self) -> tuple[int, int]:
        return self.viewport.render_size(self.max_side)

    def snapshot(self):
        """What a still shows: equal snapshots give equal pictures."""
        return (self.state, self.render_size(), self.models)

    def frames(self) -> dict:
        """The numbers the page shows beside the view, all computed by quat_core.

        ``object`` and ``eye``: the manipulated object's and the eye's world
        frames (RBTs); ``a``: the auxiliary frame a drag uses now (``null``
        when the drag is refused); ``modelview``: the object's modelview
        matrix ``E^-1 O`` (4x4, row-major), what the shader receives.
        """
        s = self.state
        if self._frames is not None and self._frames[0] is s:
            return self._frames[1]  # apply() computed them to check the new state
        obj, eye = scene.frame(s, s.object), scene.frame(s, s.eye)
        mode = scene.drag_mode(s)
        aux = MODES[mode].aux(obj, eye) if mode is not None else None
        modelview = rbt.to_matrix(rbt.multiply(rbt.inverse(eye), obj))
        frames = {
            "object": {"name": s.object, "rbt": scene.rbt_to_dict(obj)},
            "eye": {"name": s.eye, "rbt": scene.rbt_to_dict(eye)},
            "a": None if aux is None else scene.rbt_to_dict(aux),
            "drag_mode": mode,
            "modelview": [[float(c) for c in row] for row in modelview],
        }
        self._frames = (s, frames)
        return frames
