"""The live view's connection loop: input in, frames out, frames pipelined.

Two tasks per connection share one ``ViewSession``:

- the *receiver* reads client messages, checks their size, parses
  them (``protocol.parse``) and appends them to ``pending``; it never waits
  for a frame, so input is never held up behind rendering (it waits only
  when the process's message budget says this client is above its share);
- the *worker* takes everything pending as one batch, applies it to the
  session and submits one frame of the result to the renderer. As soon as the
  GL thread has drawn it, the worker goes on to the next batch while a small
  task encodes and sends that frame: frame N+1 is drawn while frame N is
  encoded and sent. At most two frames per client are ever in the making
  (one drawing, one encoding or sending), each shows the newest state when it
  was submitted, and the sends keep their order: a mouse moving faster than
  frames can be made merges its events instead of queueing them.

While the pointer moves (the last change of a batch was a drag) the frame is
a JPEG whose size and anti-aliasing the frame budget picks (``budget.py``);
once it stops -- an ``up`` message, a key, or no input for ``STILL_DELAY_S``
-- a full-size, lossless, anti-aliased PNG of the same state follows. Each
frame's two messages (its state text and its image bytes) are sent together
by one task, after the previous frame's, so they are never split.
"""

from __future__ import annotations

import asyncio
import logging
import time

from quat_core import scene

from ..render import drawlist
from ..render.service import RenderBusy, RenderUnavailable
from . import protocol
from .broker import Post
from .budget import FrameBudget, PixelBucket
from .protocol import ProtocolError
from .rooms import Presenting, post_text
from .session import Step, ViewSession

log = logging.getLogger("quatlab.view")

#: No input for this long after a moving frame: draw the still.
STILL_DELAY_S = 0.035
#: Until the client has sent its viewport, nothing is drawn (a frame at the wrong
#: size, or of the default scene a moment before the client's own state, would
#: only flash by); after this long without one, the default 640x480 is drawn.
FIRST_STILL_DELAY_S = 0.1
#: JPEG quality of the frames drawn while the pointer moves: measured on this scene
#: (docs/rendering.md), 60 gives a third fewer bytes than 85 for ~0.3 dB of PSNR
#: against the still; 4:2:0 chroma (encode.JPEG_SUBSAMPLING) is the smallest and
#: fastest for the same PSNR.
JPEG_QUALITY = 60
#: Pixels of stills a connection may have drawn per second, and saved up: a
#: 1312x986 projector view gets about six stills a second, a 2048x2048 one two.
STILL_PIXELS_PER_S = 8e6
STILL_PIXELS_BURST = 8e6
#: Most messages waiting for the worker before the client is cut off (a stuck or
#: flooding client; the rate limit keeps a well-behaved one far below it).
MAX_PENDING = 4096
#: Longest wait before retrying a still the renderer was too busy for.
MAX_RETRY_S = 1.0


#: What a connection lost without a close frame means (uvicorn reports 1005 or 1006):
#: the client answered no ping within the ping timeout (a page that stopped reading,
#: a laptop that closed its lid), or its network went away.
LOST = "the connection was lost without a close (no pong within the ping timeout, or the network went away)"


class Disconnected(Exception):
    """The client went away while we were sending."""


class ViewStream:
    """One WebSocket connection of the live view (``run()`` until it ends)."""

    def __init__(self, websocket, settings, renderer, client_key, messages, rooms=None):
        self.ws = websocket
        self.settings = settings
        self.renderer = renderer
        self.client_key = client_key  # the renderer shares its time fairly between these
        self.messages = messages  # this connection's share of the process's MessageBudget
        self.session = ViewSession(settings.max_image_side)
        self.budget = FrameBudget(settings.view_frame_budget_ms)
        self.stills = PixelBucket(STILL_PIXELS_PER_S, STILL_PIXELS_BURST)
        self.pending: list = []
        self.read_at = self.batch_read_at = 0.0  # perf_counter() when the newest pending message was read
        self.wake = asyncio.Event()
        self.still_due: float | None = None
        self.shown = None  # the snapshot of the last still sent (or being sent)
        self.sending: asyncio.Task | None = None  # the last frame's encode-and-send task
        self.presenting = Presenting(rooms, self)  # present: this view's frames go to a room too
        self.packed = protocol.packed_frames(websocket)  # each frame one binary message

    # ------------------------------------------------------------- main

    async def run(self) -> None:
        await self._send_json(self._hello())
        receiver = asyncio.current_task()
        worker = asyncio.create_task(self._work())
        ended = []  # set when the worker ends on its own (the client left, or a bug)

        def worker_done(task: asyncio.Task) -> None:
            if not task.cancelled():
                ended.append(task.exception())
                receiver.cancel()  # stop waiting for input: there is no one to answer

        worker.add_done_callback(worker_done)
        close = None
        try:
            close = await self._receive()
        except asyncio.CancelledError:
            if not ended:
                raise  # cancelled from outside: the server is shutting down
            if hasattr(receiver, "uncancel"):
                receiver.uncancel()
            error = ended[0]
            if error is not None and not isinstance(error, Disconnected):
                close = (protocol.CLOSE_INTERNAL, "internal error (logged by the server)")
        finally:
            worker.remove_done_callback(worker_done)
            worker.cancel()
            for task in (worker, self.sending):
                if task is None:
                    continue
                task.cancel()
                try:
                    await task
                except BaseException:  # cancelled, or already logged
                    pass
            await self.presenting.close()
        if close is not None:
            code, reason = close
            try:
                await self.ws.close(code=code, reason=reason)
            except Exception:  # already gone
                pass

    def _hello(self) -> dict:
        s = self.settings
        return {
            "type": "hello",
            "protocol": protocol.PROTOCOL_VERSION,
            "limits": {"max_message_bytes": s.ws_max_message_bytes,
                       "max_messages_per_s": s.ws_max_messages_per_s,
                       "max_side": s.max_image_side},
            "still_delay_ms": STILL_DELAY_S * 1000,
            "frame_budget_ms": s.view_frame_budget_ms,
            "frames": protocol.PACKED if self.packed else "split",
        }

    # ------------------------------------------------------------- receiver

    async def _receive(self):
        """Read messages until the client leaves (None) or must be closed ((code, reason))."""
        limit = self.settings.ws_max_message_bytes
        while True:
            msg = await self.ws.receive()
            if msg["type"] == "websocket.disconnect":
                if msg.get("code") in (1005, 1006):  # no close frame: see LOST
                    log.warning("live view %s: dropped: %s", self.client_key, LOST)
                return None
            await self.messages.admit()
            text, data = msg.get("text"), msg.get("bytes")
            # len(text) <= its UTF-8 size <= 4 len(text): encode only when it matters.
            size = len(data or b"") if text is None else len(text) if len(text) * 4 <= limit else len(text.encode())
            if size > limit:
                return (protocol.CLOSE_TOO_BIG, f"message of {size} bytes; the limit is {limit}")
            if len(self.pending) >= MAX_PENDING:
                return (protocol.CLOSE_BACKLOG, "too many messages waiting; slow down")
            if text is None:
                item = ProtocolError("bad_message", "send JSON text messages; binary messages are not accepted")
            else:
                try:
                    item = protocol.parse(text)
                except ProtocolError as e:
                    item = e
                except Exception:  # a parser bug must not end the connection
                    log.exception("live view: could not parse a message")
                    item = ProtocolError("bad_message", "the server could not read this message")
            self.pending.append(item)
            self.read_at = time.perf_counter()
            self.wake.set()

    # ------------------------------------------------------------- worker

    async def _work(self) -> None:
        loop = asyncio.get_running_loop()
        first_frame_at = self.still_due = loop.time() + FIRST_STILL_DELAY_S
        try:
            while True:
                if not self.pending:
                    timeout = None if self.still_due is None else max(0.0, self.still_due - loop.time())
                    try:
                        await asyncio.wait_for(self.wake.wait(), timeout)
                    except asyncio.TimeoutError:
                        pass
                self.wake.clear()
                batch, self.pending = self.pending, []
                self.batch_read_at = self.read_at if batch else time.perf_counter()
                batch = await self.presenting.take(batch)
                step = self.session.apply(batch)
                for error in step.errors:
                    await self._send_json({"type": "error", "error": error.to_json(), "input": step.input})
                if not self.session.viewport_known and loop.time() < first_frame_at:
                    continue  # the viewport is surely on its way
                if step.moving:
                    await self._frame(step, still=False)
                    self.still_due = loop.time() + STILL_DELAY_S
                elif self.session.snapshot() != self.shown:
                    if batch or loop.time() >= (self.still_due or 0):
                        await self._still(step)
                elif step.message is not None or step.asked:
                    await self._frame(step, None)  # e.g. a refused move: words, no new picture
        except (Disconnected, asyncio.CancelledError):
            raise
        except Exception:
            log.exception("live view: unexpected error; closing the connection with 1011")
            raise

    async def _still(self, step: Step) -> None:
        """The still of the current state, unless this connection's still rate says later."""
        width, height = self.session.render_size()
        wait = self.stills.wait_s(width * height)
        if wait > 0:
            self.still_due = asyncio.get_running_loop().time() + wait
            return
        await self._frame(step, still=True)

    def _reply(self, step: Step) -> dict:
        session = self.session
        return {
            "type": "state",
            "input": step.input,
            "state": scene.state_to_dict(session.state),
            "mode": scene.describe(session.state),
            "message": step.message,
            "frames": session.frames(),
            "image": None,
        }

    async def _frame(self, step: Step, still: bool | None) -> None:
        """Submit a frame of the current state (a still, a moving frame, or none for ``None``)
        and return once the GL thread has drawn it; a task encodes and sends it, in order."""
        reply = self._reply(step)
        job = None
        if still is not None:
            job = self._submit(reply, still)
        if job is not None:  # the previous frame is encoded and sent meanwhile
            try:
                await asyncio.wait_for(asyncio.shield(job.drawn), self.renderer.timeout_s)
            except asyncio.TimeoutError:
                pass  # a stuck GL thread: the job's result() says so, in _finish
        previous, self.sending = self.sending, None
        if previous is not None:
            await previous  # keeps the order; raises Disconnected if its send failed
        self.sending = asyncio.create_task(self._finish(reply, job, still, self.batch_read_at))

    def _submit(self, reply: dict, still: bool):
        """Queue the frame's render (``reply["render_error"]`` set if it cannot be queued)."""
        session, loop = self.session, asyncio.get_running_loop()
        width, height = session.render_size()
        if still:
            level = None
            msaa, fmt = True, "png"
        else:
            level = self.budget.choose(width, height)
            width, height, msaa, fmt = level.width, level.height, level.msaa, "jpeg"
        try:
            frame = drawlist.scene_frame(session.state, width, height, models=session.models or None)
            job = self.renderer.submit(frame, fmt=fmt, quality=JPEG_QUALITY, msaa=msaa, client=self.client_key)
        except RenderUnavailable as e:
            install = f" (install: {e.install})" if e.install else ""
            reply["render_error"] = {"type": "render_unavailable", "msg": f"{e.reason}{install}"}
            if still:
                self.shown, self.still_due = session.snapshot(), None  # no point retrying
            return None
        except RenderBusy as e:
            retry = min(MAX_RETRY_S, float(e.retry_after or MAX_RETRY_S))
            reply["render_error"] = {"type": "render_busy", "msg": "the renderer is busy; retrying",
                                     "retry_after": retry}
            self.still_due = loop.time() + retry
            return None
        reply["image"] = {"format": fmt, "width": width, "height": height, "still": still,
                          "scale": 1.0 if level is None else level.scale, "msaa": msaa}
        if still:
            self.shown, self.still_due = session.snapshot(), None
        return job

    async def _finish(self, reply: dict, job, still: bool | None, read_at: float) -> None:
        """Wait for the job's bytes, then send the reply and the image (``read_at``: when the
        newest input it shows was read)."""
        data = None
        if job is not None:
            try:
                data = await self.renderer.result(job)
            except RenderUnavailable as e:
                reply["image"] = None
                reply["render_error"] = {"type": "render_unavailable", "msg": e.reason}
            else:
                t = job.timings()
                image = reply["image"]
                image.update(bytes=len(data), render_ms=round(sum(t.values()), 3), **t,
                             server_ms=round((time.perf_counter() - read_at) * 1000, 3))
                # The wait for the GL thread counts as this frame's cost: when viewers share
                # it, each one's frames shrink until all of them fit (a lone viewer waits ~0).
                draw = t.get("draw_ms")
                self.budget.learn(image["width"], image["height"], image["msaa"],
                                  None if draw is None else draw + t.get("queue_ms", 0.0),
                                  None if still else t.get("encode_ms"))
        if data is None:
            post = Post("note", post_text(reply))
        else:
            post = Post("frame", post_text(reply), data, still=bool(reply["image"]["still"]))
        self.presenting.publish(post)  # the same message to the room, if presenting
        try:
            await post.send(self.ws, self.packed)
        except Exception as e:
            raise self._dropped(e) from e

    def _dropped(self, error: Exception) -> "Disconnected":
        """A send failed: the client left, or (an OSError from the guard) it stopped reading."""
        if isinstance(error, OSError):
            log.warning("live view %s: dropped: %s", self.client_key, error)
        return Disconnected()

    async def _send_json(self, obj) -> None:
        text = post_text(obj)  # a failure here is a bug: replies hold finite numbers only
        try:
            await self.ws.send_text(text)
        except Exception as e:
            raise self._dropped(e) from e
