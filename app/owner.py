"""Each world has one owner, and every input goes through it.

REST handlers, WebSocket connections, the viser UI (whose callbacks run on viser's own threads) and the
real-time loop all call the owner, which holds the world's lock for the whole of an operation: no
request ever sees a half-updated world. A real-time world is stepped by the owner's own thread at the
world's rate; its tutor input is the latest live input (WebSocket or UI), which counts as idle once it
is :data:`IDLE_AFTER_S` old (a dropped connection never means "full speed for ever").
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import Callable, Hashable, Iterable, Mapping
from typing import Any

from alex import Alex

from .limits import check_snapshot_size
from .store import Batch, Store
from .worlds import MODES, WORLDS, World, WorldDone

IDLE_AFTER_S = 0.5
COLLECT_WAIT_S = 0.1
#: A learner that only acted (nothing taught: its agents' counters, its step count and its memory of
#: stalls moved) is saved this often; one that was taught, at the next flush.
SNAPSHOT_EVERY_S = 10.0
#: What a live connection receives when its world is deleted.
GONE: dict[str, Any] = {"gone": True}
#: Decisions per second of a real-time world of each kind (each kind's own ``World.rate``).
RATES = {kind: cls.rate for kind, cls in WORLDS.items()}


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


class Subscriber:
    """A WebSocket's mailbox: the newest state, delivered on its event loop (older ones are dropped).

    :attr:`delivered_at` is when its connection last took a state (:meth:`delivered`): a client that
    never reads stops taking them, and is the first dropped when the world is full (:meth:`WorldOwner.subscribe`).
    """

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.queue: asyncio.Queue[dict[str, Any]] = asyncio.Queue(maxsize=1)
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

    def offer(self, state: dict[str, Any]) -> None:
        def put() -> None:
            if self.queue.full():
                self.queue.get_nowait()
            self.queue.put_nowait(state)

        try:
            self.loop.call_soon_threadsafe(put)
        except RuntimeError:  # the loop is closed: the connection is gone
            pass


class WorldOwner:
    """The single owner of one world (see the module docstring)."""

    def __init__(self, world: World, store: Store | None, next_seq: int = 0, rate: float | None = None) -> None:
        self.world = world
        self.store = store
        self.lock = threading.RLock()
        self.rate = rate or RATES[world.kind]
        self.paused = False
        self._live: dict[str, Hashable | None] | None = None
        self._live_at = -1e9
        self._pending: list[dict[str, Any]] = []
        self._seq = next_seq
        self._dirty = False
        #: A learner may have learned since the snapshots were last saved (a tutor acted, a learner was
        #: replaced); and decisions since then that changed only what a learner counts.
        self._taught = False
        self._acted = False
        self._saved_at = time.monotonic()
        self._subscribers: set[Subscriber] = set()
        self._io_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.ticks = 0
        self._part = 0

    # -- reading ----------------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        with self.lock:
            return {**self.world.state(), "paused": self.paused, "rate": self.rate}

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
            if saves:
                self._dirty = True
            if teaches:
                self._taught = True
            state = self.state()
        self._publish(state)
        return state

    def step(self, steps: int, tutor: Mapping[str, Any] | None) -> dict[str, Any]:
        """``steps`` decision cycles with the same tutor input; ``ValueError`` / ``WorldDone`` change nothing."""

        def run() -> None:
            checked = self.world.check_tutor(tutor)
            if self.world.done:
                raise WorldDone(f"world {self.world.id} is done: reset it to go on")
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

        return self._command(run)

    #: Bounds of a real-time world's decisions per second (the UI's speed control).
    MIN_RATE, MAX_RATE = 0.1, 200.0

    def set_rate(self, rate: float) -> dict[str, Any]:
        """The simulation speed of a real-time world, in decisions per second."""
        if not self.MIN_RATE <= rate <= self.MAX_RATE:
            raise ValueError(f"rate must be in [{self.MIN_RATE}, {self.MAX_RATE}] decisions per second, not {rate!r}")
        return self._command(lambda: setattr(self, "rate", float(rate)), saves=False)

    def marks(self) -> list[tuple[float, float]]:
        """Where Context agents were created (for the UI)."""
        with self.lock:
            return list(self.world.creations)

    def set_paused(self, paused: bool) -> dict[str, Any]:
        """Pause or resume a real-time world."""
        return self._command(lambda: setattr(self, "paused", bool(paused)))

    def replace_learner(self, name: str, snapshot: Mapping[str, Any]) -> dict[str, Any]:
        """Put a learner rebuilt from ``snapshot`` in place of ``name`` (``ValueError``: nothing changes)."""

        def run() -> None:
            self.world.learners[name] = usable_learner(self.world, name, snapshot)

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
            self.world.learners.update(fresh)

        # The store's flush lock first: the flusher takes it and then each world's lock.
        with self.store.flushing() if self.store is not None else contextlib.nullcontext():
            return self._command(catch_up, teaches=True)

    @staticmethod
    def _learn(learners: dict[str, Alex], records: Iterable[dict[str, Any]]) -> int:
        """Every record as a decision cycle of each learner; returns how many records were read."""
        n = 0
        for record in records:
            obs, tutor = record["observations"], record["tutor"]
            for name, learner in learners.items():
                learner.step(obs, tutor.get(name))
            n += 1
        return n

    def live_input(self, tutor: Mapping[str, Any] | None) -> None:
        """The live tutor's controls now (a WebSocket message or a UI event): checked, then kept."""
        checked = self.world.check_tutor(tutor) if tutor is not None else None
        with self._io_lock:  # not the world's lock: a WebSocket must never wait for a long operation
            self._live = checked
            self._live_at = time.monotonic()

    def live_tutor(self) -> dict[str, Hashable | None] | None:
        """The tutor's action for a real-time tick from the live input and the mode (``None``: idle)."""
        with self._io_lock:
            live, at = self._live, self._live_at
        if live is None or time.monotonic() - at > IDLE_AFTER_S:
            return None
        at_rest = all(v is None or v == self.world.rest[n] for n, v in live.items())
        if self.world.mode == "autonomy" and at_rest:
            return None
        # Demonstration: the input is the tutor's action even at rest; a correction gives every control.
        return {n: self.world.rest[n] if v is None else v for n, v in live.items()}

    # -- the real-time loop -----------------------------------------------------------------------------

    def tick(self) -> None:
        """One real-time part of a decision period (nothing while paused or done).

        The learners decide at the first part of each period. A live tutor's command drives the
        simulation at every part, so it takes effect within one part (50 ms in the arena), and it is
        the tutor's action at the next decision.
        """
        with self.lock:
            w = self.world
            if self.paused or w.done:
                return
            if self._part == 0:
                self._record(w.decide(w.check_tutor(self.live_tutor())))
            command = dict(w.actions)
            live = self.live_tutor()
            if live is not None:
                command.update({k: v for k, v in live.items() if v is not None})
            w.advance(command, w.PARTS)
            self._part += 1
            if self._part == w.PARTS:
                w.finish()
                self._part = 0
            self.ticks += 1
            # Built only for someone to see it: a world nobody watches does not pay for its state.
            state = self.state() if self._subscribers else None
        if state is not None:
            self._publish(state)

    def _end_partial_period(self) -> None:
        """Before a whole step by hand on a real-time world: close the period its loop had begun."""
        if self._part:
            self.world.finish()
            self._part = 0

    def start(self) -> None:
        """Step the world at :attr:`rate` in a thread of its own, if it is a real-time world."""
        if not self.world.realtime or self._thread is not None:
            return

        def loop() -> None:
            next_at = time.monotonic()
            while not self._stop.is_set():
                period = 1.0 / (self.rate * self.world.PARTS)  # read at every tick: the speed may change
                next_at += period
                self.tick()
                delay = next_at - time.monotonic()
                if delay < -period:  # fell far behind (a long request held the lock): do not rush to catch up
                    next_at = time.monotonic()
                elif delay > 0:
                    self._stop.wait(delay)

        self._thread = threading.Thread(target=loop, name=f"world-{self.world.id}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the loop; the live connections are told the world is gone (they close). The last flush
        then saves the learners whatever they did (a clean stop loses nothing)."""
        self._publish(GONE)
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        with self.lock:
            self._taught = self._taught or self._acted

    # -- live state -------------------------------------------------------------------------------------

    #: WebSocket connections one world accepts at once.
    MAX_SUBSCRIBERS = 64

    def subscribe(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        """A mailbox for a new WebSocket, with the state now in it.

        Past :attr:`MAX_SUBSCRIBERS` the connection that has gone longest without taking a state is
        dropped to make room: clients that connect and never read can fill a world, but never lock a
        tutor out of it (64 such clients used to, for 40-45 s).
        """
        sub = Subscriber(loop)
        with self._io_lock:
            victim = None
            if len(self._subscribers) >= self.MAX_SUBSCRIBERS:
                victim = min(self._subscribers, key=lambda s: s.delivered_at)
                self._subscribers.discard(victim)
            self._subscribers.add(sub)
        if victim is not None:
            victim.evict()
        sub.offer(self.state())
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        with self._io_lock:
            self._subscribers.discard(sub)

    def _publish(self, state: dict[str, Any]) -> None:
        with self._io_lock:
            subs = list(self._subscribers)
        for sub in subs:
            sub.offer(state)

    # -- persistence ------------------------------------------------------------------------------------

    def _record(self, record: dict[str, Any]) -> None:
        self._pending.append(record)
        self._dirty = self._acted = True
        if not self._taught and (any(a is not None for a in record["tutor"].values()) or any(
                learner.learn_in_autonomy for learner in self.world.learners.values())):
            self._taught = True

    def collect(self) -> Batch:
        """The batch of new records and, if anything changed, the state to save (for the store).

        The world's mode, step count and simulation go with every batch after a change; its learners'
        snapshots (the costly part: every agent) only after they may have learned, or every
        :data:`SNAPSHOT_EVERY_S` while they only acted: a world in autonomy, or idle, does not re-write
        learners that learned nothing twice a second.

        A world busy for more than :data:`COLLECT_WAIT_S` (a long replay, a big policy map) gives an
        empty batch: it is saved at the next flush, and the other worlds are not held up meanwhile.
        """
        if not self.lock.acquire(timeout=COLLECT_WAIT_S):
            return Batch(self.world.id, self._seq, [])
        try:
            batch = Batch(self.world.id, self._seq, self._pending)
            self._seq += len(self._pending)
            self._pending = []
            if self._dirty:
                w = self.world
                # In the middle of a real-time period the decision is recorded but not yet counted.
                batch.mode, batch.steps = w.mode, w.steps + (1 if self._part else 0)
                batch.env = {**w.env_state(), "paused": self.paused}
                self._dirty = False
            now = time.monotonic()
            if self._taught or (self._acted and now - self._saved_at >= SNAPSHOT_EVERY_S):
                batch.snapshots = {n: learner.to_dict() for n, learner in self.world.learners.items()}
                self._taught = self._acted = False
                self._saved_at = now
        finally:
            self.lock.release()
        return batch

    def requeue(self, batch: Batch) -> None:
        """A batch the store could not write comes back, to go with the next one (nothing is lost)."""
        with self.lock:
            self._pending = batch.records + self._pending
            self._seq = batch.first_seq
            if batch.env is not None:
                self._dirty = True
            if batch.snapshots is not None:
                self._taught = True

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
            if name in w.learners:
                w.learners[name] = Alex.from_dict(snap)
        if env is not None:
            self.paused = bool(env.get("paused", False))
            w.restore_env(env)
