"""Frames as video: one H.264 stream per room, the same bytes to every follower.

While the presenter drags, a follower that said it decodes H.264
(``/api/v1/view?follow=ROOM&codecs=h264,jpeg,png``) gets video frames instead
of JPEGs: inter-frame coding sends what changed, 10 to 20 times fewer bytes
than a JPEG of the same quality (bench/follow.py --part codecs, README). The
room's frames are encoded once, by the presenter's process
(``RoomVideo``), and travel to every follower -- in this process and,
through the broker, in the others -- as posts of kind ``video``.

Why H.264, measured (docs/presenting.md, "Frames as video"): libx264 is the
fastest of the four encoders in PyAV's wheels at the same PSNR (VP8's
realtime mode is 2x slower and 4 dB worse; VP9 and AV1 save bytes on a drag
but not on an orbit, at 1.5-2x the encode time), and it is the one codec every
follower can play on plain http: Chromium's, Firefox's and Safari's Media
Source Extensions (``video/mp4; codecs="avc1..."``, fragmented MP4 the page
writes itself), and WebCodecs where the page is a secure context.

What a follower may rely on:

- a video frame is a state message whose ``image`` is
  ``{"format": "h264", "width", "height", "key", "seq", "track", "still": false}``,
  then the access unit (Annex B, SPS and PPS before every keyframe);
- ``seq`` counts the frames of one ``track`` (a new track starts at a
  keyframe, e.g. after the presenter's window changed size), so a gap is
  visible: the follower's ``VideoInbox`` then waits for the next keyframe;
- a follower that joins, or falls behind (``VideoInbox.MAX_WAITING``), starts
  again at a keyframe: it asks the room for one (``RoomVideo.want_key``), which
  comes within ``KEY_INTERVAL_S``;
- the still after a drag is the lossless PNG, as for every view.

Encoding is CPU work: it runs in a small thread pool (libav releases the GIL
while it encodes), never on the event loop, one frame at a time per room.
"""

from __future__ import annotations

import asyncio
import fractions
import logging
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

from .protocol import ProtocolError

log = logging.getLogger("quatlab.view.video")

#: The encodings a page may list (``?codecs=``), and those every page gets without a list.
CODECS = ("h264", "jpeg", "png")
DEFAULT_CODECS = frozenset({"jpeg", "png"})
#: libx264's settings, chosen by measurement (bench/follow.py --part codecs, README):
#: ``veryfast`` with ``tune=zerolatency,psnr`` (no B-frames or lookahead: each frame
#: leaves the encoder at once; no psychovisual tuning: rendered pictures, PSNR is the
#: measure), two reference frames and subpixel refinement 4 (0.1-0.2 dB more on an orbit
#: for ~40% more encode time), CRF 32.5 with ``qcomp=0.75`` (x264's 0.6 starves the frames
#: where every pixel moves: an orbit was 31.7 dB; 0.75 gives them the bits a drag does not
#: need): a 1280x800 window's drag ~92 kB/s at ~33.4 dB, an orbit ~285 kB/s at ~32.0 dB.
#: ``superfast`` costs a third more bytes for the same PSNR.
X264_OPTIONS = {"preset": "veryfast", "tune": "zerolatency,psnr", "crf": "32.5",
                "x264-params": "subme=4:ref=2:qcomp=0.75", "forced-idr": "1"}
#: Largest picture encoded, in pixels: a bigger view is scaled down (its still is not).
MAX_PIXELS = 1600 * 1000
#: Shortest time between two keyframes the room makes for followers that ask (joining,
#: or behind): one slow phone cannot make the room send keyframes at 60 fps.
KEY_INTERVAL_S = 0.25
#: Encoder threads of a process, shared by its rooms.
THREADS = 2
#: Their niceness (above the server's): the presenter's frames first, the room's video after.
ENCODER_NICE = 10
#: A room draws and encodes video only while a follower that plays it has said so within
#: this many seconds (each says so on joining and every WATCH_EVERY_S): followers that take
#: JPEGs only cost no second draw (with two JPEG followers the presenter's frames waited
#: 7 ms for the GL thread, and its latency went from 8 to 31 ms at 896x734).
WATCH_S = 10.0
WATCH_EVERY_S = 3.0

_pool: ThreadPoolExecutor | None = None


def available() -> str | None:
    """None when this process can encode H.264; else why not (PyAV or libx264 missing)."""
    try:
        import av
    except ImportError:
        return "PyAV is not installed (pip install av)"
    if "libx264" not in av.codecs_available:
        return "this PyAV has no libx264 encoder"
    return None


def parse_codecs(value: str | None) -> frozenset:
    """The encodings of a ``?codecs=`` query: ``DEFAULT_CODECS`` when absent, else
    ``ProtocolError`` for a value that is not a comma-separated list of :data:`CODECS`
    that includes ``jpeg`` and ``png`` (the fallbacks: a view's own moving frames are JPEG,
    every still is a lossless PNG)."""
    if value is None:
        return DEFAULT_CODECS
    names = [name for name in value.split(",") if name]
    if len(value) > 64 or not names or any(name not in CODECS for name in names):
        raise ProtocolError("bad_codecs", f"codecs must be a comma-separated list among {', '.join(CODECS)}, "
                            f"e.g. codecs=h264,jpeg,png; got {value[:64]!r}; sending JPEG and PNG frames")
    if not {"jpeg", "png"} <= set(names):
        raise ProtocolError("bad_codecs", "codecs must include jpeg and png (a view's own moving frames are "
                            "JPEG, every still a lossless PNG); sending JPEG and PNG frames")
    return frozenset(names)


def video_size(width: int, height: int) -> tuple[int, int]:
    """The encoded size of a ``width`` x ``height`` view: even sides (4:2:0 chroma), at most MAX_PIXELS."""
    scale = min(1.0, (MAX_PIXELS / (width * height)) ** 0.5)
    return max(16, int(width * scale) // 2 * 2), max(16, int(height * scale) // 2 * 2)


class Encoder:
    """One H.264 stream of a fixed size: RGB frames in, access units out. Not thread-safe:
    one ``encode`` at a time (``RoomVideo`` awaits each)."""

    def __init__(self, width: int, height: int):
        import av

        self.width, self.height = width, height
        ctx = av.CodecContext.create("libx264", "w")
        ctx.width, ctx.height, ctx.pix_fmt = width, height, "yuv420p"
        # 60 fps as x264 sees it: its rate control spends bits per frame by the frame rate (with
        # a millisecond time base it took frames for 1000 fps and made an orbit 1 dB worse).
        ctx.time_base = fractions.Fraction(1, 60)
        ctx.framerate = 60
        ctx.gop_size = 1 << 30  # keyframes only when asked: a join, a fall behind, a new drag
        ctx.thread_count = 1  # one core per room at most; the pool bounds the process
        ctx.options = dict(X264_OPTIONS)
        self.ctx = ctx
        self.frames = 0
        self._picture_i = av.video.frame.PictureType.I
        self._VideoFrame = av.VideoFrame

    def encode(self, rgb: bytes, key: bool) -> tuple[bytes, bool]:
        """One frame (top-down RGB bytes of this encoder's size): (access unit, keyframe?)."""
        import numpy as np

        pixels = np.frombuffer(rgb, np.uint8).reshape(self.height, self.width, 3)
        frame = self._VideoFrame.from_ndarray(pixels, format="rgb24")
        frame.pts = self.frames
        if key or self.frames == 0:
            frame.pict_type = self._picture_i
        self.frames += 1
        packets = self.ctx.encode(frame)
        data = b"".join(bytes(p) for p in packets)
        return data, any(p.is_keyframe for p in packets)


def _lower_priority() -> None:
    """An encoder thread yields the cores to the presenter's own frames (Linux: nice is per thread)."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), ENCODER_NICE)
    except (AttributeError, OSError):  # not Linux, or not allowed: the same priority
        pass


def _executor() -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="quatlab-video", initializer=_lower_priority)
    return _pool


class RoomVideo:
    """A room's video stream, on the presenter's process: encodes one frame at a time,
    makes a keyframe when a follower wants one (at most every KEY_INTERVAL_S) and at the
    start of each movement, and a new track when the picture's size changes."""

    def __init__(self):
        self.encoder: Encoder | None = None
        self.track = 0
        self.seq = 0
        self.key_wanted = True
        self.asked = 0  # keyframe requests so far: one made during an encode is not its answer
        self.last_key_at = float("-inf")
        self.encode_ms = 0.0
        self.watched_until = float("-inf")  # time.monotonic() until which a follower plays the video

    def watched(self) -> None:
        """A follower plays the video (it joined, or says so every WATCH_EVERY_S)."""
        self.watched_until = time.monotonic() + WATCH_S

    def wanted(self) -> bool:
        return time.monotonic() < self.watched_until

    def want_key(self) -> None:
        """A follower joined or fell behind: the next frame after KEY_INTERVAL_S is a keyframe."""
        self.watched()
        self.key_wanted = True
        self.asked += 1

    def moved_again(self) -> None:
        """A new movement after a still, or a frame made but not sent: the next frame is a
        keyframe (a follower that joined at rest has only the still; one that missed a frame
        cannot decode the next)."""
        self.want_key()
        self.last_key_at = float("-inf")

    async def encode(self, rgb: bytes, width: int, height: int) -> dict:
        """Encode one frame off the event loop: ``{data, key, seq, track, width, height, encode_ms}``."""
        if self.encoder is None or (self.encoder.width, self.encoder.height) != (width, height):
            self.encoder = await asyncio.get_running_loop().run_in_executor(_executor(), Encoder, width, height)
            self.track += 1
            self.seq = 0
            self.key_wanted, self.last_key_at = True, float("-inf")
        now = time.monotonic()
        key = self.key_wanted and now - self.last_key_at >= KEY_INTERVAL_S
        asked = self.asked
        t0 = time.perf_counter()
        data, is_key = await asyncio.get_running_loop().run_in_executor(_executor(), self.encoder.encode, rgb, key)
        self.encode_ms = (time.perf_counter() - t0) * 1000
        if is_key:
            self.last_key_at = now
            if self.asked == asked:
                self.key_wanted = False
        self.seq += 1
        return {"data": data, "key": is_key, "seq": self.seq, "track": self.track,
                "width": width, "height": height, "encode_ms": round(self.encode_ms, 3)}


class VideoInbox:
    """The video frames waiting for one follower, in order: a chain from a keyframe.

    Video frames cannot be dropped one by one as JPEGs can (each refers to the one
    before), so newest wins by chains: a keyframe replaces everything waiting; a
    frame that does not follow the last one (a gap in ``seq``, a new track) or
    one more than MAX_WAITING behind drops the chain, and the follower waits
    for the next keyframe (``needs_key``: the room is asked for one). So a
    follower on a slow link gets fewer frames, never a backlog, never a broken one.
    """

    #: Frames waiting at most (about 100 ms at 60 fps) before the follower counts as behind.
    MAX_WAITING = 6

    def __init__(self):
        self.waiting: list = []
        self.needs_key = True  # a new follower starts at a keyframe
        self.last: tuple[int, int] | None = None  # (track, seq) of the newest frame accepted

    def offer(self, post, track: int, seq: int, key: bool) -> bool:
        """Take ``post`` (a video frame); False when the follower now needs a keyframe."""
        if key:
            self.waiting = [post]
            self.needs_key, self.last = False, (track, seq)
            return True
        follows = self.last is not None and self.last == (track, seq - 1)
        if self.needs_key or not follows or len(self.waiting) >= self.MAX_WAITING:
            self.waiting.clear()
            self.needs_key, self.last = True, None
            return False
        self.waiting.append(post)
        self.last = (track, seq)
        return True

    def clear(self) -> None:
        """A still came: the frames waiting show older states. The next movement starts
        with a keyframe (``RoomVideo.moved_again``): wait for it."""
        self.waiting.clear()
        self.needs_key, self.last = True, None

    def take(self) -> list:
        out, self.waiting = self.waiting, []
        return out


class VideoFeed:
    """A presenting viewer's side of its room's video (``stream.py`` calls it).

    For each moving frame of the presenter, while a follower plays the video, the room's
    picture is drawn once more (full size, anti-aliased, raw RGB) and encoded
    by the room's ``RoomVideo``; the video post goes to the room after the
    presenter's own JPEG of the same frame. At most ``IN_FLIGHT`` video frames
    in the making (one drawing while the one before is encoded; encoded in
    order): when they are behind, frames are skipped (fewer frames, no
    backlog). A video frame finished after the still that followed it is not
    sent: the still is newer.
    """

    IN_FLIGHT = 2

    def __init__(self, renderer, presenting, client_key: str):
        self.renderer = renderer
        self.presenting = presenting
        self.client = f"{client_key}-video"  # the renderer's fair share counts it apart
        self.tasks: list[asyncio.Task] = []  # video frames in the making, oldest first
        self.stills = 0  # stills sent so far
        self.moving = False

    def wanted(self) -> bool:
        p = self.presenting
        return AVAILABLE is None and p.room is not None and p.video.wanted()

    def moving_frame(self, state, models, width: int, height: int, reply: dict) -> None:
        """The room's picture of a moving frame of ``state`` (the presenter's render size)."""
        from ..render import drawlist
        from ..render.service import RenderBusy, RenderUnavailable

        if not self.wanted():
            return
        if not self.moving:
            self.presenting.video.moved_again()
            self.moving = True
        self.tasks = [t for t in self.tasks if not t.done()]
        if len(self.tasks) >= self.IN_FLIGHT:
            return
        w, h = video_size(width, height)
        try:
            job = self.renderer.submit(drawlist.scene_frame(state, w, h, models=models), fmt="rgb",
                                       msaa=True, client=self.client)
        except (RenderBusy, RenderUnavailable, ValueError):
            return  # the GL thread is busy or gone: the followers have the JPEG path meanwhile
        before = self.tasks[-1] if self.tasks else None
        self.tasks.append(asyncio.ensure_future(self._publish(job, reply, w, h, self.stills, before)))

    def still(self) -> None:
        """The still is being sent: video frames still in the making are older."""
        self.stills += 1
        self.moving = False

    async def _publish(self, job, reply: dict, width: int, height: int, stills: int, before) -> None:
        from .broker import Post
        from .protocol import json_text

        video = self.presenting.video
        try:
            rgb = await self.renderer.result(job)
            if before is not None:
                await asyncio.wait([before])  # the frame before is encoded (and sent) first
            out = await video.encode(rgb, width, height)
        except Exception:  # a render or encoder failure costs video frames, never the view
            log.exception("video: a frame could not be made")
            return
        room = self.presenting.room
        if stills != self.stills or room is None:
            video.moved_again()  # made, not sent: the next frame must not refer to it
            return
        image = {"format": "h264", "width": width, "height": height, "still": False, "msaa": True,
                 "key": out["key"], "seq": out["seq"], "track": out["track"], "bytes": len(out["data"]),
                 "encode_ms": out["encode_ms"]}
        text = json_text({**reply, "image": image})
        self.presenting.rooms.publish(room, Post("video", text, out["data"], video=(out["track"], out["seq"], out["key"])))

    async def close(self) -> None:
        for task in self.tasks:
            task.cancel()
        for task in self.tasks:
            try:
                await task
            except BaseException:
                pass


#: Why this process cannot encode video (None: it can), found once.
AVAILABLE = available()
