"""The worlds a server runs, by id, with their owners; created, restored and deleted here."""

from __future__ import annotations

import itertools
import logging
import shutil
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from alex import Alex
from devices.link import DEADLINE_S, STEPPED_DEADLINE_S
from devices.topics import Broker

from .clock import Clock
from ..worlds.device_team import DeviceTeam
from ..worlds.learners import Team
from ..kinds import make_world
from .owner import WorldOwner
from ..store import Batch, Store, StoreFailing
from ..worlds.world import World


log = logging.getLogger(__name__)


class TooManyWorlds(Exception):
    """The server's bound on worlds is reached."""


class Registry:
    """Every world of the server; thread-safe."""

    def __init__(self, store: Store | None, max_worlds: int = 16, rates: dict[str, float] | None = None,
                 broker: Broker | None = None, devices_folder: str | Path | None = None,
                 spawn_devices: bool = True, max_records: int | None = None,
                 device_team: Callable[..., Team] = DeviceTeam, clock: Clock | None = None) -> None:
        """``broker``: where worlds created with ``devices=True`` find their learners' devices (started
        by the server in ``devices_folder``, one folder per world, unless ``spawn_devices`` is False),
        reached through a ``device_team`` (:class:`app.worlds.device_team.DeviceTeam`'s arguments; a test
        gives devices of its own); ``max_records``: the steps one world's record may hold
        (:class:`app.ownership.owner.RecordFull`); ``clock``: what steps the real-time worlds (a manual one
        in tests: :meth:`app.ownership.clock.Clock.advance`)."""
        self.device_team = device_team
        self.max_records = max_records
        self.store = store
        self.broker = broker
        self.devices_folder = Path(devices_folder) if devices_folder is not None else None
        self.spawn_devices = spawn_devices
        self.max_worlds = max_worlds
        self.rates = rates or {}
        self._owners: dict[str, WorldOwner] = {}
        self._lock = threading.Lock()
        self._numbers = itertools.count(1)
        self._listeners: list[Callable[[], None]] = []
        #: Steps every real-time world (:mod:`app.ownership.clock`).
        self.clock = clock if clock is not None else Clock()

    # -- lookup -----------------------------------------------------------------------------------------

    def get(self, world_id: str) -> WorldOwner:
        """The owner of ``world_id`` (``KeyError`` if there is none)."""
        with self._lock:
            return self._owners[world_id]

    def owners(self) -> list[WorldOwner]:
        with self._lock:
            return list(self._owners.values())

    # -- changes ----------------------------------------------------------------------------------------

    def create(self, kind: str, seed: int | None = None, realtime: bool = False, devices: bool = False) -> WorldOwner:
        """A new world (``ValueError`` for a bad kind, :class:`TooManyWorlds` past the bound). ``devices``:
        its learners are devices on the server's broker (``ValueError`` without one; ``ConnectionError``
        or ``TimeoutError`` if they cannot be reached: nothing is created then)."""
        if devices and self.broker is None:
            raise ValueError("this server has no broker for device worlds: start it with --broker mqtt://HOST:PORT")
        with self._lock:
            if len(self._owners) >= self.max_worlds:
                raise TooManyWorlds(f"the server runs at most {self.max_worlds} worlds; delete one first")
            world_id = self._new_id(kind)
            world = make_world(kind, world_id, seed, realtime)
            if devices:
                self._wire(world, world.learners)
            owner = WorldOwner(world, self.store, rate=self.rates.get(kind), clock=self._clock_for(world),
                               max_records=self.max_records)
            if self.store is not None:
                try:
                    self.store.add_world(world.meta(), world.mode, time.time())
                except BaseException:  # not saved, not made: its devices go too
                    if isinstance(world.team, DeviceTeam):
                        world.team.close(remove=True)
                    raise
            self._owners[world_id] = owner
        owner.start()
        self._changed()
        return owner

    def delete(self, world_id: str) -> None:
        """Delete a world (``KeyError``: none of that id); from the database first, so that a delete the
        database refuses (:class:`app.store.StoreFailing`) leaves the world running, not back at restart."""
        with self._lock:
            owner = self._owners[world_id]
            if self.store is not None:
                self.store.delete_world(world_id)
            del self._owners[world_id]
        owner.stop()
        team = owner.world.team
        if isinstance(team, DeviceTeam) and team.folder is not None:
            shutil.rmtree(team.folder, ignore_errors=True)
        self._changed()

    def _clock_for(self, world: World) -> Clock | None:
        """The clock that steps ``world`` in real time: the server's, shared by its worlds; a device world
        has one of its own (``None``: its owner makes it), since it waits a round trip through the broker
        at every decision and must not hold up the shared clock's threads meanwhile."""
        return None if world.devices is not None and not self.clock.manual else self.clock

    def _wire(self, world: World, learners: Mapping[str, Alex]) -> None:
        """Make ``world``'s learners devices on the broker, starting from ``learners`` (see
        :mod:`app.worlds.device_team`)."""
        folder = self.devices_folder / world.id if self.devices_folder is not None else None
        if self.spawn_devices and folder is None:
            raise ValueError("this server has no folder for its devices' snapshots")
        # Half a decision period at most in real time: a late device must not make the world late.
        deadline = (min(DEADLINE_S, 0.5 / self.rates.get(world.kind, world.rate)) if world.realtime
                    else STEPPED_DEADLINE_S)
        world.use_team(self.device_team(self.broker, world.id, learners, folder, spawn=self.spawn_devices,
                                        sensor=world.sensor, deadline=deadline).start())

    def restore(self, say: Callable[[str], None] | None = None) -> int:
        """Bring back every world of the store, with its learners; returns how many. ``say``: told a line per
        world restored (its learners' agents, the records learned again since their snapshot, the time)."""
        if self.store is None:
            return 0
        saved = self.store.load()
        for s in saved:
            began = time.perf_counter()
            world = make_world(s.kind, s.id, s.seed, s.realtime)
            if s.devices:
                if self.broker is None:
                    raise SystemExit(f"world {s.id}'s learners are devices: start the server with --broker mqtt://HOST:PORT")
                # The learners as the database kept them, for a device that has lost its own file.
                kept = {n: Alex.from_dict(snap) for n, snap in s.snapshots.items() if n in world.learners}
                try:
                    self._wire(world, {**world.learners, **kept})
                except (ConnectionError, TimeoutError) as e:
                    raise SystemExit(f"world {s.id}'s learners are devices on {self.broker.url()}, which cannot be"
                                     f" reached: {e}") from None
            owner = WorldOwner(world, self.store, next_seq=s.next_seq, rate=self.rates.get(s.kind),
                               clock=self._clock_for(world),
                               max_records=self.max_records, records=s.records)
            learned = owner.restore(s.mode, s.steps, s.env, s.snapshots, s.marks, s.uptos)
            with self._lock:
                self._owners[s.id] = owner
            if say is not None:
                agents = sum(learner.agent_count for learner in world.learners.values())
                say(f"restored world {s.id} ({s.kind}): {agents} agents, {s.records} records"
                    + (f", {learned} learned again since the snapshot" if learned else "")
                    + f" in {time.perf_counter() - began:.2f} s")
        with self._lock:
            numbers = [int(i.rsplit("-", 1)[1]) for i in self._owners if i.rsplit("-", 1)[-1].isdigit()]
            self._numbers = itertools.count(max(numbers, default=0) + 1)
        for owner in self.owners():
            owner.start()
        self._changed()
        return len(saved)

    def collect(self) -> list[Batch]:
        return [o.collect() for o in self.owners()]

    def save_learners(self, force: bool = False) -> None:
        """Every world's learners saved if they are due (``force``: all of them; the store's snapshot
        thread and its close call it). One world that cannot be saved does not hold up the others; a
        database that cannot be written (:class:`app.store.StoreFailing`) ends the pass."""
        for owner in self.owners():
            try:
                owner.save_learners(force)
            except StoreFailing:
                raise
            except Exception:
                log.exception("could not save the learners of world %s", owner.world.id)

    def requeue(self, batch: Batch) -> None:
        """A batch the store could not write goes back to its world (if it still exists)."""
        try:
            self.get(batch.world_id).requeue(batch)
        except KeyError:
            pass

    def stop(self) -> None:
        for owner in self.owners():
            owner.stop()
        self.clock.stop()

    # -- listeners (the UI) -----------------------------------------------------------------------------

    def on_change(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` whenever a world is created or deleted."""
        self._listeners.append(callback)

    def _changed(self) -> None:
        for callback in list(self._listeners):
            callback()

    def _new_id(self, kind: str) -> str:
        while True:
            world_id = f"{kind.replace('_', '-')}-{next(self._numbers)}"
            if world_id not in self._owners:
                return world_id

    def summary(self) -> list[dict[str, Any]]:
        return [{"id": o.world.id, "kind": o.world.kind, "realtime": o.world.realtime,
                 "devices": o.world.devices is not None} for o in self.owners()]
