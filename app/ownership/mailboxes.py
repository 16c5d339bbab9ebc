"""Pub/sub of one world's state: a mailbox per live connection, holding only the newest state.

A world publishes from other threads (the clock's, a request's); each WebSocket reads on the
server's event loop. A mailbox of one keeps a slow reader from slowing anything: it misses states, it
never queues them. Past :attr:`Mailboxes.LIMIT` connections, the one that has gone longest without
taking a state is dropped to make room: clients that connect and never read can fill a world, but never
lock a tutor out of it (64 such clients used to, for 40-45 s).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any

#: What a live connection receives when its world is deleted.
GONE: dict[str, Any] = {"gone": True}


class Newest:
    """A mailbox of one on an event loop: offered from any thread, read on the loop, only the newest kept
    (an older item is of no use once a newer came)."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.queue: asyncio.Queue[Any] = asyncio.Queue(maxsize=1)

    def offer(self, item: Any) -> None:
        def put() -> None:
            if self.queue.full():
                self.queue.get_nowait()
            self.queue.put_nowait(item)

        try:
            self.loop.call_soon_threadsafe(put)
        except RuntimeError:  # the loop is closed: the connection is gone
            pass


class Subscriber(Newest):
    """A WebSocket's mailbox: the newest state, delivered on its event loop (older ones are dropped).

    :attr:`delivered_at` is when its connection last took a state (:meth:`delivered`): a client that
    never reads stops taking them, and is the first dropped when the world is full.
    """

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__(loop)
        self.delivered_at = time.monotonic()
        #: Called (on any thread) when the connection is dropped to make room; it must close it at once.
        self.on_evict: Callable[[], None] | None = None

    def delivered(self) -> None:
        """The connection took a state."""
        self.delivered_at = time.monotonic()

    def evict(self) -> None:
        """Drop the connection (on its event loop)."""
        if self.on_evict is not None:
            try:
                self.loop.call_soon_threadsafe(self.on_evict)
            except RuntimeError:
                pass


class Mailboxes:
    """The live connections of one world (their own lock: publishing never waits for the world's)."""

    #: WebSocket connections one world accepts at once.
    LIMIT = 64

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._subscribers: set[Subscriber] = set()

    def __bool__(self) -> bool:
        return bool(self._subscribers)

    def __len__(self) -> int:
        return len(self._subscribers)

    def __contains__(self, sub: object) -> bool:
        return sub in self._subscribers

    def members(self) -> list[Subscriber]:
        with self._lock:
            return list(self._subscribers)

    def add(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        """A mailbox for a new connection (the stalest reader dropped if the world is full)."""
        sub = Subscriber(loop)
        with self._lock:
            victim = None
            if len(self._subscribers) >= self.LIMIT:
                victim = min(self._subscribers, key=lambda s: s.delivered_at)
                self._subscribers.discard(victim)
            self._subscribers.add(sub)
        if victim is not None:
            victim.evict()
        return sub

    def remove(self, sub: Subscriber) -> None:
        with self._lock:
            self._subscribers.discard(sub)

    def publish(self, state: dict[str, Any]) -> None:
        for sub in self.members():
            sub.offer(state)
