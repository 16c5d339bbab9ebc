"""The owner's commands: every change to a world runs one way (:meth:`Commands._command`).

The change under the world's lock (a ``ValueError`` or ``WorldDone`` it raises leaves the world as it
was), then what must be saved is marked, then the state after it is published to the live connections.
A part of :class:`app.ownership.owner.WorldOwner`: it uses the owner's ``world``, ``lock``, ``pending``,
``mailboxes`` and its other parts' ``_room_for``, ``_record``, ``end_episode`` (:mod:`.recording`) and
``_end_partial_period`` (:mod:`.realtime`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from alex import Alex

from ..worlds.limits import check_snapshot_size
from ..worlds.step import MODES
from ..worlds.world import World, WorldDone

if TYPE_CHECKING:
    from ..worlds.step import Step
    from .batching import Pending
    from .history import History
    from .mailboxes import Mailboxes


def usable_learner(world: World, name: str, snapshot: Mapping[str, Any]) -> Alex:
    """The learner rebuilt from ``snapshot`` for ``world``'s learner ``name``, or ``ValueError`` naming why not.

    ``Alex.from_dict`` refuses a snapshot whose parts do not fit together; here the learner must also fit
    the world: its action space, and every action it holds, must be the world's; and it must not cost
    more than a world may (:mod:`app.worlds.limits`, checked before anything is built).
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


class Commands:
    """What a world's users change: steps, mode, reset, speed, pause, its learners."""

    # What it uses of its owner (:class:`app.ownership.owner.WorldOwner`) and its other parts.
    world: World
    lock: threading.RLock
    pending: Pending
    mailboxes: Mailboxes
    history: History
    rate: float
    paused: bool
    paused_after_restart: bool
    changes: int
    episode: int
    state: Callable[[], dict[str, Any]]
    live_state: Callable[..., dict[str, Any]]
    _room_for: Callable[[int], None]
    _record: Callable[[Step], int]
    end_episode: Callable[[], None]
    _end_partial_period: Callable[[], None]
    save_learners: Callable[..., bool]

    def _command(self, change: Callable[[], None], *, saves: bool = True, teaches: bool = False) -> dict[str, Any]:
        """The one way a command runs: ``change()`` under the world's lock (a ``ValueError`` or
        ``WorldDone`` it raises leaves the world as it was), then what must be saved is marked
        (``saves``: the world's mode, steps, simulation; ``teaches``: its learners too), and the state
        after it is published to every live connection and returned."""
        with self.lock:
            change()
            self.changes += 1  # a decision asked before this is not the world's any more (:meth:`tick`)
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
                self._record(self.world.step(checked, self.episode))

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
            self.end_episode()  # where it ended is kept as the episode's last observations, before the reset
            self.world.reset(self.episode)  # the next episode starts from a place of its own (reproducible)
            self.world.trail.clear()  # the trail is the episode's: no line from where it ended to its start
            self.history.reset()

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
        """Where Context agents were created (for the UI; kept with the world, across restarts)."""
        with self.lock:
            return list(self.world.creations)

    def trail(self) -> list[tuple[float, float]]:
        """Where the world was at its latest decisions, and where it is now (the UI's trail; kept with the
        world: a page opened anew, or a server restarted, finds it again)."""
        with self.lock:
            return [*self.world.trail, self.world.where()]

    def set_paused(self, paused: bool) -> dict[str, Any]:
        """Pause or resume a real-time world; a pause ends the episode."""

        def run() -> None:
            if not paused and self.paused and self.world.realtime:
                self._room_for(1)
            if paused and not self.paused:
                self._end_partial_period()  # the decision under way belongs to the episode that ends
                self.end_episode()
            self.paused = bool(paused)
            self.paused_after_restart = False

        return self._command(run)

    def forget(self, name: str | None = None) -> dict[str, Any]:
        """Fresh learners (all, or ``name``) in place of the world's: everything learned is gone, the
        record stays (a replay brings it back)."""

        def run() -> None:
            names = list(self.world.learner_names) if name is None else [name]
            for n in names:
                self.world.put_learner(n, self.world.learners[n].clone())
            self.world.creations.clear()

        state = self._command(run, teaches=True)
        self.save_learners(force=True)  # not made by the record: saved before the answer
        return state

    def replace_learner(self, name: str, snapshot: Mapping[str, Any]) -> dict[str, Any]:
        """Put a learner rebuilt from ``snapshot`` in place of ``name`` (``ValueError``: nothing changes)."""

        def run() -> None:
            self.world.put_learner(name, usable_learner(self.world, name, snapshot))

        state = self._command(run, teaches=True)
        self.save_learners(force=True)  # not made by the record: saved before the answer
        return state

