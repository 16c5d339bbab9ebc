"""The owner's real-time loop: what a tick of the clock does to a world.

A part of :class:`app.ownership.owner.WorldOwner`: it uses the owner's ``world``, ``lock``, ``clock``,
``rate``, ``paused``, ``changes``, ``mailboxes``, the live tutor (:meth:`live_tutor`) and the record
(:meth:`_record`, :meth:`end_episode`: :mod:`.recording`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable, Mapping
from typing import TYPE_CHECKING, Any

from ..worlds.learners import Asked
from ..worlds.world import Amount
from .mailboxes import GONE
from .reaction import CANDIDATES_MS, DEFAULT_MS, Frame, Frames, ReactionEstimate

if TYPE_CHECKING:
    from ..worlds.step import Step
    from .tutoring import LiveTutor
    from ..worlds.world import World
    from .batching import Pending
    from .clock import Clock
    from .mailboxes import Mailboxes


class RealTime:
    """The world stepped by its clock, a part of a decision period at each tick."""

    # What it uses of its owner (:class:`app.ownership.owner.WorldOwner`) and its other parts.
    world: World
    lock: threading.RLock
    clock: Clock
    _own_clock: bool
    rate: float
    paused: bool
    changes: int
    episode: int
    ticks: int
    _part: int
    _running: bool
    records: int
    max_records: int | None
    pending: Pending
    mailboxes: Mailboxes
    live_state: Callable[..., dict[str, Any]]
    live_tutor: Callable[[], dict[str, Hashable | None] | None]
    _record: Callable[[Step], int]
    _open_seq: int | None
    end_episode: Callable[[], None]
    tutor: LiveTutor
    frames: Frames
    reactions: dict[str, ReactionEstimate]
    #: Live tutors whose reaction times a world keeps (the latest).
    TUTORS_KEPT = 8

    def tick(self, wait: bool = True, by_clock: bool = False) -> bool:
        """One real-time part of a decision period (nothing while paused or done); ``False`` if the world
        was busy and ``wait`` was not asked (the clock's threads do not wait: they come back; a manual
        clock, driven by a test, waits). The clock's ticks (``by_clock``) stop with :meth:`stop`.

        The learners decide at the first part of each period. A live tutor's command drives the
        simulation at every part, so it takes effect within one part (50 ms in the arena), and it is
        the tutor's action at the next decision. Learners on devices are waited for with the world's
        lock let go (:mod:`app.worlds.learners`): meanwhile the world is read and commanded as usual, and a
        command run in that time (a reset, a step by hand) makes the decision void: it is dropped.
        """
        if not self.lock.acquire(blocking=wait):
            return False
        try:
            if by_clock and not self._running:
                return True
            waiting = self._tick_begin()
            state = self.live_state() if waiting is None and self.mailboxes else None
        finally:
            self.lock.release()
        if waiting is not None:
            asked, live, changes = waiting
            asked.wait()  # the devices' round trip, outside the lock
            with self.lock:
                if (self._running or not by_clock) and changes == self.changes and not self.paused and not self.world.done:
                    self._tick_end(asked, live)
                state = self.live_state() if self.mailboxes else None
        if state is not None:
            self.mailboxes.publish(state)
        return True

    def _tick_begin(self) -> tuple[Asked, dict[str, Hashable | None] | None, int] | None:
        """Under the lock: the tick's work; or, where the learners must be waited for, the decision asked,
        the live tutor's input and the count of commands run then (to end it with :meth:`_tick_end`)."""
        w = self.world
        self.ticks += 1  # the ticks it was given, paused and done ones too: the clock's service
        if self.paused or w.done:
            return None
        live = self.live_tutor()
        if self._part == 0 and self.max_records is not None and self.records >= self.max_records:
            self.paused = True  # its record is full: it stops, as a pause, rather than forget what it does
            self.end_episode()
            self.pending.mark()
        elif self._part == 0 and live is None and w.mode == "demonstration":
            pass  # nobody at the controls in demonstration: the world waits for its tutor (:attr:`waiting`)
        elif self._part == 0:
            frame = None if live is None else self._answered(live)
            asked = w.ask(w.check_tutor(live), *((frame.step, frame.observations) if frame else (None, None)))
            if asked.waits:
                return asked, live, self.changes
            self._tick_end(asked, live)
        else:
            self._drive(live)
        self._keep_frame()
        return None

    def _tick_end(self, asked: Asked, live: Mapping[str, Hashable | None] | None) -> None:
        """Under the lock: the decision ``asked`` recorded, and the period's first part driven (its record
        is completed with what the simulation gave when the period is over: :meth:`_finish_period`)."""
        self._open_seq = self._record(self.world.decided(asked, self.episode))
        self._drive(live)
        self._keep_frame()

    def _keep_frame(self) -> None:
        """Under the lock, after a tick: a new frame kept as the live pages are about to be shown it (the
        state's step, at its first showing, with the observations of the decision of that step)."""
        w = self.world
        if self.frames.last_step != w.steps:
            self.frames.add(w.steps, self.clock.now(), w.observations)

    def _answered(self, live: Mapping[str, Hashable | None]) -> Frame | None:
        """Under the lock: the frame the live tutor's command ``live`` answered (:mod:`app.ownership.reaction`;
        ``None``: its page did not say what it drew, or drew a frame no longer kept), with the reaction time
        its person set or the one estimated from its commands; the decision goes to that estimate too."""
        who, seen = self.tutor.seen()
        candidates = None if who is None else self.frames.answering(seen.step, seen.ms, CANDIDATES_MS)
        if who is None or candidates is None:
            return None
        estimate = self.reactions.pop(who, None) or ReactionEstimate(
            self.world.signals, {n: c.tolerance if isinstance(c, Amount) else 0.0 for n, c in self.world.controls.items()})
        self.reactions[who] = estimate  # the latest tutor last: the oldest are forgotten
        while len(self.reactions) > self.TUTORS_KEPT:
            del self.reactions[next(iter(self.reactions))]
        now = self.clock.now()
        estimate.add(now, live, candidates)
        reaction = seen.reaction_ms if seen.reaction_ms is not None else estimate.update(now)
        self.tutor.reaction_ms = DEFAULT_MS if reaction is None else reaction
        self.tutor.reaction_set = seen.reaction_ms is not None
        frame = self.frames.answered(seen.step, seen.ms, self.tutor.reaction_ms)
        return None if frame is None or frame.step == self.world.steps else frame  # its own: nothing to pair

    def _drive(self, live: Mapping[str, Hashable | None] | None) -> None:
        """One part of the period: the applied actions, with the live tutor's held controls over them."""
        w = self.world
        command = dict(w.actions)
        if live is not None:
            command.update({k: v for k, v in live.items() if v is not None})
        w.advance(command, w.PARTS)
        self._part += 1
        if self._part == w.PARTS:
            self._finish_period()

    def _finish_period(self) -> None:
        """The decision period is over: its record completed with its reward and whether it ended."""
        self._part = 0
        record = self.world.finish()
        if record is not None and self._open_seq is not None:
            self.pending.complete(self._open_seq, record)
        self._open_seq = None

    def _end_partial_period(self) -> None:
        """Before a whole step by hand, a reset or a stop of a real-time world: close the period its loop
        had begun (recorded as it went so far)."""
        if self._part:
            self._finish_period()

    def start(self) -> None:
        """Have the clock step the world at :attr:`rate` (``PARTS`` ticks a period), if it is a real-time world."""
        if self.world.realtime:
            self._running = True
            self.clock.add(self, lambda: self.tick(wait=self.clock.manual, by_clock=True),
                           lambda: 1.0 / (self.rate * self.world.PARTS))

    def stop(self) -> None:
        """Stop the loop; the live connections are told the world is gone (they close). The last flush
        then saves the learners whatever they did (a clean stop loses nothing)."""
        self.mailboxes.publish(GONE)
        self.clock.remove(self)
        with self.lock:  # a tick under way ends first; none starts after
            self._running = False
            self._end_partial_period()  # the decision under way is recorded: a clean stop loses nothing
            self.pending.closing()
        if self._own_clock:
            self.clock.stop()
        self.world.team.close()

