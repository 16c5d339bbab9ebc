"""The Mountain Car experiment (paper Algorithm 3), and a generalisation test beyond the paper.

The paper: the virtual tutor (Algorithm 2) demonstrates the task once from (-0.5, 0) while ALEX
observes ``position`` and ``velocity`` and the tutor's action; then ALEX drives alone from the same
start, with the tutor deactivated. Its measure is likeness: ALEX should take as many steps as the tutor.

>>> result = run(seed=0)
>>> result.tutor_steps, result.alex_steps <= result.tutor_steps + 2
(126, True)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from alex import Alex

from ..mountain_car import MountainCar
from ..tutors import mountain_car_tutor

#: An autonomous run that has not reached the goal after this many steps has failed.
MAX_STEPS = 1000
#: The learner's parameters: the defaults, with the action space of the car.
LEARNER_PARAMS: Mapping[str, Any] = {"action_space": MountainCar.actions}


def make_learner(seed: int | None = 0) -> Alex:
    """The ALEX instance controlling the car's motor."""
    return Alex(seed=seed, **LEARNER_PARAMS)


@dataclass
class Episode:
    """One run of the car: the steps taken, whether it reached the goal, and what happened."""

    steps: int
    reached: bool
    positions: list[float] = field(default_factory=list)
    velocities: list[float] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)


def episode(env: MountainCar, learner: Alex | None, *, tutor: bool, start: Mapping[str, float] | None = None,
            max_steps: int = MAX_STEPS) -> Episode:
    """Run one episode (Algorithm 3). With ``tutor`` the virtual tutor demonstrates to ``learner``;
    without it ``learner`` drives alone; with no learner the tutor drives alone (the reference)."""
    obs, _ = env.reset(options=dict(start) if start else None)
    ep = Episode(steps=0, reached=False)
    while not env.done and ep.steps < max_steps:
        ep.positions.append(obs["position"])
        ep.velocities.append(obs["velocity"])
        if learner is None:
            action = mountain_car_tutor(obs)
        else:
            action = learner.step(obs, mountain_car_tutor(obs) if tutor else None)
            if action is None:  # nothing demonstrated yet: the car coasts
                action = 0
        ep.actions.append(int(action))
        obs, *_ = env.step(action)
        ep.steps += 1
    ep.reached = env.done
    return ep


@dataclass
class Result:
    """What ``python -m sim mountain-car`` prints."""

    tutor_steps: int
    alex_steps: int
    agents: int
    alex_reached: bool
    created: int
    destroyed: int
    median_width: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return asdict(self)


def median_relative_widths(learner: Alex, domains: Mapping[str, tuple[float, float]] | None = None) -> dict[str, float]:
    """Median width of the agents' validity ranges per signal, relative to the signal's domain.

    The domain is the learner's observed one unless ``domains`` gives it.
    """
    out = {}
    for s in learner.signals:
        lo, hi = (domains or {}).get(s, learner.domain(s))
        widths = [a.ranges[s].width / (hi - lo) for a in learner.agents if s in a.ranges]
        out[s] = float(np.median(widths)) if widths else float("nan")
    return out


def run(seed: int = 0) -> Result:
    """The paper's experiment; see :func:`run_full` for the learner and trajectories too."""
    return run_full(seed)[0]


def run_full(seed: int = 0) -> tuple[Result, Alex, Episode, Episode]:
    """One demonstration from (-0.5, 0), then ALEX alone from the same start."""
    env = MountainCar(max_steps=MAX_STEPS)
    env.reset(seed=seed)
    learner = make_learner(seed)
    demo = episode(env, learner, tutor=True)
    alone = episode(env, learner, tutor=False)
    result = Result(
        tutor_steps=demo.steps, alex_steps=alone.steps, agents=len(learner.agents), alex_reached=alone.reached,
        created=learner.created_count, destroyed=learner.destroyed_count,
        median_width=median_relative_widths(learner),
    )
    return result, learner, demo, alone


@dataclass
class Generalisation:
    """ALEX from unseen random starts after a few demonstrations from random starts."""

    demonstrations: int
    starts: int
    reached: int
    mean_ratio: float  # ALEX's steps over the tutor's from the same start, over the starts reached
    ratios: list[float]


def generalisation(seed: int = 0, demonstrations: int = 3, starts: int = 20) -> Generalisation:
    """Demonstrate from ``demonstrations`` random starts in [-0.6, -0.4], test from ``starts`` others."""
    rng = np.random.default_rng(seed)
    env = MountainCar(max_steps=MAX_STEPS)
    learner = make_learner(seed)
    for _ in range(demonstrations):
        episode(env, learner, tutor=True, start={"position": float(rng.uniform(-0.6, -0.4))})
    ratios = []
    for _ in range(starts):
        start = {"position": float(rng.uniform(-0.6, -0.4))}
        ref = episode(env, None, tutor=True, start=start)
        alone = episode(env, learner, tutor=False, start=start)
        if alone.reached:
            ratios.append(alone.steps / ref.steps)
    return Generalisation(demonstrations, starts, len(ratios), float(np.mean(ratios)) if ratios else float("nan"), ratios)
