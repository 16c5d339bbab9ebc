"""What a world has to save: its records batched for the store's flusher, and when its snapshots are due.

Every decision's record waits here until the next flush; the world's mode, step count and simulation go
with every batch after a change. A batch the store could not write comes back (:meth:`Pending.requeue`)
and goes with the next one: nothing is lost.

Its learners' snapshots (the costly part: every agent) are written apart (:mod:`app.store`), and only
when due (:meth:`Pending.snapshot_due`): after they may have learned (a tutor acted, a learner that learns
in autonomy acted) every :data:`SNAPSHOT_TAUGHT_S`, or every :data:`SNAPSHOT_EVERY_S` while they only
acted, each that much less often per :data:`SNAPSHOT_AGENTS` agents (writing a snapshot costs its size,
and the records since it are learned again at a restart, which loses nothing). A learner replaced, forgotten
or replayed is saved at once by the command that changed it (:meth:`app.ownership.recording.Recording.save_learners`).

A :class:`Pending` is used under its world's lock: it has no lock of its own.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ..store import Batch
from ..worlds.step import Step
from ..worlds.world import World

#: A learner that only acted (nothing taught: its agents' counters, its step count and its memory of
#: stalls moved) is saved this often; one that was taught, this often (what a restart learns again from
#: the records since is at most that much teaching).
SNAPSHOT_EVERY_S = 10.0
SNAPSHOT_TAUGHT_S = 0.5
#: ... and that much less often per this many Context agents its world's learners hold: writing a
#: snapshot costs its size (two 10k-agent learners: 0.64 s of ``to_dict`` and 0.75 s of JSON, which held
#: up every other world each time), and what an acting learner would lose to a crash is only counters.
SNAPSHOT_AGENTS = 1000


class Pending:
    """One world's records and changes since its last batch."""

    def __init__(self, world_id: str, next_seq: int = 0, now: Callable[[], float] = time.monotonic) -> None:
        self.world_id = world_id
        self._now = now
        self.records: list[Step] = []
        #: Records already batched and completed since (a real-time decision's, at the end of its period).
        self.rewrites: list[tuple[int, Step]] = []
        #: Episodes ended since the last batch, with the observations they ended on.
        self.endings: list[tuple[int, dict[str, float]]] = []
        self.seq = next_seq
        #: The world's mode, steps or simulation changed.
        self.dirty = False
        #: A learner may have learned since the snapshots were last saved; decisions since then changed
        #: only what a learner counts.
        self.taught = False
        self.acted = False
        self.saved_at = now()

    @property
    def next_seq(self) -> int:
        """The ``seq`` the next record will have (every record before it is made, saved or waiting)."""
        return self.seq + len(self.records)

    def mark(self, *, saves: bool = True, teaches: bool = False) -> None:
        self.dirty = self.dirty or saves
        self.taught = self.taught or teaches

    def record(self, step: Step, world: World) -> int:
        """A decision's record; returns its ``seq``. Whether it taught is asked only until one did."""
        self.records.append(step)
        self.dirty = self.acted = True
        if not self.taught and (step.tutored or any(learner.learn_in_autonomy for learner in world.learners.values())):
            self.taught = True
        return self.seq + len(self.records) - 1

    def complete(self, seq: int, step: Step) -> None:
        """The record ``seq`` is ``step`` now (completed with its period's outcome): in place while it
        waits, written again over the one saved if it went with a batch already."""
        if seq >= self.seq:
            self.records[seq - self.seq] = step
        else:
            self.rewrites.append((seq, step))
        self.dirty = True

    def end(self, episode: int, observations: dict[str, float]) -> None:
        """``episode`` ended where the world observes ``observations``."""
        self.endings.append((episode, dict(observations)))
        self.dirty = True

    def snapshot_due(self, world: World) -> bool:
        """Whether the learners are due to be saved (see the module docstring)."""
        if not (self.taught or self.acted):
            return False
        agents = sum(learner.agent_count for learner in world.learners.values())
        every = (SNAPSHOT_TAUGHT_S if self.taught else SNAPSHOT_EVERY_S) * max(1.0, agents / SNAPSHOT_AGENTS)
        return self._now() - self.saved_at >= every

    def snapshot_taken(self) -> None:
        """The learners were copied to be saved: what they learn from now on is for the next snapshot."""
        self.taught = self.acted = False
        self.saved_at = self._now()

    def batch(self, world: World, *, paused: bool, episode: int = 0, open_seq: int | None = None) -> Batch:
        """The records and, if anything changed, the state to save (``open_seq``: a real-time period has
        begun, its decision recorded as that ``seq`` but neither counted nor complete yet).

        The saved simulation carries the world's observations now (``observations``): those the last
        completed record led to, the ending of the episode under way so far; and ``open_seq``, which a
        dataset made from the database leaves out."""
        batch = Batch(self.world_id, self.seq, self.records, endings=self.endings, rewrites=self.rewrites)
        self.seq += len(self.records)
        self.records, self.endings, self.rewrites = [], [], []
        if self.dirty:
            batch.mode, batch.steps = world.mode, world.steps + (0 if open_seq is None else 1)
            batch.env = {**world.env_state(), "observations": dict(world.observations), "paused": paused,
                         "episode": episode, "open_seq": open_seq, "shown": [list(p) for p in world.shown]}
            self.dirty = False
        return batch

    def requeue(self, batch: Batch) -> None:
        self.records = batch.records + self.records
        self.endings = batch.endings + self.endings
        self.rewrites = batch.rewrites + self.rewrites
        self.seq = batch.first_seq
        if batch.env is not None:
            self.dirty = True

    def closing(self) -> None:
        """The world stops: its learners are saved whatever they did (a clean stop loses nothing)."""
        self.taught = self.taught or self.acted
        self.saved_at = -float("inf")
