"""Connection limits in the embedded server itself: uvicorn's protocol classes, guarded.

A hostile class attacks below the request: connections that never speak, thousands
of them, headers sent a byte at a time, WebSockets that flood control frames and
never read the answers. None of that reaches the ASGI app, so it is bounded here,
in subclasses of uvicorn's h11 and websockets protocols that ``uvicorn_options``
passes to uvicorn (``quatlab serve``, the tests' ``LiveServer`` and the benchmarks
all run them). nginx in front (``deploy/``) is a second layer, not the only one.

:class:`Census` -- one per server (per process) -- counts every open connection:

* **per client address**, at most ``settings.max_connections_per_address``; one
  more is answered with the project's JSON 503 with ``Retry-After`` and closed;
* **in all**, a budget of ``settings.max_connections``, clamped below the file
  descriptor limit (``RLIMIT_NOFILE`` less :data:`FD_RESERVE` for the renderer,
  the pool, logs and Redis), so ``accept()`` never runs out of descriptors and
  asyncio never logs its traceback per attempt. At the budget the connection that
  has waited longest for a request (one that never spoke, or an idle keep-alive)
  is closed to make room (from the address that holds the most: a flood makes room
  with its own connections, never a bystander's keep-alive one); only when every
  connection is busy is the newcomer refused with the JSON 503. Either way accept()
  then rests :data:`ACCEPT_PAUSE_S`: a flood of connections waits in the kernel's
  backlog instead of costing the event loop an accept and a close each, and the
  connections already open are served meanwhile. Refusals are logged once a second, with a count.

:class:`GuardedH11Protocol` adds a **deadline for a request's headers**
(``settings.header_timeout_s``, from the connection's start or the previous
answer; uvicorn's keep-alive timer restarts on every byte, so a client sending a
byte a second held a connection for ever), refuses a request with both
``Content-Length`` and ``Transfer-Encoding`` (a request-smuggling shape, RFC 9112
section 6.1) with 400 and closes, and answers uvicorn's own 400 in the JSON shape.

:class:`GuardedWebSocketProtocol` **counts the frames the app never sees**: control
frames against :data:`CONTROL_FRAMES_PER_S`, a message's fragments against
``settings.ws_max_messages_per_s`` and ``ws_max_bytes_per_s`` (close 1008 beyond;
whole messages are counted by the app-level guard in ``server/security.py`` as the app
reads them, so together every frame counts), parsing what arrives a slice at a time so
a flood is stopped before it is all parsed, and bounds what a connection may have
**queued to send**:
a pong is written at once whatever the buffer holds, so a client that pings and
never reads grew the server by megabytes a second. Beyond
``settings.ws_max_queued_bytes`` waiting, the connection is dropped.
"""

from __future__ import annotations

import asyncio
import functools
from http import HTTPStatus
import logging
import resource
import time
from collections import OrderedDict

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol
from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol
from websockets.frames import Frame, Opcode
from websockets.http11 import Request

from .errors import Refused
from .logs import Throttled

log = logging.getLogger("quatlab.netguard")

#: File descriptors kept free for everything but client connections (GL, pool pipes, logs, Redis).
FD_RESERVE = 64
#: Seconds a refused client is told to wait (Retry-After).
RETRY_AFTER_S = 1
#: WebSocket close code for a broken rule (RFC 6455 section 7.4.1).
CLOSE_POLICY = 1008
#: Control frames (ping, pong, close) a WebSocket may send a second: a browser sends about one
#: pong per ping interval, so this is plenty; a flood is closed after this many.
CONTROL_FRAMES_PER_S = 50
#: A WebSocket's incoming bytes are parsed this much at a time, the frames counted in between:
#: a 256 kB read of pings is not all parsed (~20 ms of the loop) before the count stops it.
PARSE_SLICE = 4096
#: Seconds accept() rests once the budget is reached: a flood
#: of new connections then waits in the kernel's backlog instead of costing the event loop
#: an accept and a close each.
ACCEPT_PAUSE_S = 0.1


def fd_budget(max_connections: int) -> int:
    """``max_connections``, lowered to fit under this process's descriptor limit."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY:
        return max_connections
    return max(1, min(max_connections, soft - FD_RESERVE))


def refusal(status: int, msg: str, type_: str, retry: bool = True) -> bytes:
    """A whole HTTP/1.1 answer in the project's JSON shape, closing the connection."""
    refused = Refused.one(status, msg, type_)
    body = refused.body()
    head = [f"HTTP/1.1 {status} {HTTPStatus(status).phrase}",
            "content-type: application/json", f"content-length: {len(body)}", "connection: close",
            "x-content-type-options: nosniff"]
    if retry:
        head.append(f"retry-after: {RETRY_AFTER_S}")
    return ("\r\n".join(head) + "\r\n\r\n").encode() + body


class Census:
    """Every open connection of one server: by address, and the ones waiting for a request."""

    def __init__(self, settings):
        self.budget = fd_budget(settings.max_connections)
        self.per_address = settings.max_connections_per_address
        self.open = 0
        self.by_address: dict = {}
        # Connections waiting for a request, by address: protocol -> None, longest waiting first.
        self.waiting: dict = {}
        self.warn = Throttled(log)
        # Should something else use up the descriptors, asyncio stops accepting for a second
        # and logs a traceback each time: one line a second instead.
        loop = asyncio.get_running_loop()
        previous = loop.get_exception_handler()

        def on_error(loop, context):
            if context.get("message") == "socket.accept() out of system resource":
                self.warn(f"accept() failed ({context.get('exception')}); retrying in a second")
            elif previous is not None:
                previous(loop, context)
            else:
                loop.default_exception_handler(context)

        loop.set_exception_handler(on_error)

    def admit(self, protocol, address) -> str | None:
        """Count a new connection; None, or why it is refused (it is then not counted)."""
        if self.by_address.get(address, 0) >= self.per_address:
            self.warn(f"a connection from {address} refused: {self.per_address} already open from it")
            return f"this address already has {self.per_address} connections open; close some"
        if self.open >= self.budget:
            _pause_accepting(protocol.transport)  # a flood waits in the kernel's backlog
            if not self.waiting:
                self.warn(f"a connection refused: {self.budget} connections open, all busy")
                return "the server is full; try again in a moment"
            # The room is made by the address holding the most connections, from its connection
            # that waited longest: a flood of silent connections makes room with its own, never
            # with a bystander's keep-alive one (the oldest idle one overall, under churn).
            crowded = max(self.waiting, key=lambda a: self.by_address.get(a, 0))
            oldest = next(iter(self.waiting[crowded]))
            self.warn(f"an idle connection from {crowded} closed to make room: {self.budget} connections open")
            oldest.evict()  # releases its count
        self.open += 1
        self.by_address[address] = self.by_address.get(address, 0) + 1
        return None

    def release(self, protocol, address) -> None:
        self.busy(protocol, address)
        self.open -= 1
        n = self.by_address.get(address, 1) - 1
        if n > 0:
            self.by_address[address] = n
        else:
            self.by_address.pop(address, None)

    def idle(self, protocol, address) -> None:
        queue = self.waiting.setdefault(address, OrderedDict())
        queue[protocol] = None
        queue.move_to_end(protocol)

    def busy(self, protocol, address) -> None:
        queue = self.waiting.get(address)
        if queue is not None and queue.pop(protocol, 0) is None and not queue:
            del self.waiting[address]


def _pause_accepting(transport) -> None:
    """Stop accepting on ``transport``'s listening sockets for ACCEPT_PAUSE_S.

    asyncio has no public way to pause a server (it does the same itself, for a second,
    when accept() fails for want of descriptors); where the private parts are not there
    (another event loop) nothing pauses and the census alone bounds the connections."""
    server = getattr(transport, "_server", None)
    loop = getattr(server, "_loop", None)
    if server is None or not getattr(server, "_serving", False) or not hasattr(server, "_start_serving"):
        return
    try:
        for sock in server._sockets:
            loop._remove_reader(sock.fileno())
        server._serving = False
    except (AttributeError, OSError, ValueError):
        return

    def resume():
        if server._sockets:  # not closed meanwhile (shutdown)
            server._start_serving()

    loop.call_later(ACCEPT_PAUSE_S, resume)


def census_of(server_state, settings) -> Census:
    """The server's one census (uvicorn shares ``server_state`` between its connections)."""
    census = getattr(server_state, "quatlab_census", None)
    if census is None:
        census = server_state.quatlab_census = Census(settings)
    return census


class _Counted:
    """A connection of the census: counted (``counted``) until it is released, once. An
    upgraded connection hands its count from the HTTP protocol to the WebSocket one."""

    def _join_census(self, server_state, settings) -> None:
        self.settings = settings
        self.census = census_of(server_state, settings)
        self.counted = False

    @property
    def address(self):
        return self.client[0] if self.client else None

    def _release(self) -> None:
        if self.counted:
            self.counted = False
            self.census.release(self, self.address)


class GuardedH11Protocol(_Counted, H11Protocol):
    """uvicorn's h11 protocol with the census, a header deadline and strict framing."""

    def __init__(self, config, server_state, app_state, _loop=None, *, settings):
        super().__init__(config, server_state, app_state, _loop)
        self._join_census(server_state, settings)
        self.deadline_timer = None
        self.got_bytes = False  # of the request being waited for

    def connection_made(self, transport) -> None:
        super().connection_made(transport)
        why = self.census.admit(self, self.address)
        if why is not None:
            self.connections.discard(self)
            transport.write(refusal(503, why, "busy"))
            transport.close()
            return
        self.counted = True
        self._wait_for_request()

    def connection_lost(self, exc) -> None:
        self._stop_deadline()
        self._release()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        self.got_bytes = True
        super().data_received(data)

    # -------------------------------------------------------------- the header deadline

    def _wait_for_request(self) -> None:
        self._stop_deadline()
        self.got_bytes = False
        self.census.idle(self, self.address)
        self.deadline_timer = self.loop.call_later(self.settings.header_timeout_s, self._headers_too_slow)

    def _stop_deadline(self) -> None:
        if self.deadline_timer is not None:
            self.deadline_timer.cancel()
            self.deadline_timer = None

    def _headers_too_slow(self) -> None:
        self.deadline_timer = None
        if self.transport.is_closing():
            return
        if self.got_bytes:  # a request had begun: say why it is cut
            self.transport.write(refusal(408, f"the request's headers did not arrive within "
                                              f"{self.settings.header_timeout_s:g} s", "timeout", retry=False))
        self.transport.close()

    def evict(self) -> None:
        """Closed to make room (it was waiting for a request): as if its keep-alive ran out."""
        self.census.busy(self, self.address)
        self._stop_deadline()
        self.transport.close()
        if self.counted:  # counted free at once: the newcomer takes its place now
            self.counted = False
            self.census.release(self, self.address)

    # -------------------------------------------------------------- hooks into H11Protocol

    def _should_upgrade(self) -> bool:
        # Called once per request, as soon as its headers are in (H11Protocol.handle_events).
        self._stop_deadline()
        self.census.busy(self, self.address)
        self.smuggled = _both_lengths(self.headers)
        return self.smuggled or super()._should_upgrade()

    def handle_websocket_upgrade(self, event) -> None:
        if self.smuggled:  # not an upgrade: a request _should_upgrade refused
            self.transport.write(refusal(400, "a request may not have both Content-Length and "
                                              "Transfer-Encoding", "bad_request", retry=False))
            self.transport.close()
            return
        counted, self.counted = self.counted, False  # the WebSocket protocol releases it now
        super().handle_websocket_upgrade(event)
        protocol = self.transport.get_protocol()
        if isinstance(protocol, GuardedWebSocketProtocol):
            protocol.counted = counted
        elif counted:
            self.census.release(self, self.address)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing() and self.cycle is not None and self.conn.our_state is h11.IDLE:
            self._wait_for_request()

    def send_400_response(self, msg: str) -> None:
        # uvicorn's answer to what h11 cannot parse, in the project's shape.
        self.transport.write(refusal(400, "the request could not be parsed as HTTP/1.1", "bad_request",
                                     retry=False))
        self.transport.close()


def _both_lengths(headers) -> bool:
    names = {name for name, _ in headers}
    return b"content-length" in names and b"transfer-encoding" in names


class _Bucket:
    """Token bucket: ``rate`` a second, bursts of up to ``burst``."""

    def __init__(self, rate: float, burst: float):
        self.rate, self.burst, self.tokens, self.last = rate, burst, burst, time.monotonic()

    def take(self, n: float) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate)
        self.last = now
        self.tokens -= n
        return self.tokens >= 0


class GuardedWebSocketProtocol(_Counted, WebSocketsSansIOProtocol):
    """uvicorn's websockets protocol, counting every frame and bounding what waits to be sent."""

    def __init__(self, config, server_state, app_state, _loop=None, *, settings):
        super().__init__(config, server_state, app_state, _loop)
        self._join_census(server_state, settings)
        rate, volume = float(settings.ws_max_messages_per_s), float(settings.ws_max_bytes_per_s)
        self.frame_rate = _Bucket(rate, rate)
        self.control_rate = _Bucket(CONTROL_FRAMES_PER_S, CONTROL_FRAMES_PER_S)
        self.volume = _Bucket(volume, max(volume, settings.ws_max_message_bytes))
        self.max_queued = settings.ws_max_queued_bytes

    def connection_lost(self, exc) -> None:
        self._release()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        for start in range(0, len(data), PARSE_SLICE):  # counted as parsed, not after all of it
            if self.transport.is_closing():  # we dropped it (the rest is a flood): parse no more
                return
            super().data_received(data[start:start + PARSE_SLICE])

    def handle_events(self) -> None:
        # WebSocketsSansIOProtocol.handle_events, with every frame counted first.
        handlers = {Opcode.CONT: self.handle_cont, Opcode.TEXT: self.handle_text, Opcode.BINARY: self.handle_bytes,
                    Opcode.PONG: self.handle_pong, Opcode.CLOSE: self.handle_close}
        for event in self.conn.events_received():
            if isinstance(event, Request):
                self.handle_connect(event)
            elif isinstance(event, Frame):
                # A whole message (TEXT/BINARY with fin) is counted by the app's guard, as the
                # app reads it (server/security.py, with its reason); this counts the frames it
                # never sees: control frames and the fragments of a message.
                unseen = event.opcode not in (Opcode.TEXT, Opcode.BINARY) or not event.fin
                if unseen and not self._take(event):
                    return
                if event.opcode == Opcode.PING:
                    self.handle_ping()
                else:
                    handlers[event.opcode](event)

    def _take(self, frame: Frame) -> bool:
        if self.close_sent or self.transport.is_closing():
            return True
        if frame.opcode in (Opcode.PING, Opcode.PONG, Opcode.CLOSE):
            if self.control_rate.take(1):
                return True
            self._fail(f"more than {CONTROL_FRAMES_PER_S} control frames (pings, pongs) per second")
            return False
        if self.frame_rate.take(1) and self.volume.take(len(frame.data)):
            return True
        self._fail(f"more than {self.settings.ws_max_messages_per_s} frames or "
                   f"{self.settings.ws_max_bytes_per_s} bytes per second (fragments count); send fewer")
        return False

    def handle_ping(self) -> None:
        output = b"".join(self.conn.data_to_send())  # the pong websockets prepared
        if self.transport.get_write_buffer_size() + len(output) > self.max_queued:
            # It pings and does not read: nothing more can reach it, a close frame included.
            self.census.warn(f"a WebSocket from {self.address} dropped: more than "
                             f"{self.max_queued} bytes waiting to be sent")
            self.close_sent = True
            self.transport.abort()
            return
        self.transport.write(output)

    def _fail(self, reason: str) -> None:
        self.census.warn(f"a WebSocket from {self.address} closed: {reason}")
        self.conn.fail(CLOSE_POLICY, reason.encode()[:123].decode("utf-8", "ignore"))
        self.transport.write(b"".join(self.conn.data_to_send()))
        self.close_sent = True
        self.transport.close()


def protocols(settings) -> dict:
    """uvicorn's ``http`` and ``ws`` options: the guarded protocols, bound to ``settings``
    (a partial of a module-level class pickles, so ``--workers N`` can send it)."""
    return {"http": functools.partial(GuardedH11Protocol, settings=settings),
            "ws": functools.partial(GuardedWebSocketProtocol, settings=settings)}
