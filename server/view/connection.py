"""The only WebSocket code of the live view: a size-checked receive, one ordered send queue, close.

Every other module of ``server/view/`` speaks to a client through the
:class:`Outbox` protocol, so none of them knows a socket: ``stream.py`` (a
viewer), ``rooms.py`` (presenting) and ``follow.py`` (a follower) queue
messages, and :class:`Connection` sends them one at a time, in the order
they were queued. That order is what keeps a frame's state message and its
image together: nothing queued after a frame can land between the two.

A queued message may still be in the making (an awaitable: a frame being
encoded); the queue waits for it in its turn, so the next frame can be
drawn meanwhile. ``flush()`` is the back pressure: it returns once
everything queued so far is sent, so a sender that flushes before queueing
more never has more than one frame waiting for the client.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from typing import Awaitable, Callable, Protocol, Union

from ..logs import Throttled
from . import protocol
from .broker import Post
from .protocol import Close, Message, ProtocolError

log = logging.getLogger("quatlab.view")
#: Dropped connections are logged once a second at most: a hall whose Wi-Fi blips drops 200 at once.
_dropped = Throttled(log)

#: What a connection lost without a close frame means (uvicorn reports 1005 or 1006):
#: the client answered no ping within the ping timeout (a page that stopped reading,
#: a laptop that closed its lid), or its network went away.
LOST = "the connection was lost without a close (no pong within the ping timeout, or the network went away)"

#: One message to a client: JSON text, a post (text, and its image for a frame), or one still
#: in the making (it may come to None: nothing to send).
Outgoing = Union[str, Post, Awaitable[Union[str, Post, None]]]


class Disconnected(Exception):
    """The client went away while we were sending."""


class Outbox(Protocol):
    """Where a module puts its messages to one client; they are sent in the order put."""

    def put(self, message: Outgoing) -> None:
        """Queue ``message``; never waits."""

    async def flush(self) -> None:
        """Return once everything queued so far is sent; :class:`Disconnected` if the client
        is gone (or the exception of a message that failed in the making)."""

    async def send(self, message: Outgoing) -> None:
        """``put(message)``, then ``flush()``."""


class Connection:
    """One accepted WebSocket of the live view (a viewer's or a follower's).

    ``admit``: awaited before each message is read further (the process's message
    budget, ``budget.MessageBudget``); ``client``: a name for the log."""

    def __init__(self, websocket, max_message_bytes: int,
                 admit: Callable[[], Awaitable[None]] | None = None, client: str = "?"):
        self.ws = websocket
        self.limit = max_message_bytes
        self.admit = admit
        self.client = client
        self.packed = protocol.packed_frames(websocket)  # frames as one binary message each
        self._queue: deque = deque()
        self._more = asyncio.Event()
        self._idle = asyncio.Event()
        self._idle.set()
        self._sender: asyncio.Task | None = None
        self._failure: BaseException | None = None

    # ------------------------------------------------------------- receive

    async def receive(self) -> Message | ProtocolError | None:
        """The client's next message, checked: a ``Message``; a ``ProtocolError`` to answer
        (the connection stays open); None when the client left. Raises :class:`protocol.Close`
        for a message larger than the limit."""
        msg = await self.ws.receive()
        if msg["type"] == "websocket.disconnect":
            if msg.get("code") in (1005, 1006):  # no close frame: see LOST
                _dropped(f"live view {self.client}: dropped: {LOST}")
            return None
        if self.admit is not None:
            await self.admit()
        text, data = msg.get("text"), msg.get("bytes")
        # len(text) <= its UTF-8 size <= 4 len(text): encode only when it matters.
        limit = self.limit
        size = len(data or b"") if text is None else len(text) if len(text) * 4 <= limit else len(text.encode())
        if size > limit:
            raise Close(protocol.CLOSE_TOO_BIG, f"message of {size} bytes; the limit is {limit}")
        if text is None:
            return ProtocolError("bad_message", "send JSON text messages; binary messages are not accepted")
        try:
            return protocol.parse(text)
        except ProtocolError as e:
            return e
        except Exception:  # a parser bug must not end the connection
            log.exception("live view: could not parse a message")
            return ProtocolError("bad_message", "the server could not read this message")

    # ------------------------------------------------------------- send

    def put(self, message: Outgoing) -> None:
        if self._failure is not None:
            _discard(message)  # the client is gone: flush() says so
            return
        self._queue.append(message)
        self._idle.clear()
        self._more.set()
        if self._sender is None:
            self._sender = asyncio.create_task(self._send_queued())

    async def flush(self) -> None:
        await self._idle.wait()
        if self._failure is not None:
            raise self._failure

    async def send(self, message: Outgoing) -> None:
        self.put(message)
        await self.flush()

    async def _send_queued(self) -> None:
        while True:
            while not self._queue:
                self._idle.set()
                self._more.clear()
                await self._more.wait()
            message = self._queue[0]
            try:
                if not isinstance(message, (str, Post)):
                    message = await message
            except Exception as e:  # a bug in the making of a frame: flush() raises it
                self._fail(e)
                return
            try:
                if message is not None:
                    await self._write(message)
            except Exception as e:
                self._fail(self._dropped(e))
                return
            self._queue.popleft()

    async def _write(self, message: str | Post) -> None:
        """Text as a text message; a post's text and then its image, or the two as one binary
        message where the client asked for packed frames (docs/view-protocol.md)."""
        if isinstance(message, str):
            await self.ws.send_text(message)
        elif message.image is not None and self.packed:
            await self.ws.send_bytes(message.packed())
        else:
            await self.ws.send_text(message.text)
            if message.image is not None:
                await self.ws.send_bytes(message.image)

    def _fail(self, error: BaseException) -> None:
        self._failure = error
        for message in self._queue:
            _discard(message)
        self._queue.clear()
        self._idle.set()

    def _dropped(self, error: Exception) -> Disconnected:
        """A send failed: the client left, or (an OSError from the guard) it stopped reading."""
        if isinstance(error, OSError):
            _dropped(f"live view {self.client}: dropped: {error}")
        return Disconnected()

    # ------------------------------------------------------------- end

    async def close(self, code: int, reason: str) -> None:
        """Close with ``code`` and ``reason`` (cut to what a close frame holds); quiet if gone."""
        try:
            await self.ws.close(code=code, reason=protocol.reason_text(reason))
        except Exception:  # already gone
            pass

    async def stop(self) -> None:
        """Stop sending: whatever is still queued is dropped (the connection is ending)."""
        sender, self._sender = self._sender, None
        if self._failure is None:
            self._fail(Disconnected())
        if sender is not None:
            sender.cancel()
            try:
                await sender
            except BaseException:  # cancelled, or already logged
                pass


def _discard(message) -> None:
    """A queued message that will not be sent: a frame still in the making is cancelled."""
    if isinstance(message, asyncio.Future):
        message.cancel()
    elif asyncio.iscoroutine(message):
        message.close()
