"""A follower's connection: ``/api/v1/view?follow=ROOM`` (docs/presenting.md).

The follower sees what the room's presenter sees: after the hello, the
room's newest posts (its last frame, a newer note, ``presenter_left`` if the
presenter is away), then every post as it comes. Two tasks share the
connection, as in ``stream.py``:

- the *sender* takes whatever is newest in the follower's ``Mailbox`` and
  sends it; while it waits on a slow link, newer posts replace older ones,
  so the follower gets fewer frames, never a backlog, and the presenter and
  the other followers never wait for it;
- the *receiver* reads the follower's messages: input is refused (an
  ``error`` of type ``following``, through the mailbox so it never lands
  between a frame's state message and its image), and ``detach`` ends the
  following: ``FollowStream.run`` returns the room's current state and the
  route carries on with an ordinary ``ViewStream`` from it (a new hello).
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
from collections import OrderedDict

from quat_core import scene
from quat_core.errors import QuatError

from . import protocol, video
from .broker import Mailbox, Post
from .connection import Connection
from .protocol import Close, ProtocolError, error_message, json_text
from .rooms import ROOM_PATTERN

log = logging.getLogger("quatlab.view.follow")


class FollowStream:
    """One follower's connection, until it leaves (``run()`` -> None) or detaches (-> the state)."""

    def __init__(self, connection: Connection, settings, rooms, room: str, codecs=video.DEFAULT_CODECS):
        self.conn = connection
        self.settings = settings
        self.rooms = rooms
        self.room = room
        self.codecs = codecs  # what the page decodes (?codecs=; a ProtocolError for a bad list)
        if isinstance(codecs, frozenset) and "h264" in codecs:  # the room's video, in chains
            self.mailbox = Mailbox(video=video.VideoInbox(), want_key=lambda: rooms.want_key(room))
        else:
            self.mailbox = Mailbox()

    async def run(self):
        try:
            return await self._follow()
        finally:
            await self.conn.stop()

    async def _follow(self):
        # The same hello as any view, plus the room.
        self.conn.put(json_text(protocol.hello(self.settings, self.conn.packed, following=self.room,
                                               codecs=self.codecs)))
        if isinstance(self.codecs, ProtocolError):  # a bad ?codecs=: said, then JPEG and PNG as for v1
            self.conn.put(json_text(error_message(self.codecs, None)))
        try:
            await self.rooms.join(self.room, self.mailbox)
        except Exception as e:
            if not isinstance(e, ProtocolError):  # the broker failed (Redis down): say so, not 1011
                log.exception("follow: could not join room %s", self.room)
                e = ProtocolError("unavailable", "rooms are not available right now; try again in a minute")
            try:
                await self.conn.send(json_text(error_message(e, None)))
            except Exception:  # the client is gone already
                return None
            code = protocol.CLOSE_UNKNOWN_ROOM if e.type == "unknown_room" else protocol.CLOSE_TRY_AGAIN
            await self.conn.close(code, e.msg)
            return None
        receiver = asyncio.create_task(self._receive())
        sender = asyncio.create_task(self._send_posts())
        # A follower that plays video says so now and then: the room draws video only then.
        watching = asyncio.create_task(self._watch()) if self.mailbox.video is not None else None
        try:
            await asyncio.wait({receiver, sender}, return_when=asyncio.FIRST_COMPLETED)
            if sender.done():  # the client went away
                return None
            outcome = receiver.result()
            if outcome != "detach":
                sender.cancel()
                if outcome is not None:
                    await self.conn.close(*outcome)
                return None
            # Detach: let the sender finish the post it is sending (a state message
            # is never left without its image), then hand over.
            self.mailbox.close()
            await sender
            return self._current_state()
        finally:
            for task in (receiver, sender, watching):
                if task is not None:
                    task.cancel()
            try:
                await self.rooms.part(self.room, self.mailbox)
            except Exception:  # the broker is down: its count expires with the room
                log.exception("follow: could not leave room %s", self.room)

    def _current_state(self):
        """The newest state the room sent this follower (the initial scene if none)."""
        post = self.mailbox.latest
        if post is not None:
            try:
                return scene.state_from_dict(json.loads(post.text)["state"])
            except (QuatError, KeyError, ValueError):  # a render error reply carries a state too
                log.warning("follow: the room's last post has no usable state")
        return scene.default_state()

    async def _watch(self) -> None:
        """Tell the room every ``video.WATCH_EVERY_S`` that this follower plays its video
        (joining asked for a keyframe, which says so too)."""
        while True:
            await asyncio.sleep(video.WATCH_EVERY_S)
            self.rooms.watching(self.room)

    # ------------------------------------------------------------- receiver

    async def _receive(self):
        """'detach', None (the client left) or (code, reason) to close with.

        Every other message is refused through the mailbox (newest refusal wins), so a
        follower sending a flood of input never builds a queue of refusals."""
        while True:
            try:
                item = await self.conn.receive()
            except Close as c:
                return (c.code, c.reason)
            if item is None:
                return None
            if isinstance(item, ProtocolError):
                error, ident = item, None
            elif item.type == "detach":
                return "detach"
            else:
                error, ident = ProtocolError("following", f"this view follows room {self.room}: its {item.type!r} "
                                             "changes nothing; take a copy (send {\"type\": \"detach\"}) to "
                                             "explore on your own"), item.id
            self.mailbox.offer(Post("error", json_text(error_message(error, ident))))

    # ------------------------------------------------------------- sender

    async def _send_posts(self) -> None:
        """Send whatever is newest in the mailbox, each batch once the last is sent; ends when the
        client is gone or the mailbox closes."""
        try:
            while (posts := await self.mailbox.next()) is not None:
                for post in posts:
                    self.conn.put(post)
                await self.conn.flush()
        except Exception:  # the client went away
            return



# ------------------------------------------------------------------ QR code

#: Follow links whose QR code is kept (one per room and host name: a few per lecture).
QR_CACHE_SIZE = 256
_qr_cache: OrderedDict[str, str] = OrderedDict()
#: One QR code is made at a time (pure Python, off the event loop; its cost: docs/presenting.md);
#: a request while one is being made gets 503 with Retry-After.
_qr_slot = threading.Semaphore(1)


class QrBusy(Exception):
    pass


def _make_qr(link: str) -> str:
    import io

    import segno  # a run-time dependency only this uses

    out = io.BytesIO()
    segno.make(link, error="m").save(out, kind="svg", scale=4, border=4, xmldecl=False,
                                     title=f"QuatLab: follow {link}")
    return out.getvalue().decode()


async def follow_qr_svg(rooms, room: str, link: str) -> str | None:
    """The QR code (SVG) of ``link``, the follow link of ``room``; None for a room that does not exist."""
    if not ROOM_PATTERN.fullmatch(room) or await rooms.broker.digest(room) is None:
        return None
    svg = _qr_cache.get(link)
    if svg is None:
        if not _qr_slot.acquire(blocking=False):
            raise QrBusy()
        try:
            svg = await asyncio.to_thread(_make_qr, link)
        finally:
            _qr_slot.release()
        _qr_cache[link] = svg
        while len(_qr_cache) > QR_CACHE_SIZE:
            _qr_cache.popitem(last=False)
    _qr_cache.move_to_end(link)
    return svg
