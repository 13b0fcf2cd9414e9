"""The render service: one GL thread per process, fed by a bounded, fair queue.

Why a thread: an OpenGL context belongs to the thread that made it current,
so one thread creates the moderngl EGL context (lazily, on the first render)
and does every GL call. asyncio code hands it *jobs*: a draw list (built on
the caller's side, so bad input fails there with a 422 before anything is
queued) and where to send the result. The result comes back to the event
loop through an asyncio future (``loop.call_soon_threadsafe``).

Pipeline: the GL thread draws and reads back into a pooled buffer, then passes
the buffer to a small encoder pool (Pillow releases the GIL while it encodes),
so frame N+1 is drawn while frame N is encoded. ``submit`` hands back the job
with two futures, ``drawn`` (the GL thread is done with it) and ``future`` (the
bytes), so one client can also have its next frame drawn while its last one is
encoded and sent (``server/view/stream.py`` does), and each job records where its
time went (``timings``: queue, draw, encode), which the live view's frame budget
learns from.

Fairness: jobs queue per *client* key (a WebSocket connection, say), each
client with a small backlog, and the GL thread shares its time between clients
by *cost* with deficit round robin (:class:`FairQueue`): a job's cost is its
pixels, times :data:`MSAA_COST` with multisampling, so a client asking for
2048x2048 stills gets the same share of the GL thread as one dragging at
640x480, not a hundred times more. The total is bounded by
``settings.render_queue``; a full queue or a full backlog raises
:class:`RenderBusy` (503 with ``Retry-After``).

Failure: without EGL the service reports :attr:`RenderService.available` False
with a :attr:`reason` naming the packages to install (logged once); everything
else in the server keeps working. If the GL thread dies or a GL call fails
(a lost context), the job in flight fails with :class:`RenderUnavailable` and
the next job gets a fresh context. Every wait has a timeout: nothing hangs.
"""

from __future__ import annotations

import asyncio
import functools
import itertools
import logging
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from quat_core import scene as S

from . import drawlist, encode
from .gl import EGL_PACKAGES

log = logging.getLogger("quatlab.render")

#: Jobs one client may have waiting (a live view needs one or two).
CLIENT_BACKLOG = 4
#: Jobs one HTTP host may have waiting: its requests share one turn in the round-robin, so a
#: script firing many at once is served in full but cannot crowd out the live views.
HTTP_BACKLOG = 32
#: Longest wait for the GL context to be created.
START_TIMEOUT_S = 30.0
#: Seconds a client should wait after a RenderBusy.
RETRY_AFTER_S = 1
#: Free read-back buffers kept for reuse: at most this many, and this many bytes.
BUFFER_POOL = 8
BUFFER_POOL_BYTES = 64 * 1024 * 1024
#: A multisampled (4x MSAA) pixel costs llvmpipe about this many plain ones (bench/render.py).
MSAA_COST = 3
#: Deficit round robin's quantum: the cost a client may spend per turn (one 640x480 frame).
QUANTUM = 640 * 480


def trim_memory() -> None:
    """Give the heap's free pages back to the system.

    glibc's allocator keeps what a large job freed for the process's next allocations:
    two 841-frame GIF renders took the server from 0.55 to 1.37 GB, and it stayed at
    1.05 GB afterwards. ``malloc_trim`` returns the free pages of every arena (a no-op
    where there is no glibc)."""
    try:
        _libc().malloc_trim(0)
    except (OSError, AttributeError):
        pass


@functools.cache
def _libc():
    import ctypes

    return ctypes.CDLL("libc.so.6")


class RenderUnavailable(Exception):
    """The renderer cannot work: no EGL, a lost context, or shutdown. Routes answer 503."""

    def __init__(self, reason: str, install: str | None = None):
        super().__init__(reason)
        self.reason = reason
        #: What to install, when the cause is a missing EGL (else None).
        self.install = install


class RenderBusy(Exception):
    """The render queue (or this client's backlog) is full. Routes answer 503 with Retry-After."""

    def __init__(self, retry_after: int = RETRY_AFTER_S, reason: str = "the renderer is busy"):
        super().__init__(reason)
        self.retry_after = retry_after
        self.reason = reason


@dataclass
class _Job:
    frame: drawlist.Frame
    msaa: bool
    fmt: str
    quality: int
    labels: tuple
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future
    client: object = None
    #: Resolved (with None) on the event loop when the GL thread is done with the job.
    drawn: asyncio.Future | None = None
    #: perf_counter() times: queued, taken by the GL thread, drawn and read back, encoded.
    times: dict = field(default_factory=dict)

    @property
    def cost(self) -> int:
        """What the job costs the GL thread, in plain pixels (the fair queue's currency)."""
        return self.frame.width * self.frame.height * (MSAA_COST if self.msaa else 1)

    def timings(self) -> dict:
        """Milliseconds spent waiting for the GL thread, drawing (read-back included) and
        encoding; the steps not reached yet are missing."""
        t, out = self.times, {}
        for name, a, b in (("queue_ms", "queued", "started"), ("draw_ms", "started", "drawn"),
                           ("encode_ms", "drawn", "encoded")):
            if a in t and b in t:
                out[name] = round((t[b] - t[a]) * 1000, 3)
        return out


class FairQueue:
    """Bounded queue of jobs, shared between client keys by cost (deficit round robin),
    each client with its own backlog.

    Each client in turn may take jobs worth ``quantum`` more (a job's ``cost``; one
    quantum for anything without one), credit left over kept for its next turn; a
    job dearer than that waits for as many turns as it costs quanta, while the
    others are served. A client with nothing waiting keeps no credit. With jobs of
    one quantum each this is plain round robin. ``put`` never blocks (it raises
    :class:`RenderBusy`); ``get`` blocks up to a timeout. Thread-safe.
    """

    def __init__(self, capacity: int, per_client: int = CLIENT_BACKLOG, quantum: int = QUANTUM):
        self.capacity = max(1, int(capacity))
        self.per_client = max(1, int(per_client))
        self.quantum = max(1, int(quantum))
        self._by_client: dict = {}
        self._deficit: dict = {}  # client -> cost it may still spend (deficit round robin)
        self._turns: deque = deque()  # clients with waiting jobs, in the order they get a turn
        self._granted = False  # the first client of _turns has had its quantum for this turn
        self._size = 0
        self._closed = False
        self._cond = threading.Condition()

    def __len__(self) -> int:
        return self._size

    def put(self, client, job, backlog_limit: int | None = None) -> None:
        """Queue ``job`` for ``client``; RenderBusy if the queue or the client's backlog
        (``backlog_limit``, default ``per_client``) is full."""
        limit = self.per_client if backlog_limit is None else max(1, int(backlog_limit))
        with self._cond:
            if self._size >= self.capacity:
                raise RenderBusy(reason=f"the render queue is full ({self.capacity} jobs waiting)")
            backlog = self._by_client.get(client)
            if backlog is None:
                backlog = self._by_client[client] = deque()
                self._turns.append(client)
            elif len(backlog) >= limit:
                raise RenderBusy(reason=f"this client already has {limit} frames waiting")
            backlog.append(job)
            self._size += 1
            self._cond.notify()

    def get(self, timeout: float):
        """The next job in deficit-round-robin order, or None after ``timeout`` seconds without one."""
        with self._cond:
            self._cond.wait_for(lambda: self._size > 0 or self._closed, timeout)
            if not self._size:
                return None
            while True:  # ends: each pass gives a quantum to the client whose turn it is
                client = self._turns[0]
                backlog = self._by_client[client]
                if not self._granted:  # its turn begins: a quantum more to spend
                    self._deficit[client] = self._deficit.get(client, 0) + self.quantum
                    self._granted = True
                cost = getattr(backlog[0], "cost", self.quantum)
                if self._deficit[client] >= cost:
                    break
                self._turns.rotate(-1)  # not enough left: the next client's turn
                self._granted = False
            job = backlog.popleft()
            self._deficit[client] -= cost
            if not backlog:  # an idle client banks no credit
                del self._by_client[client]
                del self._deficit[client]
                self._turns.popleft()
                self._granted = False
            self._size -= 1
            return job

    def drain(self) -> list:
        with self._cond:
            jobs = [j for b in self._by_client.values() for j in b]
            self._by_client.clear()
            self._deficit.clear()
            self._granted = False
            self._turns.clear()
            self._size = 0
            return jobs

    def close(self) -> None:
        """Wake every waiting ``get`` (it returns None when nothing is left) until ``reopen``."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def reopen(self) -> None:
        with self._cond:
            self._closed = False


def _resolve(future: asyncio.Future, value=None, error: BaseException | None = None) -> None:
    """Runs on the event loop: complete the future unless the caller gave up on it."""
    if future.done():
        return
    if error is not None:
        future.set_exception(error)
    else:
        future.set_result(value)


def _send(job: _Job, value=None, error: BaseException | None = None) -> None:
    """From any thread: hand a result or an error back to the job's event loop."""
    try:
        job.loop.call_soon_threadsafe(_resolve, job.future, value, error)
        if job.drawn is not None:  # a failed job is done with the GL thread too
            job.loop.call_soon_threadsafe(_resolve, job.drawn)
    except RuntimeError:  # the loop is closed: nobody is waiting any more
        pass


def _send_drawn(job: _Job) -> None:
    """From the GL thread: the job is drawn (its encoding may still be running)."""
    if job.drawn is None:
        return
    try:
        job.loop.call_soon_threadsafe(_resolve, job.drawn)
    except RuntimeError:
        pass


class RenderService:
    """The process's renderer. Cheap to create: GL starts on first use, on its own thread."""

    def __init__(self, settings):
        self.settings = settings
        self.max_side = settings.max_image_side
        self.queue = FairQueue(settings.render_queue, CLIENT_BACKLOG)
        self.reason: str | None = None  # why rendering is unavailable (None: it is not, or not known yet)
        self.renderer_name: str | None = None  # GL_RENDERER once the context exists
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._closing = False
        self._encoder: ThreadPoolExecutor | None = None
        self._buffers: dict = {}
        self._encoding: set = set()  # id() of the jobs being encoded (set.add is atomic)
        self._buffers_lock = threading.Lock()
        self._anonymous = itertools.count()
        self.frames_rendered = 0
        #: Longest wait for one frame, queueing included (then RenderUnavailable).
        self.timeout_s = settings.render_timeout_s

    # ------------------------------------------------------------ lifecycle

    def _ensure_thread(self) -> None:
        with self._lock:
            if self._closing:
                raise RenderUnavailable("the renderer is shutting down")
            if self._thread is not None and self._thread.is_alive():
                return
            if self._thread is not None:
                log.warning("render thread died; starting a new one with a fresh GL context")
            if self._encoder is None:
                self._encoder = ThreadPoolExecutor(max_workers=2, thread_name_prefix="quatlab-encode")
            self._ready.clear()
            self._thread = threading.Thread(target=self._run, name="quatlab-render", daemon=True)
            self._thread.start()

    @property
    def available(self) -> bool:
        """True when frames can be rendered; starts the GL thread (and waits for its context).

        False, with :attr:`reason` saying why and what to install, when EGL cannot be opened.
        The first call blocks while the context opens (tens of ms); async code may prefer
        ``await start()``.
        """
        if self.reason is not None:
            return False
        try:
            self._ensure_thread()
        except RenderUnavailable:
            return False
        if not self._ready.wait(START_TIMEOUT_S):
            return False
        return self.reason is None

    async def start(self) -> bool:
        """:attr:`available` without blocking the event loop (the first call opens the context)."""
        return await asyncio.to_thread(lambda: self.available)

    async def close(self) -> None:
        """Stop the GL thread and release its context; waiting jobs fail with RenderUnavailable.

        Not final: a later render starts a new thread (an app's lifespan may run more than once,
        as under a test client)."""
        with self._lock:
            self._closing = True
            thread, encoder = self._thread, self._encoder
        for job in self.queue.drain():
            _send(job, error=RenderUnavailable("the server is shutting down"))
        self.queue.close()
        if thread is not None and thread.is_alive():
            await asyncio.to_thread(thread.join, 10)
        if encoder is not None:
            encoder.shutdown(wait=False, cancel_futures=False)
        with self._lock:
            if thread is None or not thread.is_alive():  # a thread stuck in GL keeps it closed
                self._thread, self._encoder = None, None
                self.queue.reopen()
                self._closing = False

    # ------------------------------------------------------------ the GL thread

    def _open(self):
        from .gl import GLRenderer

        renderer = GLRenderer()
        self.renderer_name = renderer.renderer_name
        return renderer

    def _run(self) -> None:
        renderer = job = None
        try:
            try:
                renderer = self._open()
            except Exception as exc:  # noqa: BLE001 - whatever EGL says, the server must keep serving math
                self.reason = (f"cannot open an EGL context for rendering ({type(exc).__name__}: {exc}); "
                               f"install Mesa's EGL: {EGL_PACKAGES}")
                log.error("rendering unavailable: %s", self.reason)
                for job in self.queue.drain():
                    _send(job, error=RenderUnavailable(self.reason, EGL_PACKAGES))
                return
            finally:
                self._ready.set()
            while not self._closing:
                idle_work = renderer is not None and renderer.preclear_due
                # The clear ahead waits for the encoders too: the still they are encoding is on
                # its viewer's latency path, and the clear would take one of two cores from it.
                encoding = bool(self._encoding)
                if not idle_work:
                    timeout = 0.5
                else:
                    timeout = 0.005 if encoding else 0.0  # while encoding: look again soon
                job = self.queue.get(timeout=timeout)
                if job is None:
                    if idle_work and not encoding:  # nothing to do: clear the last still's target
                        try:
                            renderer.preclear()
                        except Exception as exc:  # noqa: BLE001 - as a failed render
                            log.warning("clearing ahead failed (%s); the GL context will be recreated", exc)
                            renderer.release()
                            renderer = None
                    continue
                if job.future.done():  # the caller already gave up
                    _send_drawn(job)
                    continue
                if renderer is None:
                    try:
                        renderer = self._open()
                    except Exception as exc:  # noqa: BLE001
                        _send(job, error=RenderUnavailable(f"cannot recreate the GL context: {exc}"))
                        continue
                try:
                    job.times["started"] = time.perf_counter()
                    buffer = self._take_buffer(job.frame.width, job.frame.height)
                    renderer.render(job.frame, buffer, job.msaa)
                except Exception as exc:  # noqa: BLE001 - a GL error: assume the context is lost
                    log.warning("render failed (%s); the GL context will be recreated", exc)
                    _send(job, error=RenderUnavailable(f"the render failed and the GL context was reset: {exc}"))
                    renderer.release()
                    renderer = None
                    continue
                self.frames_rendered += 1
                job.times["drawn"] = time.perf_counter()
                _send_drawn(job)
                self._encoding.add(id(job))
                self._encoder.submit(self._encode, job, buffer)
                job = None
        except BaseException as exc:  # noqa: BLE001 - the thread is dying: fail what is waiting
            log.exception("render thread died")
            for waiting in ([job] if job is not None else []) + self.queue.drain():
                _send(waiting, error=RenderUnavailable(f"the render thread died: {exc}"))
        finally:
            if renderer is not None:
                renderer.release()

    def _encode(self, job: _Job, buffer) -> None:
        try:
            f = job.frame
            data = encode.encode(buffer, f.width, f.height, job.fmt, job.quality, job.labels)
            job.times["encoded"] = time.perf_counter()
        except Exception as exc:  # noqa: BLE001
            _send(job, error=RenderUnavailable(f"encoding the image failed: {exc}"))
        else:
            _send(job, data)
        finally:
            self._encoding.discard(id(job))
            self._give_buffer(job.frame.width, job.frame.height, buffer)

    def _take_buffer(self, width: int, height: int) -> bytearray:
        with self._buffers_lock:
            free = self._buffers.get((width, height))
            if free:
                buffer = free.pop()
                if not free:
                    del self._buffers[(width, height)]
                return buffer
        return bytearray(width * height * encode.BYTES_PER_PIXEL)

    def _give_buffer(self, width: int, height: int, buffer) -> None:
        """Keep ``buffer`` for the next frame of its size, within BUFFER_POOL and BUFFER_POOL_BYTES
        (the sizes used longest ago are forgotten first)."""
        with self._buffers_lock:
            free = self._buffers.pop((width, height), [])
            free.append(buffer)
            self._buffers[(width, height)] = free  # the newest size last
            while (sum(len(v) for v in self._buffers.values()) > BUFFER_POOL
                   or sum(len(b) for v in self._buffers.values() for b in v) > BUFFER_POOL_BYTES):
                oldest = next(iter(self._buffers))
                self._buffers[oldest].pop()
                if not self._buffers[oldest]:
                    del self._buffers[oldest]

    # ------------------------------------------------------------ asyncio API

    def check_size(self, width, height) -> None:
        """Raise ValueError unless MIN_SIDE <= width, height <= max_image_side (routes check first)."""
        for name, v in (("width", width), ("height", height)):
            if not isinstance(v, int) or isinstance(v, bool) or not drawlist.MIN_SIDE <= v <= self.max_side:
                raise ValueError(f"{name} must be a whole number from {drawlist.MIN_SIDE} to {self.max_side}, got {v!r}")

    def submit(self, frame: drawlist.Frame, *, fmt="png", quality=85, msaa=True, client=None,
               labels=(), backlog=None) -> _Job:
        """Queue a prepared draw list (``drawlist.Frame``) and return its job at once: await
        ``job.drawn`` (the GL thread is done with it: the next frame may be submitted) and
        ``job.future`` (the image bytes), then read ``job.timings()``. Raises RenderBusy,
        RenderUnavailable or ValueError before queueing anything. Call on the event loop.

        ``backlog``: how many of this client's jobs may wait (default :data:`CLIENT_BACKLOG`);
        the HTTP routes queue each remote host as one client with a larger one."""
        if fmt not in encode.FORMATS:
            raise ValueError(f"format must be one of {encode.FORMATS}, got {fmt!r}")
        if isinstance(quality, bool) or not isinstance(quality, int) or not 1 <= quality <= 100:
            raise ValueError(f"quality must be a whole number from 1 to 100, got {quality!r}")
        self.check_size(frame.width, frame.height)
        if self.reason is not None:
            raise RenderUnavailable(self.reason, EGL_PACKAGES)
        self._ensure_thread()
        loop = asyncio.get_running_loop()
        job = _Job(frame, bool(msaa), fmt, int(quality), tuple(labels), loop, loop.create_future(), client,
                   drawn=loop.create_future())
        job.times["queued"] = time.perf_counter()
        key = ("anonymous", next(self._anonymous)) if client is None else client
        self.queue.put(key, job, backlog)
        if self.reason is not None:  # EGL failed while this job was being queued: fail it now
            for waiting in self.queue.drain():
                _send(waiting, error=RenderUnavailable(self.reason, EGL_PACKAGES))
        return job

    async def result(self, job: _Job) -> bytes:
        """The bytes of a submitted job, or RenderUnavailable after ``settings.render_timeout_s``
        (counted from its submission)."""
        left = self.timeout_s - (time.perf_counter() - job.times["queued"])
        try:
            return await asyncio.wait_for(job.future, max(0.0, left))  # cancelled: the GL thread skips it
        except asyncio.TimeoutError:
            raise RenderUnavailable(f"the renderer did not answer within {self.timeout_s:g} s") from None

    async def render_frame(self, frame: drawlist.Frame, *, fmt="png", quality=85, msaa=True,
                           client=None, labels=(), backlog=None) -> bytes:
        """Render a prepared draw list (``drawlist.Frame``); the other render methods end here
        (``submit`` and ``result`` in one)."""
        job = self.submit(frame, fmt=fmt, quality=quality, msaa=msaa, client=client, labels=labels,
                          backlog=backlog)
        return await self.result(job)

    async def render(self, state, width, height, *, fmt="png", quality=85, msaa=True, client=None,
                     arcball_scale=None, backlog=None, models=None) -> bytes:
        """The course's scene for ``state`` (a ``quat_core.scene.SceneState``, or its JSON dict,
        checked by ``state_from_dict``) as image bytes.

        ``fmt``: ``"png"`` (lossless, byte-identical for the same input), ``"jpeg"``
        (``quality`` 1..100) or ``"rgb"`` (raw top-down rows, for tests). ``msaa``: 4x
        anti-aliasing (still frames; a moving view may turn it off for speed). ``client``:
        any hashable key; clients share the renderer round-robin. ``arcball_scale``: the
        arcball's eye units per pixel, to keep the one a z-drag started with (default: computed
        at the centre's depth, as ``quat_core.scene.arcball_radius`` does). ``models``: object
        matrices drawn instead of the cubes' RBTs (``drawlist.scene_frame``; the animator's matrix lerp).
        """
        self.check_size(width, height)
        if isinstance(state, dict):  # the JSON form is welcome too
            state = S.state_from_dict(state)
        if arcball_scale is not None and not (isinstance(arcball_scale, (int, float))
                                              and 0 < arcball_scale < drawlist.MAX_GL_COORD):
            raise ValueError(f"arcball_scale must be a positive number, got {arcball_scale!r}")
        frame = drawlist.scene_frame(state, width, height, arcball_scale, models)
        return await self.render_frame(frame, fmt=fmt, quality=quality, msaa=msaa, client=client,
                                       backlog=backlog)

    async def render_interpolation(self, r0, r1, alpha, methods, width, height, *, fmt="png",
                                   quality=85, msaa=True, client=None, backlog=None) -> bytes:
        """One labelled panel per method (left to right): the cube under that method's matrix
        at ``alpha``, drawn as it is. Raises quat_core errors for bad quaternions or methods."""
        self.check_size(width, height)
        frame, results = drawlist.interpolation_frame(r0, r1, alpha, methods, width, height)
        labels = drawlist.interpolation_labels(frame, methods, results)
        return await self.render_frame(frame, fmt=fmt, quality=quality, msaa=msaa, client=client,
                                       labels=labels, backlog=backlog)
