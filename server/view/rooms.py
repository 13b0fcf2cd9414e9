"""Presenting and following: rooms, their keys, and one fan-out of each frame.

One viewer *presents*: its connection gets a room (``ROOM``, unguessable) and
a secret key to resume it. Any number *follow* the room
(``/api/v1/view?follow=ROOM``, ``server/view/follow.py``) and receive the
presenter's state messages and frames. A frame is rendered and encoded once,
for the presenter's own connection; the room gets the same bytes
(``Presenting.publish``), and each follower gets them from its ``Mailbox``.

Newest wins, everywhere a post waits: a ``Mailbox`` holds at most the newest
frame, a newer note, the presenter's absence and one error. A follower on a
slow link takes what is newest when it is ready, so it gets fewer frames,
never a backlog, and nobody waits for it: offering a post is a dictionary
assignment, whatever the follower does. The presenter's posts leave this
process the same way (one ``Mailbox`` and one task per room), so a slow
broker never slows the presenter either.

What processes must agree on (keys, follower counts, the posts a new follower
sees first, the posts themselves) is the broker's (``server/view/broker.py``):
in memory by default, Redis with ``--broadcast``. The protocol is in
``docs/presenting.md``.
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import logging
import re
import secrets
from typing import Callable

from .broker import Broker, Mailbox, Post, remember
from .connection import Outbox
from .protocol import Message, ProtocolError, error_message, json_text
from .video import RoomVideo

log = logging.getLogger("quatlab.view.rooms")

#: Random bytes of a room id (96 bits, 16 URL-safe characters) and of a key (192 bits).
ROOM_BYTES, KEY_BYTES = 12, 24
ROOM_PATTERN = re.compile(r"[A-Za-z0-9_-]{16}")
KEY_PATTERN = re.compile(r"[A-Za-z0-9_-]{32}")
#: Rooms whose presenter is connected to this process, at most.
MAX_ROOMS = 64
#: Rooms one client address may present at once (the instructor, a TA, a laptop or two): 64
#: connections that each present from one machine filled the table, and the instructor
#: got rooms_full.
MAX_ROOMS_PER_ADDRESS = 4
#: Followers of one room, over all processes, at most.
MAX_FOLLOWERS = 2000


def new_room() -> str:
    return secrets.token_urlsafe(ROOM_BYTES)


def new_key() -> str:
    return secrets.token_urlsafe(KEY_BYTES)


def key_digest(key: str) -> str:
    """What the broker keeps of a key: its SHA-256 (a Redis dump does not give the key away)."""
    return hashlib.sha256(key.encode()).hexdigest()


def key_matches(digest: str, key: str) -> bool:
    """Constant-time comparison: the time taken says nothing about how much of the key was right."""
    return hmac.compare_digest(digest.encode(), key_digest(key).encode())


class Hub:
    """One room on this process: its followers' mailboxes, its presenter if here, and
    ``last``, what a follower joining here sees first (``broker.remember``)."""

    def __init__(self):
        self.mailboxes: set[Mailbox] = set()
        self.presenter: "Presenting | None" = None
        self.last: dict[str, Post] = {}
        self.ready = asyncio.Event()  # set once subscribed and ``last`` is seeded

    def deliver(self, post: Post) -> None:
        if post.kind == "count":
            if self.presenter is not None:
                self.presenter.count_changed()
            return
        if post.kind == "key":  # a follower (here or on another process) wants a keyframe
            if self.presenter is not None:
                self.presenter.video.want_key()
            return
        if post.kind == "watch":  # a follower (here or on another process) still plays the video
            if self.presenter is not None:
                self.presenter.video.watched()
            return
        remember(self.last, post)
        for mailbox in self.mailboxes:
            mailbox.offer(post)


class Rooms:
    """This process's part of the rooms (``app.state.rooms``), over one broker."""

    def __init__(self, broker: Broker):
        self.broker = broker
        self.hubs: dict[str, Hub] = {}

    async def start(self) -> None:
        await self.broker.start(self._from_broker)

    async def close(self) -> None:
        await self.broker.close()

    # ------------------------------------------------------------- hubs

    async def _hub(self, room: str) -> Hub:
        """This process's hub of ``room``: subscribed, and seeded with what the broker kept."""
        hub = self.hubs.get(room)
        if hub is None:
            hub = self.hubs[room] = Hub()
            try:
                await self.broker.subscribe(room)
                first = await self.broker.first_posts(room)
                # Posts delivered while we waited are newer than the broker's record.
                live, hub.last = hub.last, {}
                for post in [*first, *live.values()]:
                    remember(hub.last, post)
            finally:
                hub.ready.set()
        await hub.ready.wait()
        return hub

    def _drop_if_empty(self, room: str) -> None:
        hub = self.hubs.get(room)
        if hub is not None and not hub.mailboxes and hub.presenter is None:
            del self.hubs[room]
            self.broker.unsubscribe(room)

    def _from_broker(self, room: str, post: Post) -> None:
        hub = self.hubs.get(room)
        if hub is not None:
            hub.deliver(post)

    def publish(self, room: str, post: Post) -> None:
        """Give ``post`` to this process's followers now, and to the broker; never waits."""
        hub = self.hubs.get(room)
        if hub is not None:
            hub.deliver(post)
        self.broker.offer(room, post)

    # ------------------------------------------------------------- presenter

    async def open(self, presenter: "Presenting") -> tuple[str, str]:
        """A new room for ``presenter``: (room, key)."""
        presenters = [hub.presenter for hub in self.hubs.values() if hub.presenter is not None]
        if sum(1 for p in presenters if p.address == presenter.address) >= MAX_ROOMS_PER_ADDRESS:
            raise ProtocolError("rooms_full", f"this address already presents {MAX_ROOMS_PER_ADDRESS} rooms; "
                                              f"close one (or resume it with its key)")
        if len(presenters) >= MAX_ROOMS:
            raise ProtocolError("rooms_full", f"this server already has {MAX_ROOMS} presenters; try again later")
        room, key = new_room(), new_key()
        await self.broker.create(room, key_digest(key), owner=presenter.address)
        (await self._hub(room)).presenter = presenter
        return room, key

    async def resume(self, presenter: "Presenting", room: str, key: str) -> int:
        """``presenter`` takes ``room`` back with its key; the number of followers."""
        digest = await self.broker.digest(room) if ROOM_PATTERN.fullmatch(room) else None
        if digest is None:
            raise ProtocolError("unknown_room", f"there is no room {room!r} (any more); present again for a new one")
        if not key_matches(digest, key):
            raise ProtocolError("wrong_key", "that key does not open this room")
        hub = await self._hub(room)
        if hub.presenter is not None and hub.presenter is not presenter:
            hub.presenter.taken_over()  # the newest connection with the key presents
        hub.presenter = presenter
        await self.broker.set_present(room, True)
        return await self.broker.add_followers(room, 0)

    async def leave(self, presenter: "Presenting", room: str) -> None:
        """The presenter is gone: followers keep the last frame and hear ``presenter_left``."""
        hub = self.hubs.get(room)
        if hub is None or hub.presenter is not presenter:
            return
        hub.presenter = None
        self.publish(room, Post("left", json_text({"type": "presenter_left"})))
        self._drop_if_empty(room)
        await self.broker.set_present(room, False)

    # ------------------------------------------------------------- followers

    async def join(self, room: str, mailbox: Mailbox) -> None:
        """``mailbox`` follows ``room``: it gets what a newcomer needs, then every post."""
        if not ROOM_PATTERN.fullmatch(room) or await self.broker.digest(room) is None:
            raise ProtocolError("unknown_room", f"there is no room {room[:40]!r}: check the link, "
                                "or ask the presenter for a new one")
        hub = await self._hub(room)
        n = await self.broker.add_followers(room, 1)
        if n > MAX_FOLLOWERS:
            await self.broker.add_followers(room, -1)
            self._drop_if_empty(room)
            raise ProtocolError("room_full", f"this room already has {MAX_FOLLOWERS} followers")
        for post in hub.last.values():
            mailbox.offer(post)
        hub.mailboxes.add(mailbox)
        self.publish(room, Post("count", json_text({"followers": n})))
        if mailbox.video is not None:
            self.want_key(room)  # its video starts at a keyframe, within video.KEY_INTERVAL_S

    def want_key(self, room: str) -> None:
        """Ask the room's presenter, wherever it is, for a keyframe; never waits."""
        self.publish(room, Post("key", "{}"))

    def watching(self, room: str) -> None:
        """Tell the room's presenter, wherever it is, that a follower plays its video; never waits."""
        self.publish(room, Post("watch", "{}"))

    async def part(self, room: str, mailbox: Mailbox) -> None:
        hub = self.hubs.get(room)
        if hub is None or mailbox not in hub.mailboxes:
            return
        hub.mailboxes.discard(mailbox)
        self._drop_if_empty(room)
        n = await self.broker.add_followers(room, -1)
        self.publish(room, Post("count", json_text({"followers": n})))


class Presenting:
    """One viewer's side of presenting, over its ``Outbox`` and a callback that wakes its worker.

    - ``answer_own(batch)`` (in the worker, before the session applies a batch):
      answers ``present`` and ``detach`` messages, tells the presenter of a new
      follower count or of a lost room, and returns the rest of the batch;
    - ``publish(post)`` (for each state reply, before it is sent): the same
      post goes to the room, rendered and encoded once;
    - ``close()`` when the connection ends: followers hear ``presenter_left``.

    Replies go through the outbox, after whatever the stream queued before them,
    so they never split a frame's state message from its image.
    """

    def __init__(self, rooms: Rooms | None, outbox: Outbox, wake: Callable[[], None]):
        self.rooms = rooms
        self.outbox = outbox
        self.wake = wake  # called from the rooms' side: the worker then calls answer_own
        self.room: str | None = None
        self.key: str | None = None
        # The client's address: the rooms' quota per address (None for a test's bare outbox).
        client = getattr(getattr(outbox, "ws", None), "client", None)
        self.address = client[0] if client else None
        self.followers = 0
        self.last: Post | None = None  # the stream's last state reply, as a room's post
        self.video = RoomVideo()  # the room's video stream, made only while followers watch
        self.count_unheard = False  # the follower count changed since the presenter was told
        self.lost_unheard = False  # another connection took the room, and this one was not told yet

    # -- hooks

    async def answer_own(self, batch: list) -> list:
        """Answer presenting's messages (and what the rooms have to say); the rest of ``batch``."""
        if self.lost_unheard or self.count_unheard:
            await self._tell()
        kept = []
        for item in batch:
            if isinstance(item, Message) and item.type == "present":
                await self._present(item)
            elif isinstance(item, Message) and item.type == "detach":
                await self._error(item, ProtocolError("not_following", "detach is for a follower; this view is its own"))
            else:
                kept.append(item)
        return kept

    def publish(self, post: Post) -> None:
        """The stream's state reply, as the presenter gets it (encoded and packed once for
        the presenter and the room alike)."""
        self.last = post
        if self.room is not None:
            self.rooms.publish(self.room, self.last)

    async def close(self) -> None:
        if self.room is not None:
            room, self.room = self.room, None
            try:
                await self.rooms.leave(self, room)
            except Exception:  # the broker is down: the room expires on its own
                log.exception("rooms: could not leave room %s", room)

    # -- from the rooms

    def count_changed(self) -> None:
        self.count_unheard = True  # the count itself is read from the broker when the presenter is told
        self.wake()

    def taken_over(self) -> None:
        self.room, self.lost_unheard = None, True
        self.wake()

    # -- replies

    async def _present(self, m: Message) -> None:
        if self.rooms is None:
            return await self._error(m, ProtocolError("unavailable", "presenting is not available on this server"))
        try:
            if "room" in m.fields:
                if m["room"] != self.room:
                    followers = await self.rooms.resume(self, m["room"], m["key"])  # refused: nothing changes
                    await self.close()  # the room presented until now, if any
                    self.room, self.key, self.followers = m["room"], m["key"], followers
                    if followers:  # some may play video: make it until they say (or fail to) within WATCH_S
                        self.video.watched()
            elif self.room is None:
                self.room, self.key = await self.rooms.open(self)
                self.followers = 0
        except ProtocolError as e:
            return await self._error(m, e)
        except Exception:  # the broker failed (Redis down): an error message, never a 1011
            log.exception("rooms: present failed")
            return await self._error(m, ProtocolError("unavailable", "presenting is not available right now; try again"))
        self.lost_unheard = False
        await self._send_presenting()
        if self.last is not None:
            self.rooms.publish(self.room, self.last)  # followers see the view at once

    async def _tell(self) -> None:
        self.count_unheard = False
        if self.lost_unheard:
            self.lost_unheard = False
            await self._error(None, ProtocolError("taken_over", "another connection with this room's key presents it now"))
        elif self.room is not None:
            # Count posts from several processes may arrive out of order: ask the broker.
            try:
                self.followers = await self.rooms.broker.add_followers(self.room, 0)
            except Exception:
                log.exception("rooms: could not count the followers of %s", self.room)
            await self._send_presenting()

    async def _send_presenting(self) -> None:
        await self.outbox.send(json_text({"type": "presenting", "room": self.room, "key": self.key,
                                          "followers": self.followers}))

    async def _error(self, m: Message | None, e: ProtocolError) -> None:
        await self.outbox.send(json_text(error_message(e, m.id if m else None)))
