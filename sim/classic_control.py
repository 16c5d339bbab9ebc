"""Gymnasium's classic-control environments (CartPole, Acrobot, Pendulum) with named observations.

ALEX takes an observation as a dict of named signals; Gymnasium's environments return an array. A
:class:`ClassicControl` runs one of them as it is (``gymnasium.make(id).unwrapped``: the physics, its
spaces and its seeding, none of its wrappers) and names the array's entries. Two things it keeps itself,
because a world must be put back where it was after a restart and Gymnasium's wrappers keep them in
private fields:

- the steps of the episode, for the time limit (``max_steps``: the registered ``max_episode_steps`` by
  default, ``0`` for none);
- the last observation, the one that ``reset`` or ``step`` returned: :meth:`restore` puts the physical
  state back with it, so nothing is recomputed from the environment's private helpers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces


class ClassicControl:
    """One Gymnasium environment ``env_id`` whose observation entries are named ``signals``.

    ``reset`` and ``step`` follow Gymnasium's API (``(observation, info)`` and ``(observation, reward,
    terminated, truncated, info)``) with the observation as ``{signal: float}``; ``action_space`` is the
    environment's own, and ``observation_space`` a :class:`gymnasium.spaces.Dict` of one ``Box`` per signal.
    """

    def __init__(self, env_id: str, signals: Sequence[str], max_steps: int | None = None) -> None:
        self.env_id = env_id
        self.env = gymnasium.make(env_id).unwrapped
        box = self.env.observation_space
        if not isinstance(box, spaces.Box) or box.shape != (len(signals),):
            raise ValueError(f"{env_id}'s observations are {box}, not {len(signals)} named numbers {tuple(signals)}")
        self.signals = tuple(signals)
        self.observation_space = spaces.Dict({s: spaces.Box(float(lo), float(hi), dtype=np.float64)
                                              for s, lo, hi in zip(self.signals, box.low, box.high, strict=True)})
        self.action_space = self.env.action_space
        registered = gymnasium.spec(env_id).max_episode_steps
        self.max_steps = (registered or 0) if max_steps is None else max_steps
        self.steps = 0
        self.terminated = False
        self.observation: dict[str, float] = {}

    def _named(self, array: Any) -> dict[str, float]:
        return {s: float(v) for s, v in zip(self.signals, np.asarray(array, dtype=np.float64), strict=True)}

    @property
    def truncated(self) -> bool:
        return bool(self.max_steps) and self.steps >= self.max_steps and not self.terminated

    @property
    def done(self) -> bool:
        """The episode is over: terminated by the physics, or at the time limit."""
        return self.terminated or self.truncated

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, float], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.steps, self.terminated = 0, False
        self.observation = self._named(obs)
        return dict(self.observation), info

    def step(self, action: Any) -> tuple[dict[str, float], float, bool, bool, dict[str, Any]]:
        if self.done:
            raise RuntimeError(f"{self.env_id}'s episode is over: reset it before stepping")
        obs, reward, terminated, _, info = self.env.step(action)
        self.steps += 1
        self.terminated = bool(terminated)
        self.observation = self._named(obs)
        return dict(self.observation), float(reward), self.terminated, self.truncated, info

    @property
    def state(self) -> list[float]:
        """The physical state (Gymnasium's ``state`` attribute: what the next step starts from)."""
        return [float(v) for v in np.asarray(self.env.state, dtype=np.float64)]

    def restore(self, state: Sequence[float], observation: dict[str, float], steps: int = 0,
                terminated: bool = False) -> None:
        """Put the environment back at ``state``, showing ``observation`` (what was returned there), after
        ``steps`` of its episode. ``ValueError`` if they do not fit the environment (nothing changes)."""
        array = np.asarray(state, dtype=np.float64)
        current = np.asarray(self.env.state)
        if array.shape != current.shape or not np.all(np.isfinite(array)):
            raise ValueError(f"{self.env_id}'s state is {current.shape[0]} finite numbers, not {list(state)!r}")
        if set(observation) != set(self.signals) or not all(math.isfinite(float(v)) for v in observation.values()):
            raise ValueError(f"{self.env_id}'s observation names {self.signals}, not {sorted(observation)}")
        self.env.state = array  # (float64: a state kept after a step is; one kept at the start was float32)
        self.observation = {s: float(observation[s]) for s in self.signals}
        self.steps, self.terminated = int(steps), bool(terminated)
