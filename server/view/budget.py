"""The live view's budgets: how big a moving frame may be, and how much a client may ask.

``FrameBudget`` -- while the pointer moves, each frame must be made within
``settings.view_frame_budget_ms`` of draw and encode time, so that the view
holds 60 fps (and a low latency) on whatever machine the server runs on. It
learns what a megapixel costs on this machine from every frame it sees
(draw time on the GL thread, JPEG time in the encoder; stills teach it the
price of MSAA) and picks, for the next moving frame, the best rung of
:data:`LEVELS` that fits: full size with MSAA when the machine is fast,
then smaller frames without, never below the readable floor
(:func:`floor_scale`: half the view's side; up to 0.85 of it for a smaller view). The page
scales the frame up to fill the view; the still after the pointer stops is
always full size, lossless and anti-aliased. Nothing is fixed at start-up:
the estimates follow the load (other viewers, other programs) frame by frame.

``PixelBucket`` -- the stills of one connection share a pixel rate, so a
client with a 2048x2048 view pressing keys 30 times a second gets a few
stills a second, not thirty (moving frames are bounded by the frame budget).

``MessageBudget`` -- all live views of a process together are read at most
``settings.view_max_messages_per_s`` messages a second. A connection within
its fair share never waits; one above it waits for the shared budget (it is
then simply read more slowly: TCP pushes back on the sender), so a flood from
a few clients slows those clients, never the bystanders.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass

from ..render.drawlist import MIN_SIDE

# Every figure behind these choices is in docs/rendering.md, "Moving frames: size, MSAA and
# JPEG by measurement" (made by `bench/render.py --jpeg`).

#: The rungs of a moving frame, best first: (linear scale of the view, 4x MSAA). MSAA is what
#: separates a moving frame from its still, and costs a few times a plain frame, so it is the
#: first thing given up. Full size without MSAA is no rung: 0.85 of it, scaled up by the
#: browser, is cheaper, smaller and as close to the still.
LEVELS = ((1.0, True), (0.85, False), (0.75, False), (0.65, False), (0.5, False))
#: The readable floor: a moving frame keeps at least half the view's side (as ParaView's
#: default image reduction factor of 2 while interacting),
MIN_SCALE = LEVELS[-1][0]
#: and a small view -- up to a lesson's 640x480 embed -- at least 0.85: it is cheap already,
#: and shrinking it further costs more sharpness than it saves time. A lecture window's view
#: is larger and gains most from the half side. Between the two sizes the floor falls in a
#: straight line, so that a view a little smaller than a lecture window's (a 1366x768
#: laptop's projector view) does not get frames twice as large.
SMALL_VIEW_PIXELS = 640 * 480
SMALL_VIEW_SCALE = 0.85
LARGE_VIEW_PIXELS = 0.6e6
#: Weight of the newest measurement in the running estimates (about the last 8 frames).
LEARN = 0.25
#: First guesses, in ms per megapixel (llvmpipe on two cores); replaced within a few frames.
GUESS_DRAW_MS_PER_MPX = {False: 6.0, True: 15.0}
GUESS_JPEG_MS_PER_MPX = 4.0


@dataclass(frozen=True)
class Level:
    """What the next moving frame will be: its size in device pixels and its anti-aliasing."""

    width: int
    height: int
    scale: float
    msaa: bool


class FrameBudget:
    """Chooses each moving frame's size and MSAA from measured costs (one per connection)."""

    def __init__(self, budget_ms: float):
        self.budget_ms = float(budget_ms)
        self.draw_ms_per_mpx = dict(GUESS_DRAW_MS_PER_MPX)
        self.jpeg_ms_per_mpx = GUESS_JPEG_MS_PER_MPX

    def predict_ms(self, mpx: float, msaa: bool) -> float:
        """Draw + JPEG time this many megapixels should take now."""
        return mpx * (self.draw_ms_per_mpx[msaa] + self.jpeg_ms_per_mpx)

    def choose(self, width: int, height: int) -> Level:
        """The best level for a view of ``width x height`` device pixels that fits the budget
        (the floor, :func:`floor_scale`, if none does)."""
        mpx = width * height / 1e6
        floor = floor_scale(width, height)
        rungs = [rung for rung in LEVELS if rung[0] > floor] + [(floor, False)]
        for scale, msaa in rungs:
            if self.predict_ms(mpx * scale * scale, msaa) <= self.budget_ms:
                break
        return Level(max(MIN_SIDE, round(width * scale)), max(MIN_SIDE, round(height * scale)), scale, msaa)

    def learn(self, width: int, height: int, msaa: bool, draw_ms: float | None,
              jpeg_ms: float | None = None) -> None:
        """Fold one frame's measured times in (``jpeg_ms`` None for a PNG still)."""
        mpx = max(width * height / 1e6, 1e-3)
        if draw_ms is not None:
            d = self.draw_ms_per_mpx
            d[msaa] += LEARN * (draw_ms / mpx - d[msaa])
        if jpeg_ms is not None:
            self.jpeg_ms_per_mpx += LEARN * (jpeg_ms / mpx - self.jpeg_ms_per_mpx)


def floor_scale(width: int, height: int) -> float:
    """The smallest scale a moving frame of this view may have: :data:`SMALL_VIEW_SCALE` up
    to :data:`SMALL_VIEW_PIXELS`, :data:`MIN_SCALE` from :data:`LARGE_VIEW_PIXELS`, and in
    between on the straight line from one to the other, to two decimals (the last rung
    when no rung of :data:`LEVELS` above it fits)."""
    t = (width * height - SMALL_VIEW_PIXELS) / (LARGE_VIEW_PIXELS - SMALL_VIEW_PIXELS)
    return round(SMALL_VIEW_SCALE + min(1.0, max(0.0, t)) * (MIN_SCALE - SMALL_VIEW_SCALE), 2)


class PixelBucket:
    """A token bucket of pixels: ``rate`` a second, up to ``burst`` saved up."""

    def __init__(self, rate: float, burst: float):
        self.rate, self.burst = float(rate), float(burst)
        self.tokens = self.burst
        self.last = time.monotonic()

    def wait_s(self, pixels: float) -> float:
        """Seconds until ``pixels`` may be spent (0: now, and they are taken)."""
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate)
        self.last = now
        need = min(pixels, self.burst)  # a still larger than the burst waits for a full bucket
        if self.tokens >= need:
            self.tokens -= need
            return 0.0
        return (need - self.tokens) / self.rate


class MessageBudget:
    """Messages per second for all live views of a process, shared fairly (one per app)."""

    def __init__(self, rate: float):
        self.rate = float(rate)
        self.bucket = PixelBucket(rate, rate)  # a bucket of messages, one second's worth
        self.connections = 0

    def join(self) -> "_Share":
        self.connections += 1
        return _Share(self)


class _Share:
    """One connection's use of the :class:`MessageBudget`."""

    def __init__(self, budget: MessageBudget):
        self.budget = budget
        self.window = time.monotonic()
        self.count = 0  # messages read in the current one-second window

    async def admit(self) -> None:
        """Return when this connection may have its next message read."""
        b = self.budget
        now = time.monotonic()
        if now - self.window >= 1.0:
            self.window, self.count = now, 0
        self.count += 1
        while b.bucket.wait_s(1) > 0:
            if self.count <= b.rate / max(1, b.connections):
                return  # within its fair share: read at once, whatever the others do
            await asyncio.sleep(max(0.001, 1 / b.rate))

    def leave(self) -> None:
        self.budget.connections -= 1
