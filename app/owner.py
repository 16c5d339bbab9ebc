"""Each world has one owner, and every input goes through it.

REST handlers, WebSocket connections, the viser UI (whose callbacks run on viser's own threads) and the
real-time loop all call the owner, which holds the world's lock for the whole of an operation: no
request ever sees a half-updated world. Every command runs one way (:meth:`WorldOwner._command`): the
change under the lock, then what must be saved is marked, then the state after it is published.

The owner's other jobs are parts of their own: the live tutor and what its input means in each mode
(:mod:`app.tutoring`), the real-time thread (:mod:`app.clock`), the live connections
(:mod:`app.mailboxes`) and what waits to be saved (:mod:`app.batching`).
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable, Hashable, Iterable, Mapping
from typing import Any

from alex import Alex

from .batching import Pending
from .clock import Clock
from .history import History
from .limits import check_snapshot_size
from .mailboxes import GONE, Mailboxes, Subscriber
from .store import Batch, Store
from .tutoring import LiveTutor
from .worlds import MODES, World, WorldDone

__all__ = ["GONE", "RecordFull", "WorldOwner", "usable_learner"]
#: How long the flusher waits for a busy world before leaving it for the next flush.
COLLECT_WAIT_S = 0.1


class RecordFull(Exception):
    """The world's record holds as many steps as a world may keep: nothing more can be recorded (the API's
    409) until episodes are discarded or the world is deleted."""


def usable_learner(world: World, name: str, snapshot: Mapping[str, Any]) -> Alex:
    """The learner rebuilt from ``snapshot`` for ``world``'s learner ``name``, or ``ValueError`` naming why not.

    ``Alex.from_dict`` refuses a snapshot whose parts do not fit together; here the learner must also fit
    the world: its action space, and every action it holds, must be the world's; and it must not cost
    more than a world may (:mod:`app.limits`, checked before anything is built).
    """
    check_snapshot_size(snapshot, world.signals)
    learner = Alex.from_dict(snapshot)
    old = world.learners[name]
    if learner.action_space != old.action_space:
        raise ValueError(f"the snapshot's action space {learner.action_space!r} is not {name}'s {old.action_space!r}")
    # The actions table as the snapshot lists it (from_dict has read it, and refused what does not fit).
    actions = list(snapshot["actions"]) + ([learner.last_action] if learner.last_action is not None else [])
    for action in actions:
        try:
            world.check_action(name, action)
        except ValueError as e:
            raise ValueError(f"the learner it makes cannot act in this world: {e}") from None
    return learner


class WorldOwner:
    """The single owner of one world (see the module docstring)."""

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
        self.tutor = LiveTutor(world.rest)
        self.mailboxes = Mailboxes()
        self.pending = Pending(world.id, next_seq)
        #: What steps it in real time (its registry's, shared by every world; or one of its own).
        self.clock = clock if clock is not None else Clock()
        self._own_clock = clock is None
        self.ticks = 0
        self._part = 0
        self._running = False
        #: The episode the next record belongs to (:meth:`end_episode`), and whether it has one yet.
        self.episode = 0
        self._episode_used = False
        #: Minute by minute, what was taught and done (the UI's charts; :mod:`app.history`).
        self.history = History()

    # -- reading ----------------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        with self.lock:
            return {**self.world.state(), "paused": self.paused, "rate": self.rate,
                    "tutor": self.tutor.who(), "waiting": self.waiting, "episode": self.episode}

    def live_state(self, state: dict[str, Any] | None = None) -> dict[str, Any]:
        """The state (``state``, just built, or now) with the world's drawing (what moves:
        :meth:`app.worlds.World.drawing`), as live connections and the UI show it; the REST answers
        leave it out (it was most of their bytes)."""
        with self.lock:
            return {**(state if state is not None else self.state()), "drawing": self.world.drawing()}

    def history_rows(self) -> list[dict[str, Any]]:
        """The world's minutes (:mod:`app.history`), copied."""
        with self.lock:
            return [dict(r) for r in self.history.rows()]

    def learner(self, name: str) -> Alex:
        """The named learner (``KeyError`` if the world has none of that name); use under :attr:`lock`."""
        return self.world.learners[name]

    # -- commands ---------------------------------------------------------------------------------------

    def _command(self, change: Callable[[], None], *, saves: bool = True, teaches: bool = False) -> dict[str, Any]:
        """The one way a command runs: ``change()`` under the world's lock (a ``ValueError`` or
        ``WorldDone`` it raises leaves the world as it was), then what must be saved is marked
        (``saves``: the world's mode, steps, simulation; ``teaches``: its learners too), and the state
        after it is published to every live connection and returned."""
        with self.lock:
            change()
            self.pending.mark(saves=saves, teaches=teaches)
            state = self.state()
            live = self.live_state(state) if self.mailboxes else None
        if live is not None:
            self.mailboxes.publish(live)
        return state

    def step(self, steps: int, tutor: Mapping[str, Any] | None) -> dict[str, Any]:
        """``steps`` decision cycles with the same tutor input; ``ValueError`` / ``WorldDone`` change nothing."""

        def run() -> None:
            checked = self.world.check_tutor(tutor)
            if self.world.done:
                raise WorldDone(f"world {self.world.id} is done: reset it to go on")
            self._room_for(steps)
            self._end_partial_period()
            for _ in range(steps):
                if self.world.done:
                    break
                self._record(self.world.step(checked))

        return self._command(run, saves=False)  # each record marks what it changed

    def set_mode(self, mode: str) -> dict[str, Any]:
        """How a live tutor's input counts (``demonstration`` or ``autonomy``)."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, not {mode!r}")
        return self._command(lambda: setattr(self.world, "mode", mode))

    def reset(self) -> dict[str, Any]:
        """The world at its start; the learners keep what they learned."""

        def run() -> None:
            # A real-time period begun has its decision recorded: it counts as a step, or the next decision
            # would be recorded under the same step number.
            self._end_partial_period()
            self.world.reset()
            self.history.reset()
            self.end_episode()

        return self._command(run)

    #: Bounds of a real-time world's decisions per second (the UI's speed control).
    MIN_RATE, MAX_RATE = 0.1, 200.0

    def set_rate(self, rate: float) -> dict[str, Any]:
        """The simulation speed of a real-time world, in decisions per second."""
        if not self.MIN_RATE <= rate <= self.MAX_RATE:
            raise ValueError(f"rate must be in [{self.MIN_RATE}, {self.MAX_RATE}] decisions per second, not {rate!r}")
        return self._command(lambda: setattr(self, "rate", float(rate)), saves=False)

    def where(self) -> tuple[float, float]:
        """Where the world is now, in its drawing's units (for the UI's trail)."""
        with self.lock:
            return self.world.where()

    def marks(self) -> list[tuple[float, float]]:
        """Where Context agents were created (for the UI)."""
        with self.lock:
            return list(self.world.creations)

    def set_paused(self, paused: bool) -> dict[str, Any]:
        """Pause or resume a real-time world; a pause ends the episode."""

        def run() -> None:
            if not paused and self.paused and self.world.realtime:
                self._room_for(1)
            if paused and not self.paused:
                self.end_episode()
            self.paused = bool(paused)

        return self._command(run)

    # -- episodes ---------------------------------------------------------------------------------------

    def end_episode(self) -> None:
        """The records from now on belong to a new episode (a reset or a pause ends one; LeRobot's
        recording loop: a stretch of teaching to keep or to discard as a whole). Under :attr:`lock`."""
        if self._episode_used:
            self.episode += 1
            self._episode_used = False
            self.pending.mark()

    def episodes(self) -> list[dict[str, Any]]:
        """The world's recorded episodes (:meth:`app.store.Store.episodes`), the current one marked;
        boxes (or whatever the kind tallies) are counted from its first to its last record."""
        if self.store is None:
            return []
        self.flush()
        with self.lock:
            current = self.episode
        rate = self.world.rate  # the world's own time (the speed slider only shows it faster or slower)
        out = []
        for e in self.store.episodes(self.world.id):
            first, last = e.pop("tally_first"), e.pop("tally_last")
            out.append({**e, "current": e["episode"] == current,
                        "seconds": round(e["steps"] / rate, 3) if self.world.realtime else None,
                        "tally": {k: last[k] - first.get(k, 0) for k in last}})
        return out

    def discard(self, episode: int) -> dict[str, Any]:
        """Remove an episode from the record and rebuild every learner from the rest (a replay);
        ``KeyError`` if the record has no such episode (nothing changes)."""
        if self.store is None:
            raise KeyError(f"world {self.world.id} keeps no record (the server runs without a database)")
        with self.store.flushing(), self.lock:
            self.flush()  # the episode's records still pending go first, to be removed with the rest
            removed = self.store.discard(self.world.id, episode)
            if not removed:
                raise KeyError(f"world {self.world.id} has no episode {episode}")
            self.records -= removed
            if episode == self.episode:  # what comes next is not the discarded episode's
                self.end_episode()
        return self.replay()

    def forget(self, name: str | None = None) -> dict[str, Any]:
        """Fresh learners (all, or ``name``) in place of the world's: everything learned is gone, the
        record stays (a replay brings it back)."""

        def run() -> None:
            names = list(self.world.learner_names) if name is None else [name]
            for n in names:
                self.world.put_learner(n, self.world.learners[n].clone())
            self.world.creations.clear()

        return self._command(run, teaches=True)

    def replace_learner(self, name: str, snapshot: Mapping[str, Any]) -> dict[str, Any]:
        """Put a learner rebuilt from ``snapshot`` in place of ``name`` (``ValueError``: nothing changes)."""

        def run() -> None:
            self.world.put_learner(name, usable_learner(self.world, name, snapshot))

        return self._command(run, teaches=True)

    def replay(self, name: str | None = None) -> dict[str, Any]:
        """Feed the whole recorded demonstration to fresh learners (all, or ``name``) and keep them.

        The record is read in two parts so that no lock is held while most of it is learned: first,
        with no lock at all, what the database holds (the other worlds go on being saved, and this one
        goes on running); then, holding off the flusher and this world for a moment, the records that
        came since. The fresh learners replace the world's at the end, as one change.
        """
        with self.lock:
            names = list(self.world.learner_names) if name is None else [name]
            fresh = {n: self.world.learners[n].clone() for n in names}
        done = 0
        if self.store is not None:
            self.flush()
            done = self._learn(fresh, self.store.records(self.world.id))
        def catch_up() -> None:
            if self.store is not None:
                self.flush()
                self._learn(fresh, self.store.records(self.world.id, after=done))
            for n, learner in fresh.items():
                self.world.put_learner(n, learner)

        # The store's flush lock first: the flusher takes it and then each world's lock.
        with self.store.flushing() if self.store is not None else contextlib.nullcontext():
            return self._command(catch_up, teaches=True)

    @staticmethod
    def _learn(learners: dict[str, Alex], records: Iterable[dict[str, Any]], after: int = 0) -> int:
        """Every record as a decision cycle of each learner; returns the ``seq`` after the last read."""
        for record in records:
            obs, tutor = record["observations"], record["tutor"]
            for name, learner in learners.items():
                learner.step(obs, tutor.get(name))
            after = record["seq"] + 1
        return after

    def live_input(self, tutor: Mapping[str, Any] | None, who: str = "api", source: str | None = None) -> bool:
        """What connection ``who`` holds now (``None``: nothing): checked (``ValueError``), then kept if
        ``who`` is the world's tutor; ``False`` if another connection tutors (:mod:`app.tutoring`)."""
        return self.tutor.give(self.world.check_tutor(tutor) if tutor is not None else None, who, source)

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

    # -- the real-time loop -----------------------------------------------------------------------------

    def tick(self, wait: bool = True) -> bool:
        """One real-time part of a decision period (nothing while paused or done); ``False`` if the world
        was busy and ``wait`` was not asked (the clock does not wait: it comes back). The clock's ticks
        (``wait=False``) stop with :meth:`stop`.

        The learners decide at the first part of each period. A live tutor's command drives the
        simulation at every part, so it takes effect within one part (50 ms in the arena), and it is
        the tutor's action at the next decision.
        """
        if not self.lock.acquire(blocking=wait):
            return False
        try:
            w = self.world
            if not wait and not self._running:
                return True
            self.ticks += 1  # the ticks it was given, paused and done ones too: the clock's service
            if self.paused or w.done:
                return True
            live = self.live_tutor()
            # In demonstration with nobody at the controls, the world waits for its tutor (:attr:`waiting`).
            if self._part == 0 and self.max_records is not None and self.records >= self.max_records:
                self.paused = True  # its record is full: it stops, as a pause, rather than forget what it does
                self.end_episode()
                self.pending.mark()
            elif not (self._part == 0 and live is None and w.mode == "demonstration"):
                if self._part == 0:
                    self._record(w.decide(w.check_tutor(live)))
                command = dict(w.actions)
                if live is not None:
                    command.update({k: v for k, v in live.items() if v is not None})
                w.advance(command, w.PARTS)
                self._part += 1
                if self._part == w.PARTS:
                    w.finish()
                    self._part = 0
            # Built only for someone to see it: a world nobody watches does not pay for its state.
            state = self.live_state() if self.mailboxes else None
        finally:
            self.lock.release()
        if state is not None:
            self.mailboxes.publish(state)
        return True

    def _end_partial_period(self) -> None:
        """Before a whole step by hand on a real-time world: close the period its loop had begun."""
        if self._part:
            self.world.finish()
            self._part = 0

    def start(self) -> None:
        """Have the clock step the world at :attr:`rate` (``PARTS`` ticks a period), if it is a real-time world."""
        if self.world.realtime:
            self._running = True
            self.clock.add(self, lambda: self.tick(wait=False), lambda: 1.0 / (self.rate * self.world.PARTS))

    def stop(self) -> None:
        """Stop the loop; the live connections are told the world is gone (they close). The last flush
        then saves the learners whatever they did (a clean stop loses nothing)."""
        self.mailboxes.publish(GONE)
        self.clock.remove(self)
        with self.lock:  # a tick under way ends first; none starts after
            self._running = False
            self.pending.closing()
        if self._own_clock:
            self.clock.stop()
        if self.world.devices is not None:
            self.world.devices.close()

    # -- live state -------------------------------------------------------------------------------------

    #: WebSocket connections one world accepts at once (past it, the stalest reader is dropped).
    MAX_SUBSCRIBERS = Mailboxes.LIMIT

    def subscribe(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        """A mailbox for a new WebSocket, with the state now in it (:mod:`app.mailboxes`)."""
        sub = self.mailboxes.add(loop)
        sub.offer(self.live_state())
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        self.mailboxes.remove(sub)

    # -- persistence ------------------------------------------------------------------------------------

    def _room_for(self, steps: int) -> None:
        """``RecordFull`` if the record cannot take ``steps`` more (under :attr:`lock`)."""
        if self.max_records is not None and self.records + steps > self.max_records:
            raise RecordFull(f"world {self.world.id}'s record holds {self.records} steps and may hold "
                             f"{self.max_records} (ALEX_MAX_RECORDS): discard episodes, or delete the world, to "
                             f"record {steps} more")

    def _record(self, record: dict[str, Any]) -> None:
        self.records += 1
        record["episode"] = self.episode
        self._episode_used = True
        self.pending.record(record, self.world)
        self.history.add(record, self.world.rate, {n: a.agent_count for n, a in self.world.learners.items()})

    def collect(self) -> Batch:
        """The batch of new records and, if anything changed, the state to save (for the store;
        :mod:`app.batching` says what goes when).

        A world busy for more than :data:`COLLECT_WAIT_S` (a long replay, a big policy map) gives an
        empty batch: it is saved at the next flush, and the other worlds are not held up meanwhile.
        """
        if not self.lock.acquire(timeout=COLLECT_WAIT_S):
            return Batch(self.world.id, self.pending.seq, [])
        try:
            return self.pending.batch(self.world, in_period=bool(self._part), paused=self.paused,
                                      episode=self.episode)
        finally:
            self.lock.release()

    def requeue(self, batch: Batch) -> None:
        """A batch the store could not write comes back, to go with the next one (nothing is lost)."""
        with self.lock:
            self.pending.requeue(batch)

    def flush(self) -> None:
        """Write what is pending now (before reading the record)."""
        if self.store is not None:
            self.store.flush(lambda: [self.collect()], lambda b: self.requeue(b))

    def restore(self, mode: str, steps: int, env: Mapping[str, Any] | None,
                snapshots: Mapping[str, Mapping[str, Any]]) -> None:
        """Put back what the store kept (at start-up)."""
        w = self.world
        w.mode = mode
        w.steps = steps
        for name, snap in snapshots.items():
            if name in w.learners and w.devices is None:  # a device keeps its own, newer, in its own file
                w.learners[name] = Alex.from_dict(snap)
        if env is not None:
            self.paused = bool(env.get("paused", False))
            # The episode under way goes on after a restart (a database from before episodes: all one).
            self.episode = int(env.get("episode", 0))
            self._episode_used = True
            w.restore_env(env)
