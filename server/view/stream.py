"""The live view's connection loop: input in, frames out, one frame in flight.

Two tasks per connection share one ``ViewSession``:

- the *receiver* reads client messages, checks their size, parses
  them (``protocol.parse``) and appends them to ``pending``; it never waits
  for a frame, so input is never held up behind rendering;
- the *worker* takes everything pending as one batch, applies it to the
  session, renders one frame of the result and sends it; input that arrives
  meanwhile is the next batch. So at most one frame per client is ever being
  made or sent, and a frame always shows the newest state: a mouse moving
  faster than frames can be made merges its events instead of queueing them.

While the pointer moves (the last change of a batch was a drag) the frame is
a quick JPEG without MSAA; once it stops -- an ``up`` message, a key, or no
input for ``STILL_DELAY_S`` -- a lossless, anti-aliased PNG of the same state
follows. Only the worker sends, so a frame's two messages (its state text and
its image bytes) are never split by another message.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time

from quat_core import scene

from ..render.service import RenderBusy, RenderUnavailable
from . import protocol
from .protocol import ProtocolError
from .session import Step, ViewSession

log = logging.getLogger("quatlab.view")

#: No input for this long after a moving frame: draw the still.
STILL_DELAY_S = 0.035
#: Until the client has sent its viewport, nothing is drawn (a frame at the wrong
#: size, or of the default scene a moment before the client's own state, would
#: only flash by); after this long without one, the default 640x480 is drawn.
FIRST_STILL_DELAY_S = 0.1
#: JPEG quality of the frames drawn while the pointer moves.
JPEG_QUALITY = 85
#: Most messages waiting for the worker before the client is cut off (a stuck or
#: flooding client; the rate limit keeps a well-behaved one far below it).
MAX_PENDING = 4096
#: Longest wait before retrying a still the renderer was too busy for.
MAX_RETRY_S = 1.0


class Disconnected(Exception):
    """The client went away while we were sending."""


class ViewStream:
    """One WebSocket connection of the live view (``run()`` until it ends)."""

    def __init__(self, websocket, settings, renderer, client_key):
        self.ws = websocket
        self.settings = settings
        self.renderer = renderer
        self.client_key = client_key  # the renderer shares its time fairly between these
        self.session = ViewSession(settings.max_image_side)
        self.pending: list = []
        self.wake = asyncio.Event()
        self.still_due: float | None = None
        self.shown = None  # the snapshot of the last still sent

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
            try:
                await worker
            except BaseException:  # cancelled, or already logged
                pass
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
        }

    # ------------------------------------------------------------- receiver

    async def _receive(self):
        """Read messages until the client leaves (None) or must be closed ((code, reason))."""
        limit = self.settings.ws_max_message_bytes
        while True:
            msg = await self.ws.receive()
            if msg["type"] == "websocket.disconnect":
                return None
            text, data = msg.get("text"), msg.get("bytes")
            # len(text) <= its UTF-8 size <= 4 len(text): encode only when it matters.
            size = len(data or b"") if text is None else len(text) if len(text) * 4 <= limit else len(text.encode())
            if size > limit:
                return (protocol.CLOSE_TOO_BIG, f"message of {size} bytes; the limit is {limit}")
            if len(self.pending) >= MAX_PENDING:
                return (protocol.CLOSE_POLICY, "too many messages waiting; slow down")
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
                step = self.session.apply(batch)
                for error in step.errors:
                    await self._send_json({"type": "error", "error": error.to_json(), "input": step.input})
                if not self.session.viewport_known and loop.time() < first_frame_at:
                    continue  # the viewport is surely on its way
                if step.moving:
                    await self._send_state(step, "jpeg")
                    self.still_due = loop.time() + STILL_DELAY_S
                elif self.session.snapshot() != self.shown:
                    if batch or loop.time() >= (self.still_due or 0):
                        await self._send_state(step, "png")
                elif step.message is not None:
                    await self._send_state(step, None)  # e.g. a refused move: words, no new picture
        except (Disconnected, asyncio.CancelledError):
            raise
        except Exception:
            log.exception("live view: unexpected error; closing the connection with 1011")
            raise

    async def _send_state(self, step: Step, fmt: str | None) -> None:
        """Send the state message, then (if ``fmt``) the frame's image bytes."""
        session, loop = self.session, asyncio.get_running_loop()
        state, snapshot = session.state, session.snapshot()
        width, height = session.render_size()
        reply = {
            "type": "state",
            "input": step.input,
            "state": scene.state_to_dict(state),
            "mode": scene.describe(state),
            "message": step.message,
            "frames": session.frames(),
            "image": None,
        }
        data = None
        if fmt is not None:
            still = fmt == "png"
            started = time.perf_counter()
            try:
                data = await self.renderer.render(state, width, height, fmt=fmt, quality=JPEG_QUALITY,
                                                  msaa=still, client=self.client_key,
                                                  models=session.models or None)
            except RenderUnavailable as e:
                install = f" (install: {e.install})" if e.install else ""
                reply["render_error"] = {"type": "render_unavailable", "msg": f"{e.reason}{install}"}
                if still:
                    self.shown, self.still_due = snapshot, None  # no point retrying
            except RenderBusy as e:
                retry = min(MAX_RETRY_S, float(e.retry_after or MAX_RETRY_S))
                reply["render_error"] = {"type": "render_busy", "msg": "the renderer is busy; retrying",
                                         "retry_after": retry}
                self.still_due = loop.time() + retry
            else:
                reply["image"] = {"format": fmt, "width": width, "height": height, "still": still,
                                  "bytes": len(data),
                                  "render_ms": round((time.perf_counter() - started) * 1000, 3)}
                if still:
                    self.shown, self.still_due = snapshot, None
        await self._send_json(reply)
        if data is not None:
            try:
                await self.ws.send_bytes(data)
            except Exception as e:
                raise Disconnected() from e

    async def _send_json(self, obj) -> None:
        text = json.dumps(obj, separators=(",", ":"), allow_nan=False)  # a failure here is a bug
        try:
            await self.ws.send_text(text)
        except Exception as e:
            raise Disconnected() from e
