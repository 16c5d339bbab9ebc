"""Fresh learners taught from every episode of a Minari dataset, in order (``alex-dataset teach``).

Whose names and learners:

- a dataset this project exported (its ``alex`` metadata names a kind this version knows): the kind's
  signals, and the learners rebuilt from the fresh snapshots it carries (the world's parameters and
  seed); each step is taught as the world learned it, ``step(observations, tutor's action)`` with the
  tutor's action of its ``tutor`` info (``None`` where the tutor was idle: the learner decided alone).
  Taught from the same episodes in the same order, they hold the same agents as the world's learners
  after a replay of its record;
- a dataset whose Gymnasium environment is a kind's (a ``DataCollector`` over ``CartPole-v1``) with
  the kind's spaces: the kind's signals and learners (seeded by ``seed``), every action a demonstration;
- any other: signals ``obs_0``, ``obs_1``, ...; one learner ``action`` (a ``Discrete`` space) or one per
  column of a ``Box`` (``action``, or ``action_0``, ``action_1``, ...), every action a demonstration.

Refused before anything is taught (:class:`DatasetError`, naming what is wrong): a dataset that is not
there, spaces no learner can take (:func:`app.datasets.spaces.refuse_unusable`), a NaN or infinite action.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from alex import Alex

from ..kinds import WORLDS
from ..worlds.world import World
from ..worlds.limits import check_snapshot_size
from . import DatasetError, data_root, require_minari
from .export import META
from .intake import vet
from .spaces import (action_columns, action_space, as_action, learner_spaces, observations_of, refuse_unusable,
                     same_space, signal_names)


@dataclass
class Taught:
    """Learners taught from a dataset, and how they were named."""

    learners: dict[str, Alex]
    signals: tuple[str, ...]
    #: The kind the names are the kind's of (``None``: generic names).
    kind: str | None
    episodes: int = 0
    steps: int = 0
    #: Per learner, the labelled steps it was taught (a tutor's action given).
    labels: dict[str, int] = field(default_factory=dict)

    def snapshots(self) -> dict[str, dict[str, Any]]:
        """``{learner: snapshot}``: what ``PUT /api/worlds/{id}/learners/{name}/snapshot`` takes, per learner."""
        return {n: learner.to_dict() for n, learner in self.learners.items()}


def load(dataset_id: str, directory: str | None = None) -> Any:
    """The Minari dataset ``dataset_id`` (under ``directory`` or Minari's data root), read only once it has
    passed :func:`app.datasets.intake.vet` (``MissingDataset``; ``DatasetError`` naming what is wrong)."""
    minari = require_minari()
    with data_root(directory) as root:
        data = vet(dataset_id, root)
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                return minari.MinariDataset(data)
        except Exception as e:  # noqa: BLE001 - whatever Minari makes of a file that passed the checks
            raise DatasetError(f"Minari cannot read dataset {dataset_id!r} ({type(e).__name__}: {str(e)[:100]})") \
                from None


def _kind_of(dataset: Any) -> type[World] | None:
    """The kind whose names the dataset takes: named by our metadata, or by its environment and spaces."""
    ours = dataset.storage.metadata.get(META)
    if isinstance(ours, Mapping) and ours.get("kind") in WORLDS:
        kind = WORLDS[ours["kind"]]
        if dataset.observation_space.shape != (len(kind.signals),) or not same_space(dataset.action_space,
                                                                                     action_space(kind.controls)):
            raise DatasetError(f"its metadata names kind {kind.kind!r}, whose spaces are not the dataset's "
                               f"({dataset.observation_space}, {dataset.action_space})")
        return kind
    spec = dataset.spec.env_spec
    if spec is None:
        return None
    for kind in WORLDS.values():
        if getattr(kind, "env_id", None) == spec.id and dataset.observation_space.shape == (len(kind.signals),) \
                and same_space(dataset.action_space, action_space(kind.controls)):
            return kind
    return None


def _checked(dataset: Any) -> list[Any]:
    """Every episode, after the checks (spaces, finite actions, matching lengths)."""
    refuse_unusable(dataset.observation_space, dataset.action_space)
    try:
        episodes = list(dataset.iterate_episodes())
    except Exception as e:  # noqa: BLE001 - an array that passed the checks but cannot be read (a damaged chunk)
        raise DatasetError(f"its episodes cannot be read ({type(e).__name__}: {str(e)[:100]})") from None
    if not episodes:
        raise DatasetError(f"dataset {dataset.spec.dataset_id!r} has no episode")
    for ep in episodes:
        actions = np.asarray(ep.actions, dtype=np.float64)
        bad = np.argwhere(~np.isfinite(actions))
        if bad.size:
            raise DatasetError(f"episode {ep.id} has a {actions[tuple(bad[0])]} action at step {int(bad[0][0])}: "
                               "every action of a dataset must be a number (nothing was taught)")
        if len(ep.observations) < len(actions):
            raise DatasetError(f"episode {ep.id} has {len(actions)} actions but {len(ep.observations)} observations")
    return episodes


@dataclass
class Reading:
    """How a dataset's episodes are read as learners' steps: the signals' names, the learners' action spaces,
    the kind they are the kind's of (``None``: generic names) and the learners it carries (our own export)."""

    dataset: Any
    signals: tuple[str, ...]
    spaces: dict[str, Any]
    kind: type[World] | None
    carried: Mapping[str, Any] | None

    def learners(self, seed: int = 0) -> dict[str, Alex]:
        """Fresh learners: the ones the dataset carries, else the kind's (seeded by ``seed``), else one per
        action column on its space."""
        if self.carried is not None:
            try:
                out = {}
                for n in self.spaces:
                    snapshot = self.carried[n]["snapshot"]
                    # Bounded as a snapshot put into a world is, before anything is built.
                    check_snapshot_size(snapshot, self.signals)
                    out[n] = Alex.from_dict(snapshot)
                return out
            except (KeyError, TypeError, ValueError, AttributeError) as e:
                raise DatasetError(f"the learners its metadata carries are not usable ({e})") from None
        if self.kind is not None:
            return self.kind(f"dataset {self.dataset.spec.dataset_id}", seed, False).make_learners()
        return {n: Alex(seed=seed * len(self.spaces) + i, action_space=sp) for i, (n, sp) in enumerate(self.spaces.items())}

    def labels(self, episode: Any) -> np.ndarray:
        """Per step and learner, the action it is taught (NaN: none, the learner decided alone): the
        tutor's (our export's ``tutor`` info), or every action of a dataset made elsewhere."""
        n = len(episode.actions)
        if self.carried is not None and isinstance(episode.infos, Mapping) and "tutor" in episode.infos:
            tutor = np.asarray(episode.infos["tutor"], dtype=np.float64).reshape(n, len(self.spaces))
            if np.isinf(tutor).any():
                raise DatasetError(f"episode {episode.id}'s tutor actions hold an infinite value")
            return tutor
        return action_columns(self.dataset.action_space, episode.actions).astype(np.float64)

    def taught_rows(self, episode: Any, observations: np.ndarray) -> np.ndarray:
        """Per step, the observations it is taught with: those the world's learners learnt it with (our
        export's ``learned`` info: a live command is learnt with the frame it answered), else the step's own."""
        learned = self._ours(episode, "learned", np.float64, (len(self.signals),))
        return observations[: len(episode.actions)] if learned is None else learned

    def followed(self, episode: Any) -> np.ndarray:
        """Per step, whether the world told its learners to follow the nearest demonstrated situation (our
        export's ``followed`` info; a dataset made elsewhere: never)."""
        followed = self._ours(episode, "followed", bool, ())
        return np.zeros(len(episode.actions), dtype=bool) if followed is None else followed

    def _ours(self, episode: Any, name: str, dtype: Any, shape: tuple[int, ...]) -> np.ndarray | None:
        """The per-step info ``name`` our export writes, if this dataset is ours and it has that shape."""
        n = len(episode.actions)
        if self.carried is None or not isinstance(episode.infos, Mapping) or name not in episode.infos:
            return None
        values = np.asarray(episode.infos[name], dtype=dtype)
        return values if values.shape == (n, *shape) else None

    def actions(self, episode: Any) -> np.ndarray:
        """Per step and learner, the action that was taken (what a held-out episode is compared with)."""
        return action_columns(self.dataset.action_space, episode.actions).astype(np.float64)

    def observations(self, row: np.ndarray) -> dict[str, float]:
        return observations_of(self.signals, row)

    def action(self, name: str, value: float) -> Hashable:
        return as_action(self.spaces[name], value)


def read(dataset_id: str, directory: str | None = None) -> tuple[Reading, list[Any]]:
    """Dataset ``dataset_id`` read for learners, and its episodes (checked: see the module docstring)."""
    dataset = load(dataset_id, directory)
    episodes = _checked(dataset)
    kind = _kind_of(dataset)
    ours = dataset.storage.metadata.get(META)
    carried = ours.get("learners") if kind is not None and isinstance(ours, Mapping) and ours.get("kind") == kind.kind \
        else None
    if kind is not None:
        return Reading(dataset, tuple(kind.signals), {n: c.space for n, c in kind.controls.items()}, kind, carried), \
            episodes
    signals = signal_names(dataset.observation_space)
    every = np.concatenate([action_columns(dataset.action_space, ep.actions) for ep in episodes])
    return Reading(dataset, signals, learner_spaces(dataset.action_space, every), None, None), episodes


def teach_dataset(dataset_id: str, directory: str | None = None, seed: int = 0) -> Taught:
    """Fresh learners taught from every episode of dataset ``dataset_id`` in order (see the module
    docstring); ``seed`` seeds learners the dataset does not carry."""
    reading, episodes = read(dataset_id, directory)
    learners = reading.learners(seed)
    taught = Taught(learners, reading.signals, reading.kind.kind if reading.kind else None,
                    labels={n: 0 for n in learners})
    for ep in episodes:
        taught.steps += teach_episode(reading, learners, ep, taught.labels)
        taught.episodes += 1
    return taught


def teach_episode(reading: Reading, learners: Mapping[str, Any], episode: Any,
                  counted: dict[str, int] | None = None, idle: bool = True) -> int:
    """Every step of ``episode`` as one decision cycle of each learner, ``step(observations, label)``
    (anything with ALEX's ``step``; ``idle=False``: only the labelled steps, as a batch learner takes
    them); returns the steps, counting the labels given into ``counted``."""
    obs = np.asarray(episode.observations, dtype=np.float64)
    labels = reading.labels(episode)
    obs = reading.taught_rows(episode, obs.reshape(len(obs), -1))
    followed = reading.followed(episode)
    for t in range(len(labels)):
        x = reading.observations(obs[t])
        for i, (name, learner) in enumerate(learners.items()):
            tutor = None if np.isnan(labels[t, i]) else reading.action(name, labels[t, i])
            if tutor is None and not idle:
                continue
            learner.step(x, tutor, follow=bool(followed[t]) and tutor is None)  # as the world told its learners
            if counted is not None:
                counted[name] += tutor is not None
    return len(labels)
