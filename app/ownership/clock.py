"""The real-time worlds' clock: a few threads step every real-time world of a server, each at its own pace.

The worlds wait in a heap by the time of their next tick; a thread sleeps until the first is due, ticks
it, and puts it back at its next time (its period read at every tick: the speed may change). A few
threads, not one per world and not one for all: a hundred worlds ticking 20 times a second are 2000
wake-ups a second, and a thread per world spends more time handing the interpreter's lock over than
ticking; but one thread alone is idle whenever a tick waits for that lock, and the arena's physics
(pymunk, through cffi) gives the lock up at every call into its C library: with one other busy thread
an arena tick took 36 ms instead of 0.17. With :data:`THREADS` threads a tick waiting for the lock does
not hold up the others (measured, 60 taught worlds under load: every arena within 2% of its rate with
4 threads, 0.89 with 2, 0.87 with 1).

A world whose lock is held by a long command (a replay, a request of 1000 steps) is not waited for: its
tick is skipped, and it is looked at again a period later, so one busy world never holds up the others.
A world that falls more than a period behind starts again from now instead of rushing to catch up.

**Time you can drive.** Everything of a world that reads the time (the live tutor's hold, what waits to
be saved, the real-time ticks) reads it from its clock (:meth:`Clock.now`). A clock made with
``manual=True`` starts no thread and does not follow the wall: its time moves only when
:meth:`Clock.advance` is called, which runs every tick due meanwhile, in order, in the caller's thread.
Tests drive worlds that way instead of sleeping: a second of a 20 Hz world is exactly 20 ticks.

**Priority.** Scripted work (a REST tutor's changes) gives way to the clock: while the clock is late by
more than :data:`LATE_S`, :meth:`Clock.give_way` lets such a request wait before it starts, a moment at a
time (at most :data:`GIVE_WAY_S`, and holding no world's lock), so that closed-loop scripted tutors,
which would take every cycle the interpreter has, cannot make the real-time worlds miss their rate.
"""

from __future__ import annotations

import collections
import heapq
import itertools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

#: The clock's threads (see the module docstring).
THREADS = 4
#: How many recent ticks' lateness :meth:`Clock.lateness` summarises.
LATENESS_KEPT = 20000
#: How late the clock may run before scripted requests give way to it.
LATE_S = 0.005
#: The longest a scripted step waits for the clock.
GIVE_WAY_S = 0.05


#: A tick that found its world busy is tried again this much later (its schedule kept).
RETRY_S = 0.002


@dataclass
class _Entry:
    at: float  # when to try next
    seq: int
    due: float  # when its next tick is scheduled
    tick: Callable[[], bool]
    period: Callable[[], float]
    cancelled: bool = False


class Clock:
    """Ticks its worlds, each every ``period()`` seconds, from :meth:`add` until :meth:`remove`.

    ``tick()`` returns ``False`` when it could not run now (its world busy for a moment): it is tried
    again :data:`RETRY_S` later, its schedule kept; busy for longer than a period, it starts again from
    then.
    """

    def __init__(self, threads: int = THREADS, manual: bool = False) -> None:
        self.threads = threads
        #: Driven by :meth:`advance` (no threads, no wall clock); its time now.
        self.manual = manual
        self._now = 0.0
        #: ``(at, seq, entry)``: plain tuples compare in C (a dataclass's ``__lt__`` was 4% of a busy tick).
        self._heap: list[tuple[float, int, _Entry]] = []
        self._entries: dict[object, _Entry] = {}
        self._seq = itertools.count()
        self._cond = threading.Condition()
        self._stopping = False
        self._workers: list[threading.Thread] = []
        #: How late the last tick ran (seconds); what :meth:`give_way` reads.
        self.late = 0.0
        self._lateness: collections.deque[float] = collections.deque(maxlen=LATENESS_KEPT)
        #: Ticks that found their world busy (tried again) and ticks given up (more than a period behind).
        self.retried = 0
        self.dropped = 0

    def now(self) -> float:
        """Seconds on this clock: the wall's monotonic time, or a manual clock's own."""
        return self._now if self.manual else time.monotonic()

    def advance(self, seconds: float) -> None:
        """A manual clock: ``seconds`` pass, and every tick due meanwhile runs, in order, in this thread."""
        if not self.manual:
            raise RuntimeError("only a manual clock (Clock(manual=True)) is advanced by hand")
        if seconds < 0:
            raise ValueError(f"time does not go back: {seconds!r} s")
        until = self._now + seconds
        while True:
            with self._cond:
                while self._heap and self._heap[0][2].cancelled:
                    heapq.heappop(self._heap)
                if not self._heap or self._heap[0][0] > until:
                    break
                entry = heapq.heappop(self._heap)[2]
                self._now = max(self._now, entry.at)
            self._serve(entry, self._now)
        self._now = until

    def add(self, key: object, tick: Callable[[], bool], period: Callable[[], float]) -> None:
        with self._cond:
            if key in self._entries:
                return
            now = self.now()
            entry = _Entry(now, next(self._seq), now, tick, period)
            self._entries[key] = entry
            heapq.heappush(self._heap, (entry.at, entry.seq, entry))
            if not self._workers and not self.manual:
                self._workers = [threading.Thread(target=self._run, name=f"alex-clock-{i}", daemon=True)
                                 for i in range(self.threads)]
                for t in self._workers:
                    t.start()
            self._cond.notify()

    def remove(self, key: object) -> None:
        """No tick of ``key`` starts after this returns (one under way may still be ending: its owner's
        lock tells)."""
        with self._cond:
            entry = self._entries.pop(key, None)
            if entry is not None:
                entry.cancelled = True

    def stop(self) -> None:
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        for t in self._workers:
            t.join()
        self._workers = []

    def lateness(self) -> dict[str, float]:
        """How late the recent ticks ran after their due time, in milliseconds (p50, p99, max)."""
        with self._cond:
            late = sorted(self._lateness)
        if not late:
            return {"p50": 0.0, "p99": 0.0, "max": 0.0}
        at = lambda q: late[min(len(late) - 1, int(q * len(late)))] * 1e3  # noqa: E731
        return {"p50": at(0.5), "p99": at(0.99), "max": late[-1] * 1e3}

    def give_way(self) -> None:
        """For scripted work: wait while the clock is late (at most :data:`GIVE_WAY_S`)."""
        if self.manual or self.late <= LATE_S or not self._workers:
            return
        until = time.monotonic() + GIVE_WAY_S
        while self.late > LATE_S and time.monotonic() < until:
            time.sleep(0.001)

    def _next(self) -> _Entry | None:
        """The next entry due, once it is due (``None``: stopping)."""
        with self._cond:
            while not self._stopping:
                while self._heap and self._heap[0][2].cancelled:
                    heapq.heappop(self._heap)
                if not self._heap:
                    self.late = 0.0
                    self._cond.wait()
                    continue
                delay = self._heap[0][0] - time.monotonic()
                if delay > 0:
                    self.late = 0.0
                    self._cond.wait(delay)
                    continue
                return heapq.heappop(self._heap)[2]
        return None

    def _run(self) -> None:
        while (entry := self._next()) is not None:
            self._serve(entry, time.monotonic())

    def _serve(self, entry: _Entry, now: float) -> None:
        """Tick ``entry`` (due by ``now``) and put it back at its next time."""
        period = entry.period()
        late = None
        if entry.tick():
            late = self.late = now - entry.due  # (a busy world is not the clock being late)
            entry.due += period
            entry.at = entry.due  # behind, but within a period: due again at once
        else:
            self.retried += 1
            entry.at = now + RETRY_S
        if entry.due < now - period:  # fell far behind (a long command): do not rush to catch up
            self.dropped += int((now - entry.due) / period)
            entry.due = entry.at = max(entry.at, now)
        entry.seq = next(self._seq)
        with self._cond:  # (the lateness too: lateness() reads it under this lock, while others tick)
            if late is not None:
                self._lateness.append(late)
            if not entry.cancelled:
                heapq.heappush(self._heap, (entry.at, entry.seq, entry))
