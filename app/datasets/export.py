"""A world's recorded episodes as a Minari dataset (``alex-dataset export``, ``POST /api/worlds/{id}/dataset``).

One Minari episode per recorded episode, in order (a discarded one is gone from the record, so from the
dataset): ``observations`` the records' observations and, last, the observations the episode ended on
(kept when it ended, or for the episode under way, where the world is now); ``actions`` the applied
actions (what drove the simulation; an idle learner's is its control's rest); ``rewards`` what the
simulation gave (0 where a kind has none); ``terminations`` and ``truncations`` as the simulation ended
the episode, and the last step of an episode ended by a reset or a pause (or still under way) truncated.
``infos`` per step: ``tutored`` (a tutor acted), ``correction`` (a tutor acted while the learners were
in autonomy: a correction, otherwise a demonstration), ``tutor`` (per learner the tutor's action, NaN
where idle) and ``step`` (the world's step number). A record where a learner with no rest action had
none (the cart-pole waiting for its tutor) did not move the simulation and is left out. An episode
ended before its ending was kept (an older database) loses its last record, whose outcome is unknown.

The dataset's metadata (``alex``) names the kind, its signals, learners, their controls and a fresh
snapshot of each (their parameters and seed: :mod:`.teach` rebuilds the same learners), and the
project's version. For a kind on a Gymnasium environment whose actions are the environment's (the
cart-pole, the pendulum), the dataset names the environment, so ``recover_environment`` makes it.
"""

from __future__ import annotations

import contextlib
import io
import math
import shutil
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from typing import TYPE_CHECKING, Any

import numpy as np

from alex import Alex

from ..kinds import WORLDS
from ..worlds.step import Step
from ..worlds.world import Choice, World
from . import DatasetError, DatasetExists, NothingToExport, data_root, require_minari
from .spaces import action_space, observation_row, observation_space, same_space

if TYPE_CHECKING:
    from ..store import Store

#: The metadata key under which the dataset says what made it.
META = "alex"


@dataclass(frozen=True)
class Exported:
    """What an export wrote."""

    dataset_id: str
    path: str
    episodes: int
    steps: int

    def to_json(self) -> dict[str, Any]:
        return {"dataset_id": self.dataset_id, "path": self.path, "episodes": self.episodes, "steps": self.steps}


def version() -> str:
    try:
        return importlib_metadata.version("alex-lfd")
    except importlib_metadata.PackageNotFoundError:  # run from a checkout that was not installed
        return "unknown"


def check_id(dataset_id: str) -> None:
    """``DatasetError`` unless ``dataset_id`` is Minari's ``(namespace/)name-v(version)``."""
    require_minari()
    from minari.dataset.minari_dataset import parse_dataset_id

    if not isinstance(dataset_id, str):
        raise DatasetError(f"a dataset id is a string, not {dataset_id!r}")
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # Minari 0.5.4 takes an id without a version, then fails reading it
        raise DatasetError(f"dataset id {dataset_id!r} is not of Minari's form (namespace/)name-v(version), "
                           "such as 'alex/mountain-car-v0'") from None


def _moved(kind: type[World], step: Step) -> bool:
    """Whether the record drove the simulation (a learner with no rest action and none applied did not)."""
    return all(step.applied.get(n) is not None or c.rest is not None for n, c in kind.controls.items())


def _action(kind: type[World], step: Step) -> list[float]:
    out = []
    for name, control in kind.controls.items():
        a = step.applied.get(name)
        out.append(float(control.rest if a is None else a))  # type: ignore[arg-type]
    return out


def _episode(kind: type[World], records: list[Step], ending: Mapping[str, float] | None) -> dict[str, Any] | None:
    """One Minari episode's buffers from its records and the observations it ended on (``None``: unknown)."""
    if ending is None:  # an older database: the last record's outcome is unknown
        if len(records) < 2:
            return None
        ending, records = records[-1].observations, records[:-1]
    signals, names = kind.signals, kind.learner_names
    n = len(records)
    observations = np.array([observation_row(signals, r.observations) for r in records]
                            + [observation_row(signals, ending)], dtype=np.float64)
    actions = np.array([_action(kind, r) for r in records], dtype=np.float64)
    if len(names) == 1 and isinstance(next(iter(kind.controls.values())), Choice):
        actions = actions[:, 0].astype(np.int64)
    terminations = np.array([r.terminated for r in records], dtype=bool)
    truncations = np.array([r.truncated for r in records], dtype=bool)
    if not terminations[-1]:
        truncations[-1] = True  # ended by a reset or a pause, or still under way: cut, not finished
    tutor = np.array([[math.nan if r.tutor.get(m) is None else float(r.tutor[m]) for m in names]  # type: ignore[arg-type]
                      for r in records], dtype=np.float64)
    return {"observations": observations, "actions": actions,
            "rewards": np.array([r.reward for r in records], dtype=np.float64),
            "terminations": terminations, "truncations": truncations,
            "infos": {"tutored": np.array([r.tutored for r in records], dtype=bool),
                      "correction": np.array([r.corrected for r in records], dtype=bool),
                      "tutor": tutor, "step": np.array([r.step for r in records], dtype=np.int64)},
            "steps": n}


def _gymnasium_env(kind: type[World]) -> str | None:
    """The Gymnasium id of the kind's environment, where the dataset's actions are the environment's."""
    env_id = getattr(kind, "env_id", "")
    if not env_id:
        return None
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        same = same_space(env.action_space, action_space(kind.controls))
    finally:
        env.close()
    return env_id if same else None


def _description(kind: type[World], world_id: str, episodes: int, steps: int) -> str:
    return (f"Demonstrations recorded by ALEX's teaching server in world {world_id!r} of kind {kind.kind!r} "
            f"({kind.title}): {episodes} episodes, {steps} steps. Observations: the signals "
            f"{list(kind.signals)} in this order, an absent signal NaN; actions: one column per learner "
            f"{list(kind.learner_names)} (an idle learner's at its control's rest); infos per step: 'tutored', "
            "'correction' (a tutor acted in autonomy), 'tutor' (the tutor's action per learner, NaN where idle), "
            "'step'. The last step of an episode ended by a reset or a pause is truncated.")


@dataclass(frozen=True)
class Now:
    """Where a running world is, read with its record flushed: the episode under way, the observations it
    is at, and the record's first ``seq`` after that moment (what comes later is left out)."""

    episode: int
    #: ``None``: not known (a database from before they were saved with the simulation).
    observations: Mapping[str, float] | None
    upto: int


def export_world(store: Store, world_id: str, dataset_id: str, directory: str | None = None,
                 now: Now | None = None) -> Exported:
    """Write world ``world_id``'s recorded episodes (as ``store`` holds them) as Minari dataset
    ``dataset_id`` under Minari's data root (or ``directory``).

    ``now``: where the world is (the server knows it; from a database alone, the saved simulation's
    observations and episode are). ``DatasetError`` (nothing written) for an unknown world, a world with
    nothing recorded (:class:`NothingToExport`), a malformed id or one already taken (:class:`DatasetExists`).
    """
    minari = require_minari()
    from minari.data_collector import EpisodeBuffer
    from minari.storage import get_dataset_path

    check_id(dataset_id)
    saved = store.load(world_id)
    if not saved:
        raise DatasetError(f"the database has no world {world_id!r}")
    world = saved[0]
    kind = WORLDS.get(world.kind)
    if kind is None:
        raise DatasetError(f"world {world_id!r} is of kind {world.kind!r}, which this version does not know")
    if now is None:  # as the server last saved it; a real-time decision under way is left out (its outcome)
        env = world.env or {}
        upto = env.get("open_seq")
        now = Now(int(env.get("episode", 0)), env.get("observations"), world.next_seq if upto is None else int(upto))
    endings = store.endings(world_id)
    by_episode: dict[int, list[Step]] = {}
    for seq, step in store.records(world_id):
        if seq >= now.upto:
            break
        if _moved(kind, step):
            by_episode.setdefault(step.episode, []).append(step)
    buffers = []
    for e, records in sorted(by_episode.items()):
        ending = now.observations if e == now.episode else endings.get(e)
        episode = _episode(kind, records, ending)
        if episode is not None:
            buffers.append(episode)
    if not buffers:
        raise NothingToExport(f"world {world_id!r} has no recorded episode to export (teach it first)")
    made = None if all(n in world.snapshots for n in kind.learner_names) else kind(world_id, world.seed, False)
    learners = {}
    for i, (name, control) in enumerate(kind.controls.items()):
        # The world's learners as they started: their parameters and seed, nothing learned.
        fresh = Alex.from_dict(world.snapshots[name]).clone() if made is None else made.make_learners()[name]
        learners[name] = {"control": control.describe(), "snapshot": fresh.to_dict(), "column": i}
    steps = sum(b["steps"] for b in buffers)
    env_id = _gymnasium_env(kind)
    with data_root(directory):
        path = get_dataset_path(dataset_id)
        if path.exists():
            raise DatasetExists(f"a dataset {dataset_id!r} is already at {path}: choose another id (or version)")
        try:
            # Minari prints and warns of what a dataset made by a server has no value for (an author's email,
            # a permalink, a separate evaluation environment).
            with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                dataset = minari.create_dataset_from_buffers(
                    dataset_id,
                    [EpisodeBuffer(id=i, **{k: v for k, v in b.items() if k != "steps"}) for i, b in enumerate(buffers)],
                    env=env_id, action_space=action_space(kind.controls),
                    observation_space=observation_space(kind.signals),
                    algorithm_name="a tutor teaching ALEX (demonstrations and corrections)",
                    author="ALEX teaching server",
                    description=_description(kind, world_id, len(buffers), steps), requirements=[])
                dataset.storage.update_metadata({META: {
                    "version": version(), "kind": kind.kind, "title": kind.title, "world": world_id,
                    "seed": world.seed, "signals": list(kind.signals), "learners": learners,
                    "absent": "NaN", "action_columns": list(kind.learner_names)}})
        except Exception as e:
            shutil.rmtree(path, ignore_errors=True)  # nothing half-written stays behind
            if isinstance(e, DatasetError):
                raise
            raise DatasetError(f"Minari could not write dataset {dataset_id!r}: {e}") from e
    return Exported(dataset_id, str(path), len(buffers), steps)
