"""Each world has one owner, and every input goes through it.

REST handlers, WebSocket connections, the viser UI (whose callbacks run on viser's own threads) and the
real-time loop all call the owner, which holds the world's lock for the whole of an operation: no
request ever sees a half-updated world. Every command runs one way (:meth:`WorldOwner._command`): the
change under the lock, then what must be saved is marked, then the state after it is published.

The owner's jobs are parts of their own, each a class a reader can hold in mind: its commands
(:mod:`app.ownership.commands`), its record and persistence (:mod:`app.ownership.recording`), its
real-time loop (:mod:`app.ownership.realtime`, on the clock of :mod:`app.ownership.clock`), the live tutor
and what its input means in each mode (:mod:`app.ownership.tutoring`), the live connections
(:mod:`app.ownership.mailboxes`) and what waits to be saved (:mod:`app.ownership.batching`). This module
puts them together: the state they share, what is read of the world, and the live tutor's and
connections' entries.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Hashable, Mapping
from typing import Any, TypeVar

from ..store import Store
from ..worlds.learners import Learner
from ..worlds.world import World
from .batching import Pending
from .clock import Clock
from .commands import Commands, usable_learner
from .history import History
from .mailboxes import GONE, Mailboxes, Subscriber
from .realtime import RealTime
from .recording import COLLECT_WAIT_S, RecordFull, Recording
from .reaction import Frames, ReactionEstimate
from .tutoring import LiveTutor, Seen

__all__ = ["COLLECT_WAIT_S", "GONE", "RecordFull", "WorldOwner", "usable_learner"]
T = TypeVar("T")


class WorldOwner(Commands, Recording, RealTime):
    """The single owner of one world (see the module docstring): its state, its live tutor and live
    connections here; its commands (:class:`.commands.Commands`), its record
    (:class:`.recording.Recording`) and its real-time loop (:class:`.realtime.RealTime`) are parts of
    their own."""

    def __init__(self, world: World, store: Store | None, next_seq: int = 0, rate: float | None = None,
                 clock: Clock | None = None, max_records: int | None = None, records: int = 0) -> None:
        self.world = world
        #: The steps its record may hold (``None``: no bound), and holds (what waits to be written too).
        self.max_records = max_records
        self.records = records
        self.store = store
        self.lock = threading.RLock()
        self.rate = rate or world.rate
        self.paused = False
        #: Paused at start-up because it was left in autonomy (:meth:`restore`): it would have driven by
        #: itself with nobody watching. Said in its state until someone resumes it.
        self.paused_after_restart = False
        #: What steps it in real time (its registry's, shared by every world; or one of its own), and
        #: the time everything of the world reads (:meth:`app.ownership.clock.Clock.now`).
        self.clock = clock if clock is not None else Clock(threads=1)
        self._own_clock = clock is None
        self.tutor = LiveTutor(world.rest, now=self.clock.now)
        #: A real-time world's recent frames, and per live tutor how late it answers them
        #: (:mod:`app.ownership.reaction`): a live command is learnt with the frame it answered.
        self.frames = Frames()
        self.reactions: dict[str, ReactionEstimate] = {}
        self.mailboxes = Mailboxes()
        self.pending = Pending(world.id, next_seq, now=self.clock.now)
        self._saving = threading.Lock()
        self.ticks = 0
        #: Commands run so far: a decision waited for outside the lock is dropped if one ran meanwhile.
        self.changes = 0
        self._part = 0
        #: The ``seq`` of the record of the real-time decision whose period is under way (completed with
        #: what the simulation gave when the period ends), or ``None``.
        self._open_seq: int | None = None
        self._running = False
        #: The episode the next record belongs to (:meth:`end_episode`), and whether it has one yet.
        self.episode = 0
        self._episode_used = False
        #: Minute by minute, what was taught and done (the UI's charts; :mod:`app.ownership.history`).
        self.history = History()

    # -- reading ----------------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        with self.lock:
            return {**self.world.state(), "paused": self.paused, "paused_after_restart": self.paused_after_restart,
                    "rate": self.rate,
                    "tutor": self.tutor.who(), "waiting": self.waiting, "episode": self.episode}

    def live_state(self, state: dict[str, Any] | None = None) -> dict[str, Any]:
        """The state (``state``, just built, or now) with the world's drawing (what moves:
        :meth:`app.worlds.World.drawing`), as live connections and the UI show it; the REST answers
        leave it out (it was most of their bytes)."""
        with self.lock:
            return {**(state if state is not None else self.state()), "drawing": self.world.drawing()}

    def history_rows(self) -> list[dict[str, Any]]:
        """The world's minutes (:mod:`app.ownership.history`), copied."""
        with self.lock:
            return [dict(r) for r in self.history.rows()]

    def learner(self, name: str) -> Learner:
        """The named learner (``KeyError`` if the world has none of that name); use under :attr:`lock`."""
        return self.world.learners[name]

    def read(self, what: Callable[[World], T]) -> T:
        """``what(world)`` under the world's lock: what a route or the UI copies of it, never holding the
        lock itself."""
        with self.lock:
            return what(self.world)

    def read_learner(self, name: str, what: Callable[[Learner], T]) -> T:
        """``what(learner)`` of the learner ``name`` under the world's lock (``KeyError``: none of that name)."""
        return self.read(lambda world: what(world.learners[name]))

    def live_input(self, tutor: Mapping[str, Any] | None, who: str = "api", source: str | None = None,
                   seen: Seen | None = None) -> bool:
        """What connection ``who`` holds now (``None``: nothing) and what its page had drawn (``seen``):
        checked (``ValueError``), then kept if ``who`` is the world's tutor; ``False`` if another connection
        tutors (:mod:`app.ownership.tutoring`)."""
        return self.tutor.give(self.world.check_tutor(tutor) if tutor is not None else None, who, source, seen)

    def take_controls(self, who: str) -> None:
        """Connection ``who`` tutors from now on, whoever did before."""
        self.tutor.take(who)

    def leave_controls(self, who: str) -> None:
        """Connection ``who`` is gone: if it tutored, the controls are free (and the tutor idle)."""
        self.tutor.leave(who)

    def live_tutor(self) -> dict[str, Hashable | None] | None:
        """The tutor's action for a real-time tick (``None``: hands off, an idle tutor)."""
        return self.tutor.action()

    @property
    def waiting(self) -> bool:
        """A real-time world in demonstration with nobody holding a control waits for its tutor: hands off
        is no demonstration, and ALEX does not drive where it is being shown what to do."""
        return self.world.realtime and self.world.mode == "demonstration" and self.tutor.latest() is None

    # -- live state -------------------------------------------------------------------------------------

    #: WebSocket connections one world accepts at once (past it, the stalest reader is dropped).
    MAX_SUBSCRIBERS = Mailboxes.LIMIT

    def subscribe(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        """A mailbox for a new WebSocket, with the state now in it (:mod:`app.ownership.mailboxes`)."""
        sub = self.mailboxes.add(loop)
        sub.offer(self.live_state())
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        self.mailboxes.remove(sub)

