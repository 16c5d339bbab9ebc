"""A kind's signals and learners as a dataset's spaces and columns, and a dataset's spaces as learners.

**Observations**: a ``Box`` of ``float64``, one column per signal in the kind's order, unbounded (a
signal's range is not declared); an absent signal (the arena's camera not seeing an artefact) is NaN.

**Actions**: one column per learner in the kind's order. A kind of one learner with a few consecutive
integer actions is ``Discrete(n, start)`` (the cart-pole's ``Discrete(2)``, the car's
``Discrete(3, start=-1)``); any other kind a ``Box`` of ``float64`` with each learner's bounds (the
rover's two wheels in [-100, 100]; a learner of choices between its least and greatest action). An idle
learner's action is its control's rest (what drove the simulation).

A dataset made elsewhere is read the other way (:func:`learner_spaces`): a ``Discrete`` action space is
one learner ``action``; a one-dimensional ``Box`` or ``MultiDiscrete`` one learner per column (``action``
alone, ``action_0``, ``action_1``, ... for several); its observations must be a one-dimensional ``Box``
(``obs_0``, ``obs_1``, ...) or a ``Discrete`` number (``obs_0``). Images, dictionaries and tuples are
refused with what they are.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from alex import Interval

from ..worlds.world import Choice, Control
from . import DatasetError


def observation_space(signals: Sequence[str]) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(len(signals),), dtype=np.float64)


def _contiguous(actions: Sequence[int]) -> bool:
    return sorted(actions) == list(range(min(actions), min(actions) + len(actions)))


def action_space(controls: Mapping[str, Control]) -> spaces.Space:
    """The dataset's action space of a kind's learners (see the module docstring)."""
    only = list(controls.values())
    if len(only) == 1 and isinstance(only[0], Choice) and _contiguous(only[0].actions):
        return spaces.Discrete(len(only[0].actions), start=min(only[0].actions))
    lows = [min(c.actions) if isinstance(c, Choice) else c.low for c in only]
    highs = [max(c.actions) if isinstance(c, Choice) else c.high for c in only]
    return spaces.Box(np.array(lows, dtype=np.float64), np.array(highs, dtype=np.float64), dtype=np.float64)


def observation_row(signals: Sequence[str], observations: Mapping[str, float]) -> list[float]:
    """The observations in the signals' order, an absent one NaN."""
    return [float(observations[s]) if s in observations else np.nan for s in signals]


def observations_of(signals: Sequence[str], row: np.ndarray) -> dict[str, float]:
    """A row (or one number) back as observations: a NaN (or non-finite) entry is an absent signal."""
    return {s: float(v) for s, v in zip(signals, np.atleast_1d(row)) if np.isfinite(v)}


def same_space(a: spaces.Space, b: spaces.Space) -> bool:
    """Whether two spaces hold the same actions (a ``Box``'s dtype aside: a float32 torque is a torque)."""
    if isinstance(a, spaces.Discrete) and isinstance(b, spaces.Discrete):
        return int(a.n) == int(b.n) and int(a.start) == int(b.start)
    if isinstance(a, spaces.Box) and isinstance(b, spaces.Box):
        return (a.shape == b.shape and np.allclose(a.low, b.low, equal_nan=True)
                and np.allclose(a.high, b.high, equal_nan=True))
    return False


def refuse_unusable(observation: spaces.Space, action: spaces.Space) -> None:
    """``DatasetError`` naming the space no learner can take: observations that are neither a flat vector
    nor one number (images, dicts, tuples), actions that are not ``Discrete``, a flat ``MultiDiscrete`` or
    a flat ``Box``."""
    flat = isinstance(observation, spaces.Box) and len(observation.shape) == 1
    if not (flat or isinstance(observation, spaces.Discrete)):
        what = f"a Box of shape {observation.shape} (an image?)" if isinstance(observation, spaces.Box) else observation
        raise DatasetError(f"its observation space is {what}: ALEX learns from a flat vector of numbers "
                           "(a one-dimensional Box, one signal per entry) or a Discrete number")
    if isinstance(action, (spaces.Box, spaces.MultiDiscrete)) and len(action.shape) == 1:
        return
    if not isinstance(action, spaces.Discrete):
        raise DatasetError(f"its action space is {action}: ALEX's learners take a Discrete action, or a "
                           "one-dimensional Box or MultiDiscrete (one learner per column)")


def signal_names(observation: spaces.Space) -> tuple[str, ...]:
    """``obs_0``, ``obs_1``, ...: one per entry of a flat ``Box``, one for a ``Discrete`` observation."""
    n = 1 if isinstance(observation, spaces.Discrete) else observation.shape[0]
    return tuple(f"obs_{i}" for i in range(n))


def learner_spaces(action: spaces.Space, actions: np.ndarray) -> dict[str, Any]:
    """For a dataset made elsewhere: per learner name, its ``action_space`` (a ``Box`` column with an
    infinite bound takes the range its recorded actions cover)."""
    if isinstance(action, spaces.Discrete):
        start = int(action.start)
        return {"action": frozenset(range(start, start + int(action.n)))}
    n = action.shape[0]
    names = ["action"] if n == 1 else [f"action_{i}" for i in range(n)]
    if isinstance(action, spaces.MultiDiscrete):
        return {name: frozenset(range(int(s0), int(s0) + int(k))) for name, s0, k in zip(names, action.start, action.nvec)}
    out: dict[str, Any] = {}
    for i, name in enumerate(names):
        low, high = float(action.low[i]), float(action.high[i])
        if not (np.isfinite(low) and np.isfinite(high)):
            column = actions[:, i] if actions.size else np.zeros(1)
            low = low if np.isfinite(low) else float(np.min(column))
            high = high if np.isfinite(high) else float(np.max(column))
        out[name] = Interval(low, high)
    return out


def action_columns(action: spaces.Space, actions: np.ndarray) -> np.ndarray:
    """A dataset's actions as a 2-D array, one column per learner."""
    a = np.asarray(actions)
    return a.reshape(len(a), 1) if a.ndim == 1 else a.reshape(len(a), -1)


def as_action(space: Any, value: float) -> Hashable:
    """A column's number as a learner's action: an integer for a set of actions, a float for a range."""
    return float(value) if isinstance(space, Interval) else int(round(float(value)))
