"""What a live view sends, and when: a moving frame, a still, a note, or nothing yet.

No sockets and no renderer here: ``stream.py`` asks :meth:`Scheduler.next_frame`
after each batch of input, draws what it says, and reports back. The rules:

- while the pointer moves (the batch's last change was a drag, or a playback
  frame), a quick JPEG whose size and anti-aliasing the frame budget picks
  (``budget.FrameBudget``), and the still becomes due ``STILL_DELAY_S`` later;
- once it stops (an ``up``, a key, or no input for ``STILL_DELAY_S``), a
  full-size, lossless, anti-aliased PNG of the same state, unless the
  connection's still rate (``budget.PixelBucket``) says later;
- nothing changed but the client wants words (a refused move, a key's message,
  ``still``/``up``): a note, a state message without a picture;
- nothing at all until the client has said its viewport, for at most
  ``FIRST_STILL_DELAY_S`` (then the default 640x480).
"""

from __future__ import annotations

from dataclasses import dataclass

from .budget import FrameBudget, PixelBucket
from .session import Step, ViewSession

#: No input for this long after a moving frame: draw the still.
STILL_DELAY_S = 0.035
#: Until the client has sent its viewport, nothing is drawn (a frame at the wrong
#: size, or of the default scene a moment before the client's own state, would
#: only flash by); after this long without one, the default 640x480 is drawn.
FIRST_STILL_DELAY_S = 0.1
#: JPEG quality of the frames drawn while the pointer moves: above it a moving frame gains
#: bytes, not fidelity, since its aliased edges, not JPEG, set how far it is from the still
#: (docs/rendering.md, "Moving frames: size, MSAA and JPEG by measurement").
JPEG_QUALITY = 60
#: Pixels of stills a connection may have drawn per second, and saved up: a
#: 1312x986 projector view gets about six stills a second, a 2048x2048 one two.
STILL_PIXELS_PER_S = 8e6
STILL_PIXELS_BURST = 8e6
#: Longest wait before retrying a still the renderer was too busy for.
MAX_RETRY_S = 1.0


@dataclass(frozen=True)
class Frame:
    """One thing to send: ``still`` True (a PNG still), False (a moving JPEG) or None (a note:
    no picture); the picture's size in device pixels, its scale of the view, MSAA, format."""

    still: bool | None
    width: int = 0
    height: int = 0
    scale: float = 1.0
    msaa: bool = False
    fmt: str | None = None


NOTE = Frame(None)


class Scheduler:
    """One connection's timing of frames and its frame budget (``now``: the event loop's clock)."""

    def __init__(self, frame_budget_ms: float, now: float):
        self.budget = FrameBudget(frame_budget_ms)
        self.stills = PixelBucket(STILL_PIXELS_PER_S, STILL_PIXELS_BURST)
        self.first_frame_at = self.still_due = now + FIRST_STILL_DELAY_S
        self.shown = None  # the session snapshot of the last still sent (or being sent)

    def wait_s(self, now: float) -> float | None:
        """How long to wait for input before looking again (None: until input comes)."""
        return None if self.still_due is None else max(0.0, self.still_due - now)

    def next_frame(self, step: Step, session: ViewSession, had_input: bool, now: float) -> Frame | None:
        """What to send after ``step`` (None: nothing now). ``had_input``: the batch held messages."""
        if not session.viewport_known and now < self.first_frame_at:
            return None  # the viewport is surely on its way
        if step.moving:
            width, height = session.render_size()
            level = self.budget.choose(width, height)
            return Frame(False, level.width, level.height, level.scale, level.msaa, "jpeg")
        if session.snapshot() != self.shown:
            if not (had_input or now >= (self.still_due or 0)):
                return None
            width, height = session.render_size()
            wait = self.stills.wait_s(width * height)
            if wait > 0:
                self.still_due = now + wait
                return None
            return Frame(True, width, height, 1.0, True, "png")
        if step.message is not None or step.asked:
            return NOTE  # e.g. a refused move: words, no new picture
        return None

    def queued(self, frame: Frame, session: ViewSession) -> None:
        """``frame`` is on its way to the renderer, or can never be drawn (no EGL: no retry)."""
        if frame.still:
            self.shown, self.still_due = session.snapshot(), None

    def busy(self, retry_after: float | None, now: float) -> float:
        """The renderer refused ``frame`` for now: the seconds until the retry."""
        retry = min(MAX_RETRY_S, float(retry_after or MAX_RETRY_S))
        self.still_due = now + retry
        return retry

    def drawn(self, frame: Frame, now: float) -> None:
        """``frame`` has been drawn (or refused): after a moving one, the still is due soon."""
        if frame.still is False:
            self.still_due = now + STILL_DELAY_S

    def learn(self, frame: Frame, timings: dict) -> None:
        """Fold a frame's measured times into the budget. The wait for the GL thread counts as
        the frame's cost: when viewers share it, each one's frames shrink until all of them fit
        (a lone viewer waits ~0)."""
        draw = timings.get("draw_ms")
        self.budget.learn(frame.width, frame.height, frame.msaa,
                          None if draw is None else draw + timings.get("queue_ms", 0.0),
                          None if frame.still else timings.get("encode_ms"))
