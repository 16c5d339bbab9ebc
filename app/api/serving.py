"""How ``alex-server`` serves its application: uvicorn, held against slow and numerous clients.

uvicorn has no deadline for a request's head and no cap on connections: 3,000 sockets that each sent part
of their headers held 3,010 descriptors, and under a limit of 256 descriptors 300 of them made health and
steps time out while the log said "socket.accept() out of system resource" up to 2,048 times a turn of the
event loop (asyncio retries every pending accept; 100 MB of log in 20 s). Here:

- **A deadline for the request's head**: a connection must send a complete request head within
  :data:`HEADER_TIMEOUT_S` of opening, or of its last answer (a kept-alive connection idle longer than
  uvicorn's ``timeout_keep_alive``, 5 s, is closed by uvicorn before that), and a request's body within
  :data:`BODY_TIMEOUT_S` of its head; past that it is answered 408 and closed.
- **A cap on connections** below the descriptor limit (:func:`connection_cap`: the soft limit less a
  quarter, at least 64, kept for the database, the worlds' devices, the UI and the logs, and less what
  asyncio accepts at once, bounded by a listening backlog of an eighth of the limit). Past it, the
  connection that has waited longest for its request is closed (503) to let the newcomer in, so
  connections that never finish a request cannot lock anyone out; when none is waiting, the newcomer is
  answered 503. uvicorn's own ``limit_concurrency`` is not used: it answers 503 only once a request's head
  has arrived, so the half-sent connections it should refuse keep their descriptors, and a legitimate
  request would be the one refused.
- **Failures to accept said once a second** (:class:`AcceptErrors`, the event loop's exception handler),
  with how many there were, instead of once per attempt.

uvicorn gives no hook for a connection's life but its protocol class (``Config(http=...)``):
:class:`GuardedH11Protocol` extends its h11 protocol through asyncio's protocol methods
(``connection_made``, ``data_received``, ``connection_lost``) and reads where a request stands from the
protocol's h11 connection (``self.conn``, h11's public states). This module is that one adapter; it is
tested with the real server (``tests/app/test_serving.py``).

**Stopping.** The first Ctrl-C (or SIGTERM) says what the server does, closes the connections (pages
left open get at most :data:`STOP_GRACE_S` to go, then theirs are cancelled) and lets the application
save everything (its lifespan's end); a second Ctrl-C stops at once, without waiting for the
connections, and the application still saves what was learned (``at_once``, called after uvicorn
returns: uvicorn skips the lifespan's end then).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import resource
import signal
import sys
import time
from collections.abc import Callable
from types import FrameType
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

log = logging.getLogger(__name__)

#: A connection's time to send a complete request head (from opening, or from its last answer).
HEADER_TIMEOUT_S = 10.0
#: A request's time to send its body once its head has arrived (an 8 MiB snapshot at 140 KB/s).
BODY_TIMEOUT_S = 60.0
#: How often the deadlines are looked at.
SWEEP_S = 0.25
#: uvicorn's own settings: an idle kept-alive connection is closed after this; a live message (a few
#: hundred bytes) may not be larger than this, and a request head neither.
KEEP_ALIVE_S = 5
WS_MAX_BYTES = 16 * 1024
MAX_HEAD_BYTES = 64 * 1024


def _soft_limit() -> int:
    soft = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
    return 1 << 16 if soft == resource.RLIM_INFINITY else soft


def accept_burst(soft_limit: int | None = None) -> int:
    """How many connections the listening socket queues, which is also how many asyncio accepts at once
    before any of them is seen by the protocol (uvicorn's ``backlog``): an eighth of the descriptor limit,
    at most 128."""
    return max(8, min(128, (soft_limit or _soft_limit()) // 8))


def connection_cap(soft_limit: int | None = None) -> int:
    """Connections the server keeps open at once: its descriptor limit less a quarter (at least 64) for the
    database, the devices, the UI and the logs, and less two bursts of accepts (:func:`accept_burst`),
    which asyncio takes before the cap can close any."""
    soft = soft_limit or _soft_limit()
    return max(8, soft - max(64, soft // 4) - 2 * accept_burst(soft))


def _response(status: int, reason: str, detail: str) -> bytes:
    body = ('{"detail": "' + detail + '"}').encode()
    return (f"HTTP/1.1 {status} {reason}\r\ncontent-type: application/json\r\ncontent-length: {len(body)}\r\n"
            "connection: close\r\n\r\n").encode() + body


TOO_SLOW = _response(408, "Request Timeout", "the request did not arrive in time: this connection is closed")
FULL = _response(503, "Service Unavailable", "the server holds as many connections as it can: try again")


class Said:
    """A log line said at most once every ``every`` seconds, with how many times it happened meanwhile."""

    def __init__(self, every: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.every, self.clock = every, clock
        self.said_at: float | None = None
        self.count = 0

    def happened(self, say: Callable[[int], None]) -> None:
        self.count += 1
        now = self.clock()
        if self.said_at is None or now - self.said_at >= self.every:
            say(self.count)
            self.said_at, self.count = now, 0


class Connections:
    """The server's open HTTP connections: which wait for their request, since when, and what to close.

    A connection is anything with ``close(response)``, ``gone()`` (it is closing) and ``waits_for()``:
    ``"head"`` or ``"body"`` of a request, or ``None`` (being answered, or a WebSocket now). ``clock`` is
    monotonic seconds.
    """

    def __init__(self, cap: int, header_timeout: float = HEADER_TIMEOUT_S, body_timeout: float = BODY_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.cap = cap
        self.timeouts = {"head": header_timeout, "body": body_timeout}
        self.clock = clock
        #: Every open connection: what it waits for and since when (``None``: not waiting).
        self.open: dict[Any, tuple[str | None, float]] = {}
        self.closed_late = self.closed_full = self.refused = 0
        self._said = Said(clock=clock)

    def __len__(self) -> int:
        return len(self.open)

    def opened(self, conn: Any) -> None:
        """A new connection: it waits for its head; past the cap, the one waiting longest is closed."""
        self.open[conn] = ("head", self.clock())
        if len(self.open) <= self.cap:
            return
        self.open = {c: w for c, w in self.open.items() if not c.gone()}
        if len(self.open) <= self.cap:
            return
        for c in list(self.open):  # an answered connection now waiting for its next request counts from now
            self.update(c, c.waits_for())
        waiting = [(since, i, c) for i, (c, (what, since)) in enumerate(self.open.items())
                   if what is not None and c is not conn]
        if waiting:
            victim = min(waiting, key=lambda t: (t[0], t[1]))[2]
            self.closed_full += 1
        else:
            victim = conn
            self.refused += 1
        self.open.pop(victim, None)
        victim.close(FULL)
        self._tell()

    def update(self, conn: Any, what: str | None) -> None:
        """What ``conn`` waits for now; the time counts from when that began."""
        if conn not in self.open:
            return
        was, since = self.open[conn]
        if what != was:
            self.open[conn] = (what, self.clock())

    def closed(self, conn: Any) -> None:
        self.open.pop(conn, None)

    def sweep(self) -> None:
        """Close every connection that waited past its deadline (408)."""
        now = self.clock()
        late = [c for c, (what, since) in self.open.items() if what is not None and now - since > self.timeouts[what]]
        for conn in late:
            del self.open[conn]
            self.closed_late += 1
            conn.close(TOO_SLOW)
        if late:
            self._tell()

    def _tell(self) -> None:
        self._said.happened(lambda n: log.warning(
            "connections closed so far: %d past their deadline (a request's head within %g s, its body within %g s), "
            "%d at the cap of %d to let newcomers in, %d newcomers refused (%d open)", self.closed_late,
            self.timeouts["head"], self.timeouts["body"], self.closed_full, self.cap, self.refused, len(self.open)))


class GuardedH11Protocol(H11Protocol):
    """uvicorn's h11 protocol, its connections kept in :attr:`connections` (see the module docstring).

    Subclassed per server by :func:`guarded_protocol`, which sets :attr:`connections`.
    """

    connections_guard: Connections

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._alex_transport = transport
        self.connections_guard.opened(self)

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        self.connections_guard.update(self, self.waits_for())

    def connection_lost(self, exc: Exception | None) -> None:
        self.connections_guard.closed(self)
        super().connection_lost(exc)

    def waits_for(self) -> str | None:
        """``"head"``, ``"body"`` of a request not yet answered, or ``None`` (being answered, closing, or
        upgraded to a WebSocket, whose own protocol then has the transport)."""
        if self.gone() or self._alex_transport.get_protocol() is not self:
            return None
        theirs, ours = self.conn.their_state, self.conn.our_state
        if theirs is h11.IDLE and ours is h11.IDLE:
            return "head"
        if theirs is h11.SEND_BODY and ours is h11.SEND_RESPONSE:
            return "body"
        return None

    def gone(self) -> bool:
        return self._alex_transport.is_closing()

    def close(self, response: bytes) -> None:
        """Answer ``response`` (when no answer has begun) and close."""
        if not self.gone():
            if self._alex_transport.get_protocol() is self and self.conn.our_state in (h11.IDLE, h11.SEND_RESPONSE):
                self._alex_transport.write(response)
            self._alex_transport.close()


def guarded_protocol(connections: Connections) -> type[GuardedH11Protocol]:
    """A protocol class for one server, its connections kept by ``connections``; the deadlines are looked
    at every :data:`SWEEP_S` on the server's event loop from its first connection on."""
    started = False

    class Protocol(GuardedH11Protocol):
        connections_guard = connections

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            nonlocal started
            if not started:
                started = True
                loop = asyncio.get_running_loop()

                def sweep() -> None:
                    connections.sweep()
                    loop.call_later(SWEEP_S, sweep)

                loop.call_later(SWEEP_S, sweep)
            super().connection_made(transport)

    return Protocol


class AcceptErrors:
    """The event loop's exception handler: a failure to accept a connection (out of descriptors, of memory)
    is logged at most once a second, with how many there were; anything else goes to asyncio's default."""

    MESSAGE = "socket.accept() out of system resource"

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._said = Said(clock=clock)

    def __call__(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        if context.get("message") != self.MESSAGE:
            loop.default_exception_handler(context)
            return
        exc = context.get("exception")
        self._said.happened(lambda n: log.error(
            "could not accept a connection (%s): %d times since this was last said; the server holds its "
            "connections below the descriptor limit, so another program or the UI holds the rest", exc, n))


def event_loop() -> asyncio.AbstractEventLoop:
    """The server's event loop (uvicorn's ``loop`` setting names this factory): asyncio's, its failures
    to accept said once a second (:class:`AcceptErrors`)."""
    loop = asyncio.new_event_loop()
    loop.set_exception_handler(AcceptErrors())
    return loop


def config(app: Any, host: str, port: int, *, connections: Connections, **options: Any) -> uvicorn.Config:
    """uvicorn's configuration for ``app`` with the guards of this module (``options``: more of uvicorn's)."""
    return uvicorn.Config(app, host=host, port=port, http=guarded_protocol(connections), ws_max_size=WS_MAX_BYTES,
                          timeout_keep_alive=KEEP_ALIVE_S, h11_max_incomplete_event_size=MAX_HEAD_BYTES,
                          backlog=accept_burst(), loop=f"{__name__}:event_loop", **options)


#: After the first Ctrl-C, how long the open connections (pages, live tutors) get to close.
STOP_GRACE_S = 2.0


class StoppingServer(uvicorn.Server):
    """uvicorn's server saying what it does when asked to stop (see *Stopping* above)."""

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        if self.should_exit and sig == signal.SIGINT:
            say("stopping at once: saving what was learned, without waiting for the pages")
        elif not self.should_exit:
            say(f"stopping: closing the pages' connections (at most {STOP_GRACE_S:g} s), then saving every world"
                " (Ctrl-C again to stop at once; what was learned is saved either way)")
        super().handle_exit(sig, frame)


def say(line: str) -> None:
    """A line on the server's console (standard error, as uvicorn's own lines)."""
    print(line, file=sys.stderr, flush=True)


def run(app: Any, host: str, port: int, *, connections: Connections, log_level: str = "warning",
        at_once: Callable[[], None] | None = None) -> None:
    """Serve ``app`` until interrupted (uvicorn's own signal handling: Ctrl-C is a clean stop; see
    *Stopping* above); ``at_once``: what must still be done when a second Ctrl-C cut the stop short."""
    server = StoppingServer(config(app, host, port, connections=connections, log_level=log_level,
                                   timeout_graceful_shutdown=STOP_GRACE_S))
    try:
        with contextlib.suppress(KeyboardInterrupt):  # uvicorn raises the signal it stopped for again, once stopped
            server.run()
    finally:
        if server.force_exit and at_once is not None:
            at_once()
