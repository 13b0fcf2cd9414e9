"""Where the rooms of presenting and following live: this process, or a Redis server.

A *broker* keeps what every process must agree on about a room -- its key's
digest, whether its presenter is connected, how many follow it, the posts a
new follower sees first -- and carries each post of a room to every process
that has followers of it. ``server/view/rooms.py`` does everything else
(the local fan-out, newest wins per follower) and talks only to this
interface, so the two implementations are interchangeable:

- ``MemoryBroker``: one process, nothing to install (the default): it only
  remembers what a follower joining later sees first.
- ``RedisBroker``: ``quatlab serve --broadcast redis://HOST:PORT/DB``. Room
  records are Redis keys with a time to live; posts travel by pub/sub on one
  channel per room, and each process subscribes only to the rooms its
  followers (or its presenter) watch. ``Rooms.publish`` hands a post to this
  process's own followers directly (no round trip); the broker publishes it
  for the others, which skip their own.

Why one subscription per process, not per follower: a frame crosses the
network once per process, however many of its followers watch; the fan-out
to followers is in memory.
"""

from __future__ import annotations

import asyncio
import json
import logging
import secrets
import struct
import time
from typing import Callable, Protocol
from urllib.parse import urlsplit

from .protocol import pack_frame
from .video import VideoInbox

log = logging.getLogger("quatlab.view.rooms")

#: Seconds a room stays resumable after its presenter left (then it is gone).
ROOM_IDLE_S = 3600.0
#: Seconds a room's record lives in Redis without being refreshed by its presenter.
ROOM_LIVE_S = 12 * 3600.0
#: Largest frame kept as a room's record in Redis (a larger still is sent live, not kept).
MAX_RECORD_BYTES = 1024 * 1024
#: Room records a MemoryBroker keeps at most (idle ones of the address with the most go first).
MAX_RECORDS = 1024
#: The kinds of post, in the one byte that starts a post on the wire (new kinds go last:
#: processes of two versions behind one Redis still agree on the old ones).
KINDS = ("frame", "note", "left", "count", "video", "key", "watch")
#: Kinds of post that stay in this process (a follower's own refusals): never encoded.
LOCAL_KINDS = ("error",)


class Broker(Protocol):
    """What ``server/view/rooms.py`` needs of a broker; ``MemoryBroker`` and ``RedisBroker``
    are the two implementations. Every method but ``offer`` and ``unsubscribe`` may wait
    for the broker; those two never do (a slow broker never slows a presenter)."""

    async def start(self, deliver: Callable[[str, Post], None]) -> None:
        """Connect; ``deliver(room, post)`` gets each post of a subscribed room from another process."""

    async def close(self) -> None: ...

    async def create(self, room: str, digest: str, owner: str | None = None) -> None:
        """A new room whose key has this SHA-256 ``digest``; its presenter (at the client
        address ``owner``) is connected."""

    async def digest(self, room: str) -> str | None:
        """The room's key digest; None for a room that does not exist (any more)."""

    async def set_present(self, room: str, present: bool) -> None:
        """The presenter came back (True) or left (False: the room lives ``ROOM_IDLE_S`` more)."""

    async def add_followers(self, room: str, delta: int) -> int:
        """Add ``delta`` to the room's follower count over all processes; the new count."""

    async def first_posts(self, room: str) -> list[Post]:
        """What a follower joining now sees first (``remember``)."""

    async def subscribe(self, room: str) -> None:
        """Receive the room's posts from other processes from now on."""

    def unsubscribe(self, room: str) -> None: ...

    def offer(self, room: str, post: Post) -> None:
        """Carry ``post`` to the other processes and keep what ``first_posts`` needs; never waits."""


def check_url(url: str) -> str:
    """``url`` if it names a broker this server can use ("" for in-memory), else ValueError."""
    if url and urlsplit(url).scheme not in ("redis", "rediss", "unix"):
        raise ValueError(f"broadcast must be empty (rooms in this process) or a Redis URL "
                         f"such as redis://127.0.0.1:6379/0, got {url!r}")
    return url


def make_broker(url: str) -> Broker:
    """The broker for ``settings.broadcast``: in memory when empty, else Redis."""
    check_url(url)
    return RedisBroker(url) if url else MemoryBroker()


class Post:
    """One message of a room, as data: ``kind``, JSON ``text``, and image bytes for a frame.

    ``frame``: a state message and its image; ``note``: a state message without
    one (a key's message, a refused move); ``left``: the presenter left;
    ``count``: the number of followers (for the presenter); ``video``: a frame of the
    room's video stream (``server/view/video.py``; ``video`` is its (track, seq, key));
    ``key``: a follower somewhere wants a keyframe (for the presenter). These are the
    :data:`KINDS` that travel between processes. ``error``
    (:data:`LOCAL_KINDS`) is a refusal waiting in one follower's ``Mailbox``,
    newest wins; it never leaves this process. Sending a post is
    ``server/view/connection.py``'s.
    """

    __slots__ = ("kind", "text", "image", "still", "video", "_packed")

    def __init__(self, kind: str, text: str, image: bytes | None = None, still: bool = False,
                 video: tuple[int, int, bool] | None = None):
        if kind not in KINDS and kind not in LOCAL_KINDS:
            raise ValueError(f"a post is one of {KINDS + LOCAL_KINDS}, not {kind!r}")
        self.kind, self.text, self.image = kind, text, image
        self.still = still  # a frame that is the still (kept in Redis for followers joining later)
        self.video = video  # a video frame's (track, seq, key): how its chain goes on
        self._packed = None

    def packed(self) -> bytes:
        """A frame as one binary message (``protocol.pack_frame``), made once for all the
        followers in this process that ask for packed frames, not once for each."""
        if self._packed is None:
            self._packed = pack_frame(self.text, self.image)
        return self._packed

    def encode(self, origin: bytes) -> bytes:
        """``origin`` (16 bytes), kind (1), len(text) (4), text, image: one Redis message."""
        if self.kind not in KINDS:
            raise ValueError(f"a {self.kind!r} post stays in this process")
        text = self.text.encode()
        return origin + bytes([KINDS.index(self.kind)]) + struct.pack("!I", len(text)) + text + (self.image or b"")

    @classmethod
    def decode(cls, data: bytes) -> tuple[bytes, "Post"]:
        origin, kind, (n,) = data[:16], KINDS[data[16]], struct.unpack("!I", data[17:21])
        image, text = data[21 + n:], data[21:21 + n].decode()
        if kind in ("video", "frame"):  # read once per process, not once per follower
            meta = json.loads(text)["image"]  # a video frame's chain; whether a frame is the still
            if kind == "video":
                return origin, cls(kind, text, image, video=(int(meta["track"]), int(meta["seq"]), bool(meta["key"])))
            return origin, cls(kind, text, image, still=bool(meta["still"]))
        return origin, cls(kind, text)


class Mailbox:
    """Posts waiting for one reader (a follower, or the broker for a room): newest wins.

    A frame replaces every older frame and note (its state message is newer
    than theirs); a note replaces an older note; ``left`` (the presenter
    left) waits until a frame or note says it is back; ``error`` keeps the
    newest refusal. Insertion order is send order.

    Video frames (``video``: a ``video.VideoInbox``, for a follower that decodes
    video and for the broker's outbox) wait as a chain from a keyframe, since
    one cannot be dropped alone; while the chain holds, the room's moving JPEGs
    of the same frames are not sent (``jpegs_too``: they are, beside the chain),
    and a broken chain (the reader fell behind) calls ``want_key``. Without
    ``video``, video posts are ignored.
    """

    def __init__(self, video=None, want_key: Callable[[], None] | None = None, jpegs_too: bool = False):
        self.posts: dict[str, Post] = {}
        self.ready = asyncio.Event()
        self.closed = False
        self.latest: Post | None = None  # the newest frame or note offered: the room's current state
        self.video = video
        self.want_key = want_key
        self.jpegs_too = jpegs_too  # keep moving JPEGs beside the chain (the broker's outbox)

    def offer(self, post: Post) -> None:
        kind = post.kind
        if kind == "video" or (kind == "frame" and self.video is not None):
            if not self._offer_video(post):
                return
        if kind == "video":
            self.posts.pop("left", None)
            self.posts.pop("note", None)  # the "video" entry marks where the chain goes in the order
        elif kind in ("frame", "note"):
            self.latest = post
            self.posts.pop("left", None)
            self.posts.pop("note", None)
            if kind == "frame":
                self.posts.pop("frame", None)
        else:
            self.posts.pop(kind, None)
        self.posts[kind] = post
        self.ready.set()

    async def next(self) -> list[Post] | None:
        """Everything waiting, oldest first, once there is something; None once closed."""
        while not self.posts and not self.closed:
            self.ready.clear()
            await self.ready.wait()
        if self.closed:
            return None
        posts = list(self.posts.values())
        self.posts.clear()
        if self.video is not None and any(p.kind == "video" for p in posts):
            posts = [q for p in posts for q in (self.video.take() if p.kind == "video" else (p,))]
        return posts

    def _offer_video(self, post: Post) -> bool:
        """The video side of ``offer``; False when ``post`` is not to be queued as usual."""
        if self.video is None:
            return False  # a reader of JPEGs
        if post.kind == "frame":
            if post.still:  # the lossless still: the chain waiting shows older states
                self.video.clear()
                self.posts.pop("video", None)
                return True
            if self.video.needs_key or self.jpegs_too:
                return True  # no chain yet (just joined, or behind): the JPEG is the picture
            self.latest = post  # the chain has this frame too: not twice
            return False
        track, seq, key = post.video
        self.latest = post
        if not self.video.offer(post, track, seq, key):
            self.posts.pop("video", None)
            if self.want_key is not None:
                self.want_key()
            return False
        if key and not self.jpegs_too:
            self.posts.pop("frame", None)  # a JPEG of an older moment
        return True

    def close(self) -> None:
        self.closed = True
        self.ready.set()


def remember(last: dict, post: Post) -> None:
    """Keep in ``last`` what a new follower needs first: the newest frame, a newer note,
    the presenter's absence (the follower counts and video frames are not kept: a new
    follower asks for a keyframe)."""
    if post.kind == "frame":
        last.clear()
        last["frame"] = post
    elif post.kind == "note":
        last["note"] = post
        last.pop("left", None)
    elif post.kind == "left":
        last["left"] = post


class MemoryBroker:
    """Rooms of this process only (``--workers 1``, the default)."""

    def __init__(self):
        self.rooms: dict[str, dict] = {}  # room -> {digest, present, followers, last: {kind: Post}, left_at}

    async def start(self, deliver) -> None:
        pass  # no other process sends posts

    async def close(self) -> None:
        pass

    def _expire(self) -> None:
        now = time.monotonic()
        for room in [r for r, rec in self.rooms.items()
                     if not rec["present"] and now - rec["left_at"] > ROOM_IDLE_S]:
            del self.rooms[room]

    async def create(self, room: str, digest: str, owner: str | None = None) -> None:
        self._expire()
        # Room records beyond MAX_RECORDS make room: a room whose presenter left and that
        # nobody follows, of the address that holds the most such rooms, its oldest first. So
        # a client churning create-and-close evicts its own rooms, never a lecture's room whose
        # presenter is on a Wi-Fi blip (a churner made 1,700 rooms in 15 s; when the oldest
        # left room went first, the lecture's was it), and never one with followers.
        while len(self.rooms) >= MAX_RECORDS:
            idle: dict = {}
            for r, rec in self.rooms.items():
                if not rec["present"] and rec["followers"] == 0:
                    idle.setdefault(rec["owner"], []).append((rec["left_at"], r))
            if not idle:
                break  # every record is live: the table grows past its bound, by live rooms only
            del self.rooms[min(max(idle.values(), key=len))[1]]
        self.rooms[room] = {"digest": digest, "present": True, "followers": 0, "last": {}, "left_at": 0.0,
                            "owner": owner}

    async def digest(self, room: str) -> str | None:
        self._expire()
        rec = self.rooms.get(room)
        return rec and rec["digest"]

    async def set_present(self, room: str, present: bool) -> None:
        rec = self.rooms.get(room)
        if rec:
            rec["present"], rec["left_at"] = present, time.monotonic()
            if present:
                rec["last"].pop("left", None)
            elif rec["followers"] == 0:  # nobody to show the last frame to: keep only what resumes
                rec["last"].clear()

    async def add_followers(self, room: str, delta: int) -> int:
        rec = self.rooms.get(room)
        if not rec:
            return 0
        rec["followers"] = max(0, rec["followers"] + delta)
        return rec["followers"]

    async def first_posts(self, room: str) -> list[Post]:
        rec = self.rooms.get(room)
        return [] if rec is None else list(rec["last"].values())

    async def subscribe(self, room: str) -> None:
        pass

    def unsubscribe(self, room: str) -> None:
        pass

    def offer(self, room: str, post: Post) -> None:
        rec = self.rooms.get(room)
        if rec is not None:
            remember(rec["last"], post)


class RedisBroker:
    """Rooms shared by every process that names the same Redis server (``--broadcast``)."""

    PREFIX = "quatlab:room:"
    #: Longest wait for Redis to confirm a subscription.
    SUBSCRIBE_TIMEOUT_S = 5.0

    def __init__(self, url: str):
        import redis.asyncio as aioredis  # only with --broadcast: nothing to install otherwise

        self.url = url
        self.redis = aioredis.from_url(url)
        self.pubsub = self.redis.pubsub()
        self.origin = secrets.token_bytes(16)  # this process, to skip its own posts
        self.control = self.PREFIX + "control"  # always subscribed: a pub/sub reader needs a channel
        self.deliver = None
        self.confirmed: dict[str, asyncio.Event] = {}  # channel -> set when Redis confirms the subscription
        self.unpublished: dict[str, Mailbox] = {}  # room -> posts not yet published, newest wins
        self.chains: dict[str, VideoInbox] = {}  # room -> its video frames' chain to Redis
        self.tasks: set[asyncio.Task] = set()
        self.reader: asyncio.Task | None = None
        self.logged_at = float("-inf")  # when a failed publish was last logged

    async def start(self, deliver) -> None:
        """Connect; ``deliver(room, post)`` gets every post of a subscribed room from another process."""
        self.deliver = deliver
        try:
            await self.redis.ping()
        except Exception as e:  # say which server, not a traceback from deep inside
            raise RuntimeError(f"cannot reach the broadcast server {self.url}: {e}") from None
        await self.pubsub.subscribe(self.control)
        self.reader = asyncio.create_task(self._read())

    async def close(self) -> None:
        for task in [self.reader, *self.tasks]:
            if task is not None:
                task.cancel()
        for task in [self.reader, *self.tasks]:
            try:
                await task
            except BaseException:
                pass
        await self.pubsub.aclose()
        await self.redis.aclose()

    def _key(self, room: str, what: str) -> str:
        return f"{self.PREFIX}{room}:{what}"

    async def create(self, room: str, digest: str, owner: str | None = None) -> None:
        # Redis bounds its rooms by their TTLs and maxmemory (deploy/redis.conf), not by owner.
        async with self.redis.pipeline(transaction=True) as p:
            p.set(self._key(room, "digest"), digest, ex=int(ROOM_LIVE_S))
            p.set(self._key(room, "followers"), 0, ex=int(ROOM_LIVE_S))
            await p.execute()

    async def digest(self, room: str) -> str | None:
        value = await self.redis.get(self._key(room, "digest"))
        return None if value is None else value.decode()

    async def set_present(self, room: str, present: bool) -> None:
        # A room whose presenter left lives ROOM_IDLE_S more, unless it comes back.
        ttl = int(ROOM_LIVE_S if present else ROOM_IDLE_S)
        async with self.redis.pipeline(transaction=False) as p:
            for what in ("digest", "followers", "frame", "note", "left"):
                p.expire(self._key(room, what), ttl)
            if present:
                p.delete(self._key(room, "left"))
            await p.execute()

    async def add_followers(self, room: str, delta: int) -> int:
        n = await self.redis.incrby(self._key(room, "followers"), delta)
        return max(0, int(n))

    async def first_posts(self, room: str) -> list[Post]:
        values = await self.redis.mget([self._key(room, w) for w in ("frame", "note", "left")])
        return [Post.decode(v)[1] for v in values if v is not None]

    async def subscribe(self, room: str) -> None:
        """Subscribe to ``room``'s channel and wait until Redis says so: a post published
        after this returns reaches this process, one before it is in ``first_posts``."""
        channel = self.PREFIX + room
        event = self.confirmed[channel] = asyncio.Event()
        await self.pubsub.subscribe(channel)
        try:
            await asyncio.wait_for(event.wait(), self.SUBSCRIBE_TIMEOUT_S)
        except asyncio.TimeoutError:
            log.warning("rooms: Redis did not confirm the subscription to %s", channel)

    def unsubscribe(self, room: str) -> None:
        channel = self.PREFIX + room
        self.confirmed.pop(channel, None)
        self.chains.pop(room, None)
        self._spawn(self.pubsub.unsubscribe(channel))

    def offer(self, room: str, post: Post) -> None:
        """Publish ``post`` soon, newest wins: a slow Redis never makes the presenter wait."""
        waiting = self.unpublished.get(room)
        if waiting is None:
            # The room's video chain outlives each drain: a new drain goes on with it.
            chain = self.chains.setdefault(room, VideoInbox())
            waiting = self.unpublished[room] = Mailbox(video=chain, jpegs_too=True)
            self._spawn(self._drain(room, waiting))
        waiting.offer(post)

    def _spawn(self, coro) -> None:
        task = asyncio.ensure_future(coro)
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    async def _drain(self, room: str, waiting: Mailbox) -> None:
        while waiting.posts:
            for post in await waiting.next():
                try:
                    await self._publish(room, post)
                except Exception:  # a broker hiccup loses posts, never the presenter
                    now = time.monotonic()
                    if now - self.logged_at > 10:  # once in a while, not 60 times a second
                        self.logged_at = now
                        log.exception("rooms: could not publish to room %s (more may follow)", room)
        del self.unpublished[room]  # nothing waiting: the next offer starts a new drain

    async def _publish(self, room: str, post: Post) -> None:
        data = post.encode(self.origin)
        # One transaction: a follower that subscribed before it gets the message,
        # one that subscribed after it finds it in first_posts, never neither.
        async with self.redis.pipeline(transaction=True) as p:
            p.publish(self.PREFIX + room, data)
            if post.kind == "frame" and post.still and len(data) <= MAX_RECORD_BYTES:
                # What a follower joining later sees first (a larger still is only sent live).
                p.set(self._key(room, "frame"), data, ex=int(ROOM_LIVE_S))
                p.delete(self._key(room, "note"), self._key(room, "left"))
            elif post.kind == "note":
                p.set(self._key(room, "note"), data, ex=int(ROOM_LIVE_S))
                p.delete(self._key(room, "left"))
            elif post.kind == "left":
                p.set(self._key(room, "left"), data, ex=int(ROOM_IDLE_S))
            await p.execute()
        if post.kind == "left" and await self.add_followers(room, 0) == 0:
            # Nobody follows: the last frame and note go now (after every frame before this post:
            # one drain per room), only the tiny digest and count stay for a resume. A client
            # churning create-and-close kept a still an hour per room, 3 MiB/s with no cap.
            await self.redis.delete(self._key(room, "frame"), self._key(room, "note"), self._key(room, "left"))

    async def _read(self) -> None:
        """Hand each post from another process to ``deliver``; note confirmed subscriptions."""
        n = len(self.PREFIX)
        while True:
            try:
                message = await self.pubsub.get_message(timeout=None)
            except asyncio.CancelledError:
                raise
            except Exception:  # Redis went away: redis-py reconnects and resubscribes
                log.exception("rooms: reading from %s failed; retrying", self.url)
                await asyncio.sleep(1.0)
                continue
            if message is None:
                continue
            channel = message["channel"].decode()
            if message["type"] == "subscribe":
                event = self.confirmed.get(channel)
                if event is not None:
                    event.set()
                continue
            if message["type"] != "message":
                continue
            try:
                origin, post = Post.decode(message["data"])
            except (IndexError, KeyError, TypeError, ValueError, struct.error):
                log.warning("rooms: a message on %s that is not a post", channel)
                continue
            if origin != self.origin:
                self.deliver(channel[n:], post)
