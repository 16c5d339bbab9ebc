"""A world's recorded episodes as a Minari dataset (``alex-dataset export``, ``POST /api/worlds/{id}/dataset``).

One Minari episode per recorded episode, in order (a discarded one is gone from the record, so from the
dataset): ``observations`` the records' observations and, last, the observations the episode ended on
(kept when it ended, or for the episode under way, where the world is now); ``actions`` the applied
actions (what drove the simulation; an idle learner's is its control's rest); ``rewards`` what the
simulation gave (0 where a kind has none); ``terminations`` and ``truncations`` as the simulation ended
the episode, and the last step of an episode ended by a reset or a pause (or still under way) truncated.
``infos`` per step: ``tutored`` (a tutor acted), ``correction`` (a tutor acted while the learners were
in autonomy: a correction, otherwise a demonstration), ``tutor`` (per learner the tutor's action, NaN
where idle), ``step`` (the world's step number), ``answered`` (the step of the frame a live tutor's
command answered, -1 where it answered its own), ``learned`` (the observations the learners learnt the
step with: that frame's, else the step's own) and ``followed`` (the learners were told their joint
proposal was no command the tutor gave, and followed the nearest demonstrated situation). A record
where a learner with no rest action had none (the cart-pole waiting for its tutor) did not move the
simulation and is left out. An episode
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
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from importlib import metadata as importlib_metadata
from typing import TYPE_CHECKING, Any

import numpy as np

from alex import Alex

from ..kinds import WORLDS
from ..worlds.step import Step
from ..worlds.world import Choice, World
from . import DatasetError, DatasetExists, NothingToExport, data_root, require_minari
from .ids import check_id, dataset_path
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


def _moved(kind: type[World], step: Step) -> bool:
    """Whether the record drove the simulation (a learner with no rest action and none applied did not)."""
    return all(step.applied.get(n) is not None or c.rest is not None for n, c in kind.controls.items())


class _Episode:
    """One recorded episode's Minari buffers, filled record by record into arrays that double as they fill
    (an export holds one episode at a time, never the whole record's steps as objects)."""

    def __init__(self, kind: type[World]) -> None:
        self.kind = kind
        self.n = 0
        s, k = len(kind.signals), len(kind.learner_names)
        self.observations = np.empty((64, s))
        #: What the learners learnt each record with (a live command's answered frame), and its step (-1: the
        #: record's own).
        self.learned = np.empty((64, s))
        self.answered = np.empty(64, dtype=np.int64)
        self.actions = np.empty((64, k))
        self.tutor = np.empty((64, k))
        self.rewards = np.empty(64)
        self.flags = np.empty((64, 5), dtype=bool)  # terminated, truncated, tutored, corrected, followed
        self.steps = np.empty(64, dtype=np.int64)

    def add(self, r: Step) -> None:
        if self.n == len(self.rewards):
            for name in ("observations", "learned", "answered", "actions", "tutor", "rewards", "flags", "steps"):
                a = getattr(self, name)
                setattr(self, name, np.concatenate((a, np.empty_like(a))))
        i, kind = self.n, self.kind
        self.observations[i] = observation_row(kind.signals, r.observations)
        self.learned[i] = observation_row(kind.signals, r.taught_with)
        self.answered[i] = -1 if r.answered is None else r.answered
        for j, (name, control) in enumerate(kind.controls.items()):
            a, t = r.applied.get(name), r.tutor.get(name)
            self.actions[i, j] = float(control.rest if a is None else a)  # type: ignore[arg-type]
            self.tutor[i, j] = math.nan if t is None else float(t)  # type: ignore[arg-type]
        self.rewards[i] = r.reward
        self.flags[i] = (r.terminated, r.truncated, r.tutored, r.corrected, r.followed)
        self.steps[i] = r.step
        self.n += 1

    def buffer(self, ending: Mapping[str, float] | None) -> dict[str, Any] | None:
        """The episode's buffers, ending where the world observed ``ending`` (``None``: unknown, an older
        database: the last record's outcome is unknown, so it is left out, its observations the ending)."""
        n = self.n
        if ending is None:
            if n < 2:
                return None
            n -= 1
            last = self.observations[n]
        else:
            last = np.array(observation_row(self.kind.signals, ending), dtype=np.float64)
        actions = self.actions[:n].copy()
        if len(self.kind.learner_names) == 1 and isinstance(next(iter(self.kind.controls.values())), Choice):
            actions = actions[:, 0].astype(np.int64)
        flags = self.flags[:n]
        truncations = flags[:, 1].copy()
        if not flags[-1, 0]:
            truncations[-1] = True  # ended by a reset or a pause, or still under way: cut, not finished
        return {"observations": np.concatenate((self.observations[:n], last[None])), "actions": actions,
                "rewards": self.rewards[:n].copy(), "terminations": flags[:, 0].copy(), "truncations": truncations,
                "infos": {"tutored": flags[:, 2].copy(), "correction": flags[:, 3].copy(),
                          "tutor": self.tutor[:n].copy(), "step": self.steps[:n].copy(),
                          "answered": self.answered[:n].copy(), "learned": self.learned[:n].copy(),
                          "followed": flags[:, 4].copy()},
                "steps": n}


def _buffers(kind: type[World], store: Store, world_id: str, now: Now) -> Iterator[dict[str, Any]]:
    """The record's episodes as Minari buffers, one at a time, in order (records are in ``seq`` order,
    and an episode's are consecutive)."""
    endings = store.endings(world_id)
    episode, current = None, None
    for seq, step in store.records(world_id):
        if seq >= now.upto:
            break
        if not _moved(kind, step):
            continue
        if step.episode != episode:
            if current is not None:
                b = current.buffer(now.observations if episode == now.episode else endings.get(episode))
                if b is not None:
                    yield b
            episode, current = step.episode, _Episode(kind)
        current.add(step)
    if current is not None:
        b = current.buffer(now.observations if episode == now.episode else endings.get(episode))
        if b is not None:
            yield b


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
            "'step', 'answered' (the step of the frame a live command answered, -1: its own) and 'learned' (the "
            "observations the learners learnt it with). The last step of an episode ended by a reset or a pause is "
            "truncated.")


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

    The record is read and written an episode at a time (a world's record may hold a million steps), in a
    folder of its own under the data root (:func:`partial_folder`), moved to the dataset's place only once
    it is complete: a process killed while it writes leaves no dataset at that id, only the partial
    folder, which the next export or listing removes (:func:`sweep_partials`).
    """
    require_minari()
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
    buffers = _buffers(kind, store, world_id, now)
    first = next(buffers, None)
    if first is None:
        raise NothingToExport(f"world {world_id!r} has no recorded episode to export (teach it first)")
    made = None if all(n in world.snapshots for n in kind.learner_names) else kind(world_id, world.seed, False)
    learners = {}
    for i, (name, control) in enumerate(kind.controls.items()):
        # The world's learners as they started: their parameters and seed, nothing learned.
        fresh = Alex.from_dict(world.snapshots[name]).clone() if made is None else made.make_learners()[name]
        learners[name] = {"control": control.describe(), "snapshot": fresh.to_dict(), "column": i}
    world.snapshots.clear()  # what the learners learned is not needed while the record is written
    meta = {"version": version(), "kind": kind.kind, "title": kind.title, "world": world_id, "seed": world.seed,
            "signals": list(kind.signals), "learners": learners, "absent": "NaN",
            "action_columns": list(kind.learner_names)}
    with data_root(directory) as root:
        path = dataset_path(root, dataset_id)
        if path.exists():
            raise DatasetExists(f"a dataset {dataset_id!r} is already at {path}: choose another id (or version)")
        sweep_partials(root)
        partial = partial_folder(root)
        try:
            episodes, steps = _write(kind, world_id, dataset_id, partial, first, buffers, meta)
            _move_into_place(root, partial, dataset_id, path)
        except Exception as e:
            if isinstance(e, DatasetError):
                raise
            raise DatasetError(f"Minari could not write dataset {dataset_id!r}: {e}") from e
        finally:
            shutil.rmtree(partial, ignore_errors=True)  # nothing half-written stays behind
    return Exported(dataset_id, str(path), episodes, steps)


def _write(kind: type[World], world_id: str, dataset_id: str, partial: Path, first: dict[str, Any],
           rest: Iterator[dict[str, Any]], meta: dict[str, Any]) -> tuple[int, int]:
    """The dataset written under ``partial`` (as its data root), an episode at a time; its episodes and steps."""
    minari = require_minari()
    from minari.data_collector import EpisodeBuffer

    def buffer(i: int, b: dict[str, Any]) -> Any:
        return EpisodeBuffer(id=i, **{k: v for k, v in b.items() if k != "steps"})

    with data_root(partial), contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        # Minari prints and warns of what a dataset made by a server has no value for (an author's email,
        # a permalink, a separate evaluation environment).
        warnings.simplefilter("ignore", UserWarning)
        dataset = minari.create_dataset_from_buffers(
            dataset_id, [buffer(0, first)], env=_gymnasium_env(kind), action_space=action_space(kind.controls),
            observation_space=observation_space(kind.signals),
            algorithm_name="a tutor teaching ALEX (demonstrations and corrections)", author="ALEX teaching server",
            description=_description(kind, world_id, 1, first["steps"]), requirements=[])
        episodes, steps = 1, first["steps"]
        for b in rest:
            dataset.update_dataset_from_buffer([buffer(episodes, b)])
            episodes, steps = episodes + 1, steps + b["steps"]
        dataset.storage.update_metadata({META: meta, "description": _description(kind, world_id, episodes, steps)})
    return episodes, steps


#: The folders an export writes in before its dataset is complete: ``.alex-partial-<pid>-<random>`` under
#: the data root (hidden: Minari lists no folder whose name starts with a dot).
PARTIAL = ".alex-partial-"


def partial_folder(root: Path) -> Path:
    """A new folder for one export to write in (see :data:`PARTIAL`)."""
    root.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f"{PARTIAL}{os.getpid()}-", dir=root))


def sweep_partials(root: Path) -> list[Path]:
    """Remove the partial folders of exports whose process is gone (killed while it wrote); returns them."""
    gone = []
    if not root.is_dir():
        return gone
    for folder in root.glob(f"{PARTIAL}*"):
        pid = folder.name[len(PARTIAL):].split("-", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)
            gone.append(folder)
    return gone


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _move_into_place(root: Path, partial: Path, dataset_id: str, path: Path) -> None:
    """The complete dataset moved from ``partial`` to ``path`` in one rename; its namespace made under
    ``root`` as Minari makes one (``DatasetExists`` if another export got there first)."""
    import minari.namespace

    namespace = dataset_id.rsplit("/", 1)[0] if "/" in dataset_id else None
    if namespace is not None and namespace not in minari.namespace.list_local_namespaces():
        minari.namespace.create_namespace(namespace)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.rename(partial.joinpath(*dataset_id.split("/")), path)
    except OSError:
        if path.exists():
            raise DatasetExists(f"a dataset {dataset_id!r} was written at {path} meanwhile: choose another id") from None
        raise
