"""The learner's parameters: the paper's constants and the choices the paper leaves open.

One frozen :class:`Parameters` per learner; :class:`alex.Alex` takes them as keyword arguments and shows
each under its own name. The modules that act on a learner's state read them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import confidence
from .actions import Interval, make_action_space
from .local_models import ACTION_MODELS

#: When no agent is valid or validable and the tutor is idle: ``guess`` (the nearest agent acts),
#: ``maintain`` (the last action goes on) or ``ask`` (the last action goes on and the tutor is asked).
AUTONOMY_MODES = ("guess", "maintain", "ask")


@dataclass(frozen=True)
class Parameters:
    """See the table in :class:`alex.Alex`'s docstring."""

    alpha: float = confidence.ALPHA
    initial_confidence: float = confidence.INITIAL
    death_threshold: float = confidence.DEATH_THRESHOLD
    initial_width: float = 0.0
    delta_init: float = 0.02
    delta_min: float = 0.001
    delta_max: float = 0.2
    extend_previous: bool = True
    condense: bool = True
    autonomy: str = "guess"
    guess_neighbours: int = 3
    learn_in_autonomy: bool = False
    action_tolerance: float = 0.0
    stall_repeats: int = 2
    relevance_rate: float = 0.05
    memory: int = 4096
    doubt: int = 0
    action_resolution: float = 0.05
    action_model: str = "linear"
    action_space: Any = None
    seed: int | None = None

    def __post_init__(self) -> None:
        for name, lo, hi in (("alpha", 0.0, 1.0), ("initial_confidence", 0.0, 1.0), ("death_threshold", 0.0, 1.0),
                             ("initial_width", 0.0, np.inf), ("delta_init", 0.0, np.inf), ("delta_min", 0.0, np.inf),
                             ("delta_max", 0.0, np.inf), ("action_tolerance", 0.0, np.inf),
                             ("relevance_rate", 0.0, 1.0), ("action_resolution", 0.0, 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or not lo <= v <= hi:
                raise ValueError(f"{name} must be a number in [{lo}, {hi}], not {v!r}")
            object.__setattr__(self, name, float(v))
        if self.delta_min > self.delta_max:
            raise ValueError(f"delta_min {self.delta_min} must not exceed delta_max {self.delta_max}")
        for name in ("stall_repeats", "memory", "doubt"):
            r = getattr(self, name)
            if isinstance(r, bool) or not isinstance(r, int) or r < 0:
                raise ValueError(f"{name} must be a non-negative int (0: off), not {r!r}")
        k = self.guess_neighbours
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"guess_neighbours must be a positive int (1: the nearest agent alone), not {k!r}")
        if self.action_model not in ACTION_MODELS:
            raise ValueError(f"action_model must be one of {ACTION_MODELS}, not {self.action_model!r}")
        if self.autonomy not in AUTONOMY_MODES:
            hint = " ('nearest' is now called 'guess')" if self.autonomy == "nearest" else ""
            raise ValueError(f"autonomy must be one of {AUTONOMY_MODES}, not {self.autonomy!r}{hint}")
        seed = self.seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"seed must be a non-negative int or None, not {seed!r}")
        object.__setattr__(self, "extend_previous", bool(self.extend_previous))
        object.__setattr__(self, "condense", bool(self.condense))
        object.__setattr__(self, "learn_in_autonomy", bool(self.learn_in_autonomy))
        object.__setattr__(self, "action_space", make_action_space(self.action_space))

    @property
    def continuous(self) -> bool:
        """Whether the actions are an :class:`alex.Interval`: each agent's action then follows the tutor's
        (a running mean of the actions it was confirmed on)."""
        return isinstance(self.action_space, Interval)

    @property
    def same_tolerance(self) -> float:
        """Within how much two numeric actions are the same action: ``action_tolerance``, and on an
        :class:`alex.Interval` at least ``action_resolution`` of its width."""
        space = self.action_space
        if isinstance(space, Interval):
            return max(self.action_tolerance, self.action_resolution * (space.high - space.low))
        return self.action_tolerance

    def clamps(self, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per signal, from its domain width: the least and the greatest step of every tracker."""
        return self.delta_min * scale, self.delta_max * scale

    def widths(self, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per signal, from its domain width: a new range's half-width, a new tracker's step, and the
        clamps of every step."""
        dmin, dmax = self.clamps(scale)
        return self.initial_width * scale, np.clip(self.delta_init * scale, dmin, dmax), dmin, dmax


NAMES = tuple(Parameters.__dataclass_fields__)
