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
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from alex import Alex

from ..kinds import WORLDS
from ..worlds.world import World
from . import DatasetError, MissingDataset, data_root, require_minari
from .export import META
from .spaces import (action_columns, action_space, as_action, learner_spaces, observations_of, refuse_unusable,
                     same_space)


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
    """The Minari dataset ``dataset_id`` (under ``directory`` or Minari's data root), or ``MissingDataset``."""
    minari = require_minari()
    with data_root(directory) as root:
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                return minari.load_dataset(dataset_id)
        except FileNotFoundError:
            there = sorted(minari.list_local_datasets()) if root.exists() else []
            raise MissingDataset(f"no Minari dataset {dataset_id!r} under {root}"
                                 + (f"; there: {', '.join(there)}" if there else " (none there)")) from None
        except ValueError as e:  # a malformed id
            raise DatasetError(f"cannot read dataset {dataset_id!r}: {e}") from None


def _kind_of(dataset: Any) -> type[World] | None:
    """The kind whose names the dataset takes: named by our metadata, or by its environment and spaces."""
    ours = dataset.storage.metadata.get(META)
    if isinstance(ours, Mapping) and ours.get("kind") in WORLDS:
        return WORLDS[ours["kind"]]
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
    episodes = list(dataset.iterate_episodes())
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


def teach_dataset(dataset_id: str, directory: str | None = None, seed: int = 0) -> Taught:
    """Fresh learners taught from every episode of dataset ``dataset_id`` in order (see the module
    docstring); ``seed`` seeds learners the dataset does not carry."""
    dataset = load(dataset_id, directory)
    episodes = _checked(dataset)
    kind = _kind_of(dataset)
    ours = dataset.storage.metadata.get(META) if kind is not None else None
    carried = isinstance(ours, Mapping) and ours.get("kind") == kind.kind  # type: ignore[union-attr]
    if kind is not None:
        signals: Sequence[str] = kind.signals
        if carried:
            learners = {n: Alex.from_dict(ours["learners"][n]["snapshot"]) for n in kind.learner_names}  # type: ignore[index]
        else:
            learners = kind(f"dataset {dataset_id}", seed, False).make_learners()
        spaces_ = {n: c.space for n, c in kind.controls.items()}
    else:
        signals = tuple(f"obs_{i}" for i in range(dataset.observation_space.shape[0]))
        all_actions = np.concatenate([action_columns(dataset.action_space, ep.actions) for ep in episodes])
        spaces_ = learner_spaces(dataset.action_space, all_actions)
        learners = {n: Alex(seed=seed * len(spaces_) + i, action_space=sp) for i, (n, sp) in enumerate(spaces_.items())}
    names = list(learners)
    taught = Taught(learners, tuple(signals), kind.kind if kind else None, labels={n: 0 for n in names})
    for ep in episodes:
        obs = np.asarray(ep.observations, dtype=np.float64)
        n = len(ep.actions)
        if carried and isinstance(ep.infos, Mapping) and "tutor" in ep.infos:
            labels = np.asarray(ep.infos["tutor"], dtype=np.float64).reshape(n, len(names))
        else:
            labels = action_columns(dataset.action_space, ep.actions).astype(np.float64)
        for t in range(n):
            x = observations_of(signals, obs[t])
            for i, name in enumerate(names):
                a = labels[t, i]
                tutor: Hashable | None = None if np.isnan(a) else as_action(spaces_[name], a)
                learners[name].step(x, tutor)
                taught.labels[name] += tutor is not None
        taught.episodes += 1
        taught.steps += n
    return taught
