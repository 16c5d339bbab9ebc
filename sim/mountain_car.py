"""The Mountain Car of the paper's section 4.1 (Moore 1990; Sutton & Barto), Gymnasium-style."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces


class MountainCar:
    """An under-powered car in a valley must reach the top of the right hill.

    **Observation** (a dict, as ALEX takes it):

    ======== ====== ===== ====
    name     min    max   unit
    ======== ====== ===== ====
    position -1.2   0.6   position along the track
    velocity -0.07  0.07  position per step
    ======== ====== ===== ====

    **Actions**: ``-1`` (left), ``0`` (neutral), ``1`` (right).

    **Transition** (paper 4.1.1, as written)::

        velocity <- velocity + action * force + cos(3 * position) * (-gravity)
        position <- position + velocity

    with ``force = 0.001`` and ``gravity = 0.0025``. The velocity is clipped to ``[-0.07, 0.07]`` and the
    position to ``[-1.2, 0.6]``; the car stops at the left wall (velocity 0 there when it moves left), as
    Gymnasium does. Note the order: the paper's velocity uses the position *before* the update.

    **Reward**: ``-1 + height``, the height being 0 at the lowest point of the valley
    (``height = 0.45 (sin(3 position) + 1)``, the track drawn by Gymnasium).

    **Start**: position -0.5, velocity 0 (paper), or with ``reset(options={"random": True})`` a position
    uniform in [-0.6, -0.4] (Gymnasium's start distribution), or any given ``position`` / ``velocity``.

    **End**: terminated when position >= 0.6; truncated after ``max_steps`` (default 1,000) steps.

    >>> env = MountainCar()
    >>> obs, info = env.reset()
    >>> obs
    {'position': -0.5, 'velocity': 0.0}
    >>> obs, reward, terminated, truncated, info = env.step(1)
    >>> round(obs["velocity"], 6)
    0.000823
    """

    force = 0.001
    gravity = 0.0025
    min_position = -1.2
    max_position = 0.6
    max_speed = 0.07
    goal_position = 0.6
    start_position = -0.5
    actions = (-1, 0, 1)

    #: Gymnasium's spaces of what ``reset`` / ``step`` return and ``step`` takes.
    observation_space = spaces.Dict({"position": spaces.Box(min_position, max_position, dtype=np.float64),
                                     "velocity": spaces.Box(-max_speed, max_speed, dtype=np.float64)})
    action_space = spaces.Discrete(3, start=-1)

    def __init__(self, max_steps: int = 1000) -> None:
        self.max_steps = max_steps
        self.position = self.start_position
        self.velocity = 0.0
        self.steps = 0
        self._rng = np.random.default_rng()

    @staticmethod
    def height(position: float) -> float:
        """Height of the track above the bottom of the valley."""
        return 0.45 * (math.sin(3 * position) + 1.0)

    @property
    def observation(self) -> dict[str, float]:
        """The current observation dict."""
        return {"position": self.position, "velocity": self.velocity}

    @property
    def done(self) -> bool:
        """Whether the goal is reached."""
        return self.position >= self.goal_position

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, float], dict]:
        """Start an episode; ``seed`` seeds the random start (the only randomness)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = options or {}
        if options.get("random"):
            self.position = float(self._rng.uniform(-0.6, -0.4))
        else:
            self.position = float(options.get("position", self.start_position))
        self.velocity = float(options.get("velocity", 0.0))
        for name, v, lo, hi in (("position", self.position, self.min_position, self.max_position),
                                ("velocity", self.velocity, -self.max_speed, self.max_speed)):
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"start {name} {v!r} is outside [{lo}, {hi}]")
        self.steps = 0
        return self.observation, {}

    def step(self, action: int) -> tuple[dict[str, float], float, bool, bool, dict]:
        """Apply one action; returns ``(observation, reward, terminated, truncated, info)``."""
        if action not in self.actions:
            raise ValueError(f"action {action!r} is not one of {self.actions}")
        v = self.velocity + action * self.force + math.cos(3 * self.position) * (-self.gravity)
        v = min(max(v, -self.max_speed), self.max_speed)
        p = min(max(self.position + v, self.min_position), self.max_position)
        if p == self.min_position and v < 0:
            v = 0.0
        self.position, self.velocity = p, v
        self.steps += 1
        terminated = self.done
        truncated = not terminated and self.steps >= self.max_steps
        return self.observation, -1.0 + self.height(p), terminated, truncated, {}
