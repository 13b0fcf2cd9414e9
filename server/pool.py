"""Heavy work off the event loop: a bounded pool of worker processes, admitted by cost.

Why processes: the API's work is pure Python (pydantic, quat_core on lists); a
thread would still hold the GIL and stall the event loop, and with it every live
view and every other request. The workers run at a lower OS priority
(``nice`` +10), so a core the event loop or the GL thread needs is theirs first.

:func:`offload` is the one door: the caller states what the work costs before it
runs (microseconds, estimated from the request by ``server/api/costs.py``), and

* cheap work (``cost_us <= INLINE_US``) runs inline, at once: a thread or process
  hop would cost more than the work;
* heavy work waits for a worker process; the waiting is bounded: beyond
  ``settings.work_queue`` jobs waiting the answer is ``503`` with ``Retry-After``
  at once, and one address with ``settings.work_per_address`` jobs waiting or
  running gets ``429`` with ``Retry-After``.

Fairness: jobs wait per client address and the workers take them round-robin
between addresses, so a script firing from one machine cannot crowd out the
others. Inside one address (a lecture hall behind one NAT) the jobs are taken in
order of arrival, and a connection has at most one request in flight (HTTP/1.1),
so every connection gets an equal share; the per-address cap is generous for that
reason, and ``work_per_address`` raises it.

The pool starts its processes on the first heavy request (a server used only for
live views and cheap math never starts one) and replaces one that died (its job
fails with 503); the app's lifespan shuts it down.
"""

from __future__ import annotations

import asyncio
import contextvars
import logging
import multiprocessing
import os
import signal
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from .errors import Refused

log = logging.getLogger("quatlab.pool")

#: Work estimated at up to this many microseconds runs inline, on the event loop. 3 ms:
#: the lessons' widget batches (1-3 ms, measured by the cost models) stay inline; with a
#: 1 ms limit they queued for the one niced worker of a 2-core machine and a lesson page
#: under load took over 45 s to settle. Heavier work still leaves the loop.
INLINE_US = 3000.0

# What requests cost, as the doors estimate it before running them: server/api/costs.py
# (models calibrated against measured time, tested within 2x).
#: Seconds a client should wait after a 503/429 from the pool.
RETRY_AFTER_S = 1
#: How much lower the workers' OS priority is than the server's (nice increment).
NICENESS = 10


def _worker_start() -> None:
    """Runs first in each worker process: a lower OS priority than the server's, and an end
    with the server's, however it ends.

    Why both ends: a SIGTERM after the server had run out of file descriptors once left
    the workers running (the executor's shutdown could not reach them); the kernel's
    parent-death signal (Linux) ends them even then, and even after a SIGKILL."""
    try:
        os.nice(NICENESS)
    except OSError:  # not allowed here: still correct, only less polite
        pass
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the executor's shutdown still ends them
        pass


#: prctl(2): the signal a process gets when its parent ends.
PR_SET_PDEATHSIG = 1


class WorkPool:
    """``processes`` worker processes; at most ``queue`` jobs waiting, ``per_address`` per address."""

    def __init__(self, processes: int, queue: int, per_address: int, timeout_s: float = 60.0):
        self.processes = int(processes)
        self.queue = int(queue)
        self.per_address = int(per_address)
        self.timeout_s = float(timeout_s)
        self._executor: ProcessPoolExecutor | None = None
        self._running = 0  # jobs holding a worker
        self._waiting: dict = {}  # address -> deque of futures, woken in turn
        self._turns: deque = deque()  # addresses with jobs waiting, in the order they get a worker
        self._by_address: dict = {}  # address -> jobs waiting or running

    # -------------------------------------------------------------- census

    @property
    def waiting(self) -> int:
        return sum(len(q) for q in self._waiting.values())

    @property
    def running(self) -> int:
        return self._running

    # -------------------------------------------------------------- admission

    async def run(self, address, fn, *args):
        """``fn(*args)`` in a worker process, once one is free for ``address``'s turn.

        Raises :class:`Refused` (429/503 with Retry-After) at once when it cannot wait."""
        if self._by_address.get(address, 0) >= self.per_address:
            raise _busy(429, f"this address already has {self.per_address} heavy requests waiting or "
                             f"running; wait for their answers")
        if self._running >= self.processes or self._waiting:
            if self.waiting >= self.queue:
                raise _busy(503, f"the server is busy ({self.queue} heavy requests waiting)")
            self._count(address, +1)
            try:
                await asyncio.wait_for(self._wait_turn(address), self.timeout_s)
            except asyncio.TimeoutError:
                self._count(address, -1)
                raise _busy(503, f"no worker was free within {self.timeout_s:g} s") from None
            except BaseException:
                self._count(address, -1)
                raise
        else:
            self._count(address, +1)
            self._running += 1
        # From here this job holds a worker slot; it is given back when the process is done.
        loop = asyncio.get_running_loop()
        try:
            executor = self._pool()
            try:
                future = executor.submit(fn, *args)
            except BrokenProcessPool:  # a worker died since the last job: start afresh
                self._reset(executor)
                executor = self._pool()
                future = executor.submit(fn, *args)
        except BaseException:
            self._release(address)
            raise
        future.add_done_callback(lambda _: loop.call_soon_threadsafe(self._release, address))
        try:
            return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(future)), self.timeout_s)
        except asyncio.TimeoutError:
            raise _busy(503, f"the work took longer than {self.timeout_s:g} s") from None
        except BrokenProcessPool:
            log.error("a worker process died; starting new ones")
            self._reset(executor)
            raise _busy(503, "a worker process failed; try again") from None

    async def _wait_turn(self, address) -> None:
        future = asyncio.get_running_loop().create_future()
        queue = self._waiting.get(address)
        if queue is None:
            queue = self._waiting[address] = deque()
            self._turns.append(address)
        queue.append(future)
        try:
            await future  # _release hands this job the slot it frees (sets the result)
        except asyncio.CancelledError:
            if future.done() and not future.cancelled():
                self._release(address, counted=False)  # it had been given a slot: pass it on
            else:
                self._forget(address, future)
            raise

    def _forget(self, address, future) -> None:
        queue = self._waiting.get(address)
        if queue and future in queue:
            queue.remove(future)
            if not queue:
                del self._waiting[address]
                self._turns.remove(address)

    def _release(self, address, counted: bool = True) -> None:
        """A job is done: its address counts one less, its slot goes to the next address in turn."""
        if counted:
            self._count(address, -1)
        while self._turns:
            turn = self._turns.popleft()
            queue = self._waiting[turn]
            future = queue.popleft()
            if queue:
                self._turns.append(turn)  # its next job waits for everyone else's turn
            else:
                del self._waiting[turn]
            if not future.done():
                future.set_result(None)  # the slot changes hands: _running stays as it is
                return
        self._running -= 1

    def _count(self, address, delta: int) -> None:
        n = self._by_address.get(address, 0) + delta
        if n > 0:
            self._by_address[address] = n
        else:
            self._by_address.pop(address, None)

    # -------------------------------------------------------------- processes

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            # spawn: the server has threads (GL, encoders), and forking a process with threads
            # can copy a lock held by one of them.
            self._executor = ProcessPoolExecutor(self.processes, mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_worker_start)
        return self._executor

    def _reset(self, broken: ProcessPoolExecutor | None = None) -> None:
        """Shut the executor down (only if it is still ``broken``, when given: a newer one stays)."""
        executor = self._executor
        if executor is None or (broken is not None and executor is not broken):
            return
        self._executor = None
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:  # their jobs are cancelled or done: end them now, not some time later
            try:
                process.terminate()
            except (OSError, ValueError):  # already gone
                pass

    async def warm(self) -> None:
        """Start every worker process now (they import the server's modules: ~1 s each)."""
        await asyncio.gather(*(asyncio.wrap_future(self._pool().submit(os.getpid)) for _ in range(self.processes)))

    def close(self) -> None:
        self._reset()


def _busy(status: int, msg: str) -> Refused:
    return Refused.one(status, msg, "busy", headers={"Retry-After": str(RETRY_AFTER_S)})


# ------------------------------------------------------------------ the door

#: The HTTP scope of the request being served (set by :class:`Admission`).
_scope: contextvars.ContextVar = contextvars.ContextVar("quatlab_scope", default=None)


async def offload(cost_us: float, fn, *args, scope=None):
    """``fn(*args)``, inline if it is cheap (``cost_us <= INLINE_US``), else in the app's pool.

    ``fn`` and ``args`` must be picklable (a module-level function and plain data).
    ``scope``: the HTTP request's (default: the one :class:`Admission` saw)."""
    scope = scope if scope is not None else _scope.get()
    work = None if scope is None else getattr(scope["app"].state, "pool", None)
    if cost_us <= INLINE_US or work is None:
        return fn(*args)
    client = scope.get("client")
    return await work.run(client[0] if client else None, fn, *args)


class Admission:
    """ASGI middleware: remembers each HTTP request's scope, so that a route deep down can
    call :func:`offload` without passing the request along."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] == "http":
            _scope.set(scope)
        return await self.app(scope, receive, send)
