"""The owner's record: the episodes, what waits to be saved, a replay of the record, and a restart.

A part of :class:`app.ownership.owner.WorldOwner`: it uses the owner's ``world``, ``lock``, ``store``,
``pending``, ``history``, ``records`` and ``max_records``, ``episode``, and its :meth:`_command`
(:mod:`.commands`).
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from alex import Alex

from ..datasets import Exported, Now, export_world
from ..store import Batch
from ..worlds.step import Step

if TYPE_CHECKING:
    from ..store import Store
    from ..worlds.world import World
    from .batching import Pending
    from .history import History
    from .reaction import Frames

#: How long the flusher waits for a busy world before leaving it for the next flush.
COLLECT_WAIT_S = 0.1
log = logging.getLogger(__name__)


class RecordFull(Exception):
    """The world's record holds as many steps as a world may keep: nothing more can be recorded (the API's
    409) until episodes are discarded or the world is deleted."""


class Recording:
    """A world's record: its episodes, its batches for the store, its replay and its restart."""

    # What it uses of its owner (:class:`app.ownership.owner.WorldOwner`) and its other parts.
    world: World
    lock: threading.RLock
    store: Store | None
    pending: Pending
    history: History
    records: int
    max_records: int | None
    episode: int
    _episode_used: bool
    paused: bool
    paused_after_restart: bool
    _open_seq: int | None
    #: Held while a snapshot of the world is copied and written (:meth:`save_learners`).
    _saving: threading.Lock
    frames: Frames
    _end_partial_period: Callable[[], None]
    _command: Callable[..., dict[str, Any]]

    def end_episode(self, ending: bool = True) -> None:
        """The records from now on belong to a new episode (a reset or a pause ends one; LeRobot's
        recording loop: a stretch of teaching to keep or to discard as a whole). Under :attr:`lock`.

        The episode's ending, the observations where the world is when it ends (the last record's
        outcome: a dataset's episode holds one observation more than actions), is kept with it, before a
        reset moves the world (``ending=False``: the episode was discarded, there is nothing to keep)."""
        self.frames.clear()  # what a page showed before is not the next episode's: no command answers it
        if self._episode_used:
            if ending:
                self.pending.end(self.episode, self.world.observations)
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
            self._end_partial_period()  # a real-time decision under way is completed first, not after
            self.flush()  # the episode's records still pending go first, to be removed with the rest
            removed = self.store.discard(self.world.id, episode)
            if not removed:
                raise KeyError(f"world {self.world.id} has no episode {episode}")
            self.records -= removed
            if episode == self.episode:  # what comes next is not the discarded episode's
                self.end_episode(ending=False)
        return self.replay()

    def export_dataset(self, dataset_id: str, directory: str | None = None) -> Exported:
        """The world's recorded episodes as Minari dataset ``dataset_id`` (:func:`app.datasets.export_world`):
        the record flushed and where the world is read in one moment; what it does after is not in it.
        ``DatasetError`` if it cannot be made (nothing written); ``KeyError`` for a world without a record."""
        if self.store is None:
            raise KeyError(f"world {self.world.id} keeps no record (the server runs without a database)")
        with self.store.flushing(), self.lock:
            self.flush()
            # A real-time decision under way is left out: its outcome is not known yet.
            upto = self.pending.seq if self._open_seq is None else self._open_seq
            now = Now(self.episode, dict(self.world.observations), upto)
        return export_world(self.store, self.world.id, dataset_id, directory, now)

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
            state = self._command(catch_up, teaches=True)
        self.save_learners(force=True)  # rebuilt, not by the records after their snapshot: saved at once
        return state

    def _learn_since(self, since: Mapping[str, int]) -> int:
        """Each learner of ``since`` taught again the records from its ``seq`` on, in order; returns how many
        records were read."""
        assert self.store is not None
        learners = {n: self.world.learners[n] for n in since}
        read = 0
        for seq, step in self.store.records(self.world.id, after=min(since.values())):
            for name, learner in learners.items():
                if seq >= since[name]:
                    learner.step(step.taught_with, step.tutor.get(name), follow=step.followed)
            read += 1
        return read

    @staticmethod
    def _learn(learners: dict[str, Alex], records: Iterable[tuple[int, Step]], after: int = 0) -> int:
        """Every record as a decision cycle of each learner; returns the ``seq`` after the last read."""
        for seq, step in records:
            for name, learner in learners.items():
                learner.step(step.taught_with, step.tutor.get(name), follow=step.followed)
            after = seq + 1
        return after

    def _room_for(self, steps: int) -> None:
        """``RecordFull`` if the record cannot take ``steps`` more (under :attr:`lock`)."""
        if self.max_records is not None and self.records + steps > self.max_records:
            raise RecordFull(f"world {self.world.id}'s record holds {self.records} steps and may hold "
                             f"{self.max_records} (ALEX_MAX_RECORDS): discard episodes, or delete the world, to "
                             f"record {steps} more")

    def _record(self, step: Step) -> int:
        """A decision's record (made in the episode under way, :attr:`episode`): to save, and in the charts'
        minute; returns its ``seq``."""
        self.records += 1
        self._episode_used = True
        seq = self.pending.record(step, self.world)
        self.history.add(step, self.world.rate, {n: a.agent_count for n, a in self.world.learners.items()})
        return seq

    def collect(self) -> Batch:
        """The batch of new records and, if anything changed, the state to save (for the store;
        :mod:`app.ownership.batching` says what goes when).

        A world busy for more than :data:`COLLECT_WAIT_S` (a long replay, a big policy map) gives an
        empty batch: it is saved at the next flush, and the other worlds are not held up meanwhile.
        """
        if not self.lock.acquire(timeout=COLLECT_WAIT_S):
            return Batch(self.world.id, self.pending.seq, [])
        try:
            return self.pending.batch(self.world, paused=self.paused, episode=self.episode, open_seq=self._open_seq)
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

    def save_learners(self, force: bool = False) -> bool:
        """Write the learners' snapshots (and the world's marks) if they are due (:meth:`Pending.snapshot_due`)
        or ``force``; returns whether it did. The learners are copied under the world's lock (milliseconds,
        arrays), and made into JSON and written outside it (:meth:`app.store.Store.write_snapshots`), each
        with the ``seq`` of the first record they have not learned from. One save of a world at a time: a
        later copy is never overwritten by an earlier one."""
        if self.store is None:
            return False
        with self._saving:
            with self.lock:
                if not (force or self.pending.snapshot_due(self.world)):
                    return False
                copies = {n: learner.clone_state() for n, learner in self.world.learners.items()}
                upto = self.pending.next_seq
                marks = self.world.marks_state()
                self.pending.snapshot_taken()
            try:
                self.store.write_snapshots(self.world.id, {n: c.to_dict() for n, c in copies.items()}, upto, marks)
            except BaseException:
                with self.lock:
                    self.pending.mark(teaches=True)  # not saved: it is due again at the next pass
                raise
        return True

    def restore(self, mode: str, steps: int, env: Mapping[str, Any] | None,
                snapshots: Mapping[str, Mapping[str, Any]], marks: Mapping[str, Any] | None = None,
                uptos: Mapping[str, int | None] | None = None) -> int:
        """Put back what the store kept (at start-up): each learner its snapshot, then the records it had
        not learned from yet (from its ``upto``: :mod:`app.store`) learned again in order. A learner with no
        snapshot, or one this version cannot read (a domain past the doubles, refused since), is the
        world's fresh learner taught the whole record again. Returns the records learned again."""
        w = self.world
        w.mode = mode
        w.steps = steps
        if marks is not None:
            w.restore_marks(marks)
        since: dict[str, int] = {}
        for name in w.learner_names:
            if w.devices is not None:  # a device keeps its own, newer, in its own file
                break
            snap, upto = snapshots.get(name), (uptos or {}).get(name)
            try:
                learner = Alex.from_dict(snap) if snap is not None else None
            except ValueError as e:
                log.error("world %s: the saved snapshot of learner %s cannot be read (%s): it is taught its whole "
                          "record again", w.id, name, e)
                learner = None
            if learner is None:
                since[name] = 0
            else:
                w.put_learner(name, learner)
                if upto is not None:
                    since[name] = upto
        learned = self._learn_since(since) if since and self.store is not None else 0
        if env is not None:
            self.paused = bool(env.get("paused", False))
            if w.realtime and mode == "autonomy" and not self.paused:
                self.paused = self.paused_after_restart = True  # it would drive by itself, unwatched
            # The episode under way goes on after a restart (a database from before episodes: all one).
            self.episode = int(env.get("episode", 0))
            self._episode_used = True
            w.restore_env(env)
            w.shown = {tuple(float(v) for v in pair) for pair in env.get("shown") or () if isinstance(pair, list)}
        if learned or any(upto == 0 for upto in since.values()):
            self.save_learners(force=True)  # what was learned again is kept as a snapshot at once
        return learned

