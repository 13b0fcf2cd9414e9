"""One viewer's connection: the connection, the session, the scheduler and the renderer, composed.

Two tasks share one ``ViewSession``:

- the *receiver* reads checked messages from the ``Connection`` and appends
  them to ``pending``; it never waits for a frame, so input is never held up
  behind rendering (it waits only when the process's message budget says
  this client is above its share);
- the *worker* takes everything pending as one batch, applies it to the
  session, asks the ``Scheduler`` what to send, and submits that frame to the
  renderer. As soon as the GL thread has drawn it, the worker goes on to the
  next batch while the connection's send queue waits for the frame's bytes
  and sends them: frame N+1 is drawn while frame N is encoded and sent. At
  most two frames are ever in the making (one drawing, one encoding or
  sending), each shows the newest state when it was submitted, and a mouse
  moving faster than frames can be made merges its events instead of
  queueing them.
"""

from __future__ import annotations

import asyncio
import logging
import time

from quat_core import scene

from ..errors import render_error
from ..render import drawlist
from ..render.service import RenderBusy, RenderUnavailable
from . import protocol
from .broker import Post
from .connection import Connection, Disconnected
from .protocol import Close, json_text
from .rooms import Presenting
from .scheduler import JPEG_QUALITY, Frame, Scheduler
from .session import Step, ViewSession
from .video import VideoFeed

log = logging.getLogger("quatlab.view")

#: Most messages waiting for the worker before the client is cut off (a stuck or
#: flooding client; the rate limit keeps a well-behaved one far below it).
MAX_PENDING = 4096


class ViewStream:
    """One WebSocket connection of the live view (``run()`` until it ends)."""

    def __init__(self, connection: Connection, settings, renderer, client_key, rooms=None, state=None,
                 codecs=None):
        self.conn = connection
        self.settings = settings
        self.renderer = renderer
        self.client_key = client_key  # the renderer shares its time fairly between these
        self.session = ViewSession(settings.max_image_side)
        if state is not None:
            self.session.state = state  # a follower's copy of the room's view, its own from now on
        self.pending: list = []
        # ?codecs= (video.parse_codecs): a viewer's own frames stay JPEG and PNG whatever it lists.
        self.codecs = codecs
        self.read_at = self.batch_read_at = 0.0  # perf_counter() when the newest pending message was read
        self.wake = asyncio.Event()
        self.presenting = Presenting(rooms, connection, self.wake.set)  # present: frames to a room too
        self.video = VideoFeed(renderer, self.presenting, client_key)  # and as video, while followers watch

    # ------------------------------------------------------------- main

    async def run(self) -> None:
        self.conn.put(json_text(protocol.hello(self.settings, self.conn.packed, codecs=self.codecs)))
        if isinstance(self.codecs, protocol.ProtocolError):  # a bad ?codecs=: said; JPEG and PNG as for v1
            self.conn.put(json_text(protocol.error_message(self.codecs, None)))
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
            try:
                await worker
            except BaseException:  # cancelled, or already logged
                pass
            await self.conn.stop()
            await self.video.close()
            await self.presenting.close()
        if close is not None:
            await self.conn.close(*close)

    async def _receive(self):
        """Read messages until the client leaves (None) or must be closed ((code, reason))."""
        while True:
            try:
                item = await self.conn.receive()
            except Close as c:
                return (c.code, c.reason)
            if item is None:
                return None
            if len(self.pending) >= MAX_PENDING:
                return (protocol.CLOSE_BACKLOG, "too many messages waiting; slow down")
            self.pending.append(item)
            self.read_at = time.perf_counter()
            self.wake.set()

    # ------------------------------------------------------------- worker

    async def _work(self) -> None:
        loop = asyncio.get_running_loop()
        plan = Scheduler(self.settings.view_frame_budget_ms, loop.time())
        try:
            while True:
                if not self.pending:
                    # asyncio.timeout, not wait_for: on Python 3.11 wait_for swallows a cancel
                    # that comes as the event is set, and the worker would outlive its connection.
                    try:
                        async with asyncio.timeout(plan.wait_s(loop.time())):
                            await self.wake.wait()
                    except TimeoutError:
                        pass
                self.wake.clear()
                batch, self.pending = self.pending, []
                self.batch_read_at = self.read_at if batch else time.perf_counter()
                batch = await self.presenting.answer_own(batch)
                step = self.session.apply(batch)
                if step.errors:
                    for error in step.errors:
                        self.conn.put(json_text(protocol.error_message(error, step.input)))
                    await self.conn.flush()
                frame = plan.next_frame(step, self.session, bool(batch), loop.time())
                if frame is not None:
                    await self._frame(plan, step, frame)
                    plan.drawn(frame, loop.time())
        except (Disconnected, asyncio.CancelledError):
            raise
        except Exception:
            log.exception("live view: unexpected error; closing the connection with 1011")
            raise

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

    async def _frame(self, plan: Scheduler, step: Step, frame: Frame) -> None:
        """Submit ``frame`` (none for a note) and return once the GL thread has drawn it and the
        previous frame is sent; the connection's queue sends this one when its bytes are ready."""
        reply = self._reply(step)
        job = None if frame.still is None else self._submit(plan, reply, frame)
        if job is not None and frame.still is False:  # the room's video frame of the same state
            self.video.moving_frame(self.session.state, self.session.models or None,
                                    *self.session.render_size(), {**reply, "image": None})
        if job is not None:  # the previous frame is encoded and sent meanwhile
            try:
                async with asyncio.timeout(self.renderer.timeout_s):  # not wait_for: see _work
                    await asyncio.shield(job.drawn)
            except TimeoutError:
                pass  # a stuck GL thread: the job's result() says so, in _post
        await self.conn.flush()  # raises Disconnected if the previous send failed
        self.conn.put(asyncio.ensure_future(self._post(plan, reply, job, frame, self.batch_read_at)))

    def _submit(self, plan: Scheduler, reply: dict, frame: Frame):
        """Queue the frame's render (``reply["render_error"]`` set if it cannot be queued)."""
        session = self.session
        try:
            drawn = drawlist.scene_frame(session.state, frame.width, frame.height, models=session.models or None)
            job = self.renderer.submit(drawn, fmt=frame.fmt, quality=JPEG_QUALITY, msaa=frame.msaa,
                                       client=self.client_key)
        except RenderUnavailable as e:
            reply["render_error"] = render_error(e)
            plan.queued(frame, session)  # no point retrying
            return None
        except RenderBusy as e:
            retry = plan.busy(e.retry_after, asyncio.get_running_loop().time())
            reply["render_error"] = render_error(e, retry)
            return None
        reply["image"] = {"format": frame.fmt, "width": frame.width, "height": frame.height,
                          "still": frame.still, "scale": frame.scale, "msaa": frame.msaa}
        plan.queued(frame, session)
        return job

    async def _post(self, plan: Scheduler, reply: dict, job, frame: Frame, read_at: float) -> Post:
        """The frame's post once its bytes are ready (``read_at``: when the newest input it shows
        was read), given to the room too if presenting."""
        data = None
        if job is not None:
            try:
                data = await self.renderer.result(job)
            except RenderUnavailable as e:
                reply["image"] = None
                reply["render_error"] = render_error(e)
            else:
                t = job.timings()
                reply["image"].update(bytes=len(data), render_ms=round(sum(t.values()), 3), **t,
                                      server_ms=round((time.perf_counter() - read_at) * 1000, 3))
                plan.learn(frame, t)
        if data is None:
            post = Post("note", json_text(reply))
        else:
            post = Post("frame", json_text(reply), data, still=bool(frame.still))
            if frame.still:
                self.video.still()
        self.presenting.publish(post)  # the same message to the room, if presenting
        return post
