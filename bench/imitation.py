"""How well ALEX imitates a tutor beside standard learners given the same demonstrations and corrections.

Four imitators see exactly the same tutor episodes and the same correction rule, on test starts none
of them was shown:

- **ALEX**: ``Alex(seed=..., action_space=...)`` with the library's defaults (for the rover exactly
  :func:`sim.experiments.rover.make_learners`), called ``step(x, tutor)`` on labelled steps and
  ``step(x)`` on every step it acts itself, as it is used;
- **tree**: scikit-learn's ``DecisionTreeClassifier`` / ``DecisionTreeRegressor`` (defaults), refit on all
  labels so far before the next prediction after new ones; an absent signal is NaN (native support);
- **1-NN**: a ``Pipeline`` of ``StandardScaler`` and ``KNeighborsClassifier(1)`` / ``KNeighborsRegressor(1)``,
  with ``SimpleImputer(add_indicator=True)`` first where a signal can be absent (the classifier with
  ``weights="distance"``: the same predictions with one neighbour, at half the cost of a call);
- **hoeffding**: river's ``HoeffdingTreeClassifier`` / ``HoeffdingTreeRegressor`` (defaults), learning
  online with ``learn_one``; like ALEX it takes dicts where an absent signal is a missing key.

Tasks: Gymnasium's ``MountainCar-v0`` (the tutor pushes in the direction of the velocity; figure: steps
to the goal and goals reached; also with two pure-noise signals, and with the velocity absent on 20% of
steps), ``CartPole-v1`` (a linear state-feedback tutor; figure: episode length), ``Acrobot-v1`` (the tutor pumps
along the second joint's velocity, :func:`sim.tutors.acrobot_tutor`; figure: steps until the tip crosses the
line, at most 500), ``Pendulum-v1``
(energy-shaping swing-up and PD at the top, continuous torque; figure: return), ``LunarLander-v3``
with Gymnasium's own heuristic pilot as the tutor (``gymnasium.envs.box2d.lunar_lander.heuristic``;
figure: return), on its four discrete engines and continuous (``lunar-continuous``: the main and the
lateral throttle, one learner each, as the paper gives one ALEX to each effector; sizes are both
learners'), and the rover of ``sim/`` with its two scripted tutors (figure: boxes per 5-minute
autonomous window, beside the tutor's own windows from :func:`sim.experiments.rover.tutor_reference`).

Protocols: **demonstrations** (1, 3 and 10 tutor episodes; for the rover the 5-minute demonstration)
and **supervised** correction (DAgger-style, interactive: after one demonstration the learner acts and
the tutor gives its action only on the steps where it disagrees, which is then applied and learnt; a
torque disagrees when more than 10% of its range away; evaluated after 1 and 3 such episodes; for the
rover the 5 supervised minutes of ``sim/experiments/rover.py`` with ``rover.agree``). Labels are the
demonstration steps plus the corrections. Test starts are Gymnasium seeds 10,000 on, never used for
training; every figure is averaged over the test starts and over ``--repeats`` training draws (each
draw: other demonstration and correction episodes, other learner seeds). A test episode starts from a
copy of the trained learner, so no test teaches the next one. The rover is the paper's continuous
session: one draw per seed (by default seeds 0-2, one 5-minute window each), its autonomous windows
follow the training in the same world; ALEX's boxes there are those of ``python -m sim rover``.

Printed: one table of the figures (the tutor's own on the same test starts in the last column), one of
the microseconds per decision of each learner (its ``step`` calls in the test episodes of this run) and
its size (ALEX: Context agents; tree: nodes; 1-NN: stored samples; hoeffding: nodes; the rover: both
wheels), with where ALEX's test decisions came from (valid or validable agents, a guess recalling the
nearest demonstrated situation, or the last action kept). Beside each row of figures, whether ALEX's
figure plus one standard error reaches the better of the tree and the 1-NN, and whether its agents are at
most a fifth of the labels (``verdict`` in the JSON). One PNG per task
in ``--out``: the figure against the demonstrations and against the labels used, one line per learner,
the tutor as a horizontal line.

Why: ALEX's claim is learning from few demonstrations, on the spot, with signals that come and go; the
standard answers to the same problem, given the same data, say what that is worth.

Run: ``make bench`` or ``python bench/imitation.py [--tasks cartpole rover] [--tests 20] [--repeats 2]
[--rover-seeds 3] [--windows 1] [--json FILE] [--out DIR]``; ``--quick`` is a smoke run (about 2 minutes). The default
run takes about 20 minutes on two slow 2 GHz cores (one is used), most of it in scikit-learn's per-call
overhead: a single-sample ``predict`` costs about 0.5 ms for a tree there and 2-6 ms for the 1-NN
pipeline (its ``SimpleImputer`` retries ``import pandas`` at every call where pandas is not installed).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from river import tree as river_tree
from sklearn.impute import SimpleImputer
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

from alex import Alex, Interval
from sim.arena import OBSERVATIONS, WHEELS
from sim import tutors
from sim.experiments import rover

LEARNERS = ("ALEX", "tree", "1-NN", "hoeffding")
TUTOR = "tutor"
#: Where ALEX's action came from when it acted (:attr:`alex.Decision.source`): a valid agent, a validable
#: one, a guess (none of them: the nearest agent), or the last action kept (no agent with the signals present).
SOURCES = {"valid": "valid", "validable": "validable", "guess": "guess", "maintain": "kept", "none": "kept"}
SHARES = ("valid", "validable", "guess", "kept")
#: Test starts are Gymnasium seeds from here; training episodes of draw ``r`` use seeds ``100 r + j``.
TEST_SEED0 = 10_000
DEMOS = (1, 3, 10)
CORRECTION_EPISODES = (1, 3)
#: The continuous tutor disagrees when the learner's action is this share of the action range away.
CONTINUOUS_TOLERANCE = 0.1


# -- the imitators ---------------------------------------------------------------------------------------

class Imitator:
    """The one interface every task drives, mirroring :meth:`alex.Alex.step`.

    ``step(x, a)`` with a tutor action learns it and returns it; ``step(x)`` returns the learner's own
    action; ``propose(x)`` is what ``step(x)`` would return and changes nothing. ``x`` maps signal names
    to numbers; an absent signal is a missing key. Calls are timed into ``seconds`` / ``calls`` and, for
    ALEX, the source of each own action counted into ``sources`` (``reset_meter`` starts afresh).
    """

    name: ClassVar[str] = ""

    def __init__(self, bounds: tuple[float, float] | None = None) -> None:
        #: A continuous action space: a regressor's output (a mean of labels, say 100.00000000000007) is
        #: clipped into it, as a user driving an effector would.
        self.bounds = bounds
        self.reset_meter()

    def _clip(self, action: Hashable | None) -> Hashable | None:
        if self.bounds is None or action is None:
            return action
        return min(max(float(action), self.bounds[0]), self.bounds[1])  # type: ignore[arg-type]

    def reset_meter(self) -> None:
        self.seconds, self.calls, self.sources = 0.0, 0, Counter()

    def step(self, x: Mapping[str, float], tutor_action: Hashable | None = None,
             follow: bool = False) -> Hashable | None:
        """``follow``: :meth:`alex.Alex.step`'s (told that the joint command would be none the tutor gave);
        only ALEX has a memory of demonstrated situations to follow, the others decide as they would."""
        start = time.perf_counter()
        applied = self._follow(x) if follow and tutor_action is None else self._step(x, tutor_action)
        if tutor_action is None:
            applied = self._clip(applied)
        self.seconds += time.perf_counter() - start
        self.calls += 1
        if tutor_action is None and self.source is not None:
            self.sources[self.source] += 1
        return applied

    def propose(self, x: Mapping[str, float], guess: bool = True) -> Hashable | None:
        """``guess=False``: :meth:`alex.Alex.propose`'s (``None`` where no agent is valid or validable); the
        others always have an answer, so it is their proposal."""
        start = time.perf_counter()
        proposal = self._clip(self._propose(x) if guess else self._known(x))
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return proposal

    @property
    def source(self) -> str | None:
        """Where the last own action came from (only ALEX knows)."""
        return None

    def settle(self) -> None:
        """Do pending work now (a lazy refit), so that it is not timed as a test decision."""

    def size(self) -> int:
        raise NotImplementedError

    def _step(self, x: Mapping[str, float], tutor_action: Hashable | None) -> Hashable | None:
        raise NotImplementedError

    def _propose(self, x: Mapping[str, float]) -> Hashable | None:
        raise NotImplementedError

    def _follow(self, x: Mapping[str, float]) -> Hashable | None:
        return self._step(x, None)

    def _known(self, x: Mapping[str, float]) -> Hashable | None:
        return self._propose(x)


class AlexImitator(Imitator):
    """ALEX as it is used: every step goes through :meth:`alex.Alex.step`, idle ones too."""

    name = "ALEX"

    def __init__(self, alex: Alex) -> None:
        super().__init__()
        self.alex = alex

    def _step(self, x, tutor_action):
        return self.alex.step(x, tutor_action)

    def _propose(self, x):
        return self.alex.propose(x)

    def _follow(self, x):
        return self.alex.step(x, follow=True)

    def _known(self, x):
        return self.alex.propose(x, guess=False)

    @property
    def last_decision(self):
        """The learner's last :class:`alex.Decision` (the rover's session reads where agents are born)."""
        return self.alex.last_decision

    @property
    def agents(self):
        return self.alex.agents

    @property
    def source(self) -> str | None:
        d = self.alex.last_decision
        return None if d is None else d.source

    def size(self) -> int:
        return len(self.alex.agents)


class SklearnImitator(Imitator):
    """A scikit-learn estimator refit from scratch on all labels so far, lazily: before the next
    prediction after new labels (a batch learner has no other way to take a correction in).

    Features in the fixed order ``features``; an absent signal is NaN. A ``step(x)`` right after
    ``propose(x)`` on the same observation, with no label in between, reuses that prediction.
    """

    def __init__(self, model: Any, features: Sequence[str], bounds: tuple[float, float] | None = None) -> None:
        super().__init__(bounds)
        self.model, self.features = model, tuple(features)
        self._rows: list[list[float]] = []
        self._labels: list[Hashable] = []
        self._fitted = 0
        self._last: tuple[bytes, Hashable] | None = None

    def row(self, x: Mapping[str, float]) -> np.ndarray:
        return np.array([[x.get(f, np.nan) for f in self.features]], dtype=float)

    def _step(self, x, tutor_action):
        if tutor_action is None:
            return self._propose(x)
        self._rows.append(self.row(x)[0].tolist())
        self._labels.append(tutor_action)
        return tutor_action

    def _propose(self, x):
        r = self.row(x)
        key = r.tobytes()
        if self._last is not None and self._last[0] == key and self._fitted == len(self._labels):
            return self._last[1]
        self.settle()
        if not self._labels:
            return None
        out = self.model.predict(r)[0].item()
        self._last = (key, out)
        return out

    def settle(self) -> None:
        if self._fitted != len(self._labels):
            self.model.fit(np.array(self._rows), np.array(self._labels))
            self._fitted = len(self._labels)

    @property
    def labels(self) -> int:
        return len(self._labels)


class TreeImitator(SklearnImitator):
    name = "tree"

    def size(self) -> int:
        self.settle()
        return int(self.model.tree_.node_count) if self._labels else 0


class NearestImitator(SklearnImitator):
    name = "1-NN"

    def size(self) -> int:
        self.settle()
        return int(self.model[-1].n_samples_fit_) if self._labels else 0


class RiverImitator(Imitator):
    """A river model learning each label at once with ``learn_one``; it takes the dicts as they come."""

    name = "hoeffding"

    def __init__(self, model: Any, bounds: tuple[float, float] | None = None) -> None:
        super().__init__(bounds)
        self.model = model

    def _step(self, x, tutor_action):
        if tutor_action is None:
            return self._propose(x)
        self.model.learn_one(x, tutor_action)
        return tutor_action

    def _propose(self, x):
        return self.model.predict_one(x)

    def size(self) -> int:
        return int(self.model.n_nodes)


class JointImitator(Imitator):
    """One imitator per effector of a task whose action has several parts (a lander's two engines), as
    the paper gives one ALEX to each effector: an action is a tuple with one entry per effector."""

    def __init__(self, parts: Mapping[str, Imitator]) -> None:
        self.parts = dict(parts)
        self.name = next(iter(self.parts.values())).name
        super().__init__()

    def reset_meter(self) -> None:
        for part in getattr(self, "parts", {}).values():
            part.reset_meter()

    seconds = property(lambda self: sum(p.seconds for p in self.parts.values()))
    calls = property(lambda self: sum(p.calls for p in self.parts.values()))
    sources = property(lambda self: sum((p.sources for p in self.parts.values()), Counter()))

    def step(self, x: Mapping[str, float], tutor_action: Hashable | None = None,
             follow: bool = False) -> Hashable | None:
        actions = [None] * len(self.parts) if tutor_action is None else list(tutor_action)  # type: ignore[arg-type]
        out = tuple(p.step(x, a, follow) for p, a in zip(self.parts.values(), actions))
        return None if any(a is None for a in out) else out

    def propose(self, x: Mapping[str, float], guess: bool = True) -> Hashable | None:
        out = tuple(p.propose(x, guess) for p in self.parts.values())
        return None if any(a is None for a in out) else out

    def settle(self) -> None:
        for p in self.parts.values():
            p.settle()

    def size(self) -> int:
        return sum(p.size() for p in self.parts.values())


Bounds = tuple[float, float] | None


def make_tree(continuous: bool, features: Sequence[str], seed: int, bounds: Bounds = None) -> TreeImitator:
    model = DecisionTreeRegressor(random_state=seed) if continuous else DecisionTreeClassifier(random_state=seed)
    return TreeImitator(model, features, bounds)


def make_nearest(continuous: bool, features: Sequence[str], absent: bool, bounds: Bounds = None) -> NearestImitator:
    """Standardised 1-NN; with signals that can be absent, imputed with an indicator of absence first."""
    steps: list[tuple[str, Any]] = [("impute", SimpleImputer(add_indicator=True))] if absent else []
    # With one neighbour, distance weights give exactly the default's predictions; they skip scipy's mode,
    # which made a classifier's single-sample predict twice as slow.
    knn = KNeighborsRegressor(1) if continuous else KNeighborsClassifier(1, weights="distance")
    steps += [("scale", StandardScaler()), ("knn", knn)]
    return NearestImitator(Pipeline(steps), features, bounds)


def make_hoeffding(continuous: bool, bounds: Bounds = None) -> RiverImitator:
    model = river_tree.HoeffdingTreeRegressor() if continuous else river_tree.HoeffdingTreeClassifier()
    return RiverImitator(model, bounds)


# -- the Gymnasium tasks ---------------------------------------------------------------------------------

def mountain_car_tutor(state: np.ndarray) -> int:
    """The paper's virtual tutor (:func:`sim.tutors.mountain_car_tutor`) in gym's actions: 0 left, 2 right."""
    return 1 + tutors.mountain_car_tutor({"velocity": float(state[1])})


def cartpole_tutor(state: np.ndarray) -> int:
    """:func:`sim.tutors.cartpole_tutor` on gym's state vector."""
    return tutors.cartpole_tutor(dict(zip(tutors.CARTPOLE_SIGNALS, (float(v) for v in state), strict=True)))


def acrobot_tutor(state: np.ndarray) -> int:
    """:func:`sim.tutors.acrobot_tutor` (pump along the second joint's velocity) in gym's actions: 0 is a
    torque of -1, 2 of +1."""
    return 1 + tutors.acrobot_tutor({"theta2_dot": float(state[5])})


def pendulum_tutor(state: np.ndarray) -> float:
    """:func:`sim.tutors.pendulum_tutor` on gym's observation vector."""
    cos, sin, omega = (float(v) for v in state)
    return tutors.pendulum_tutor({"cos_theta": cos, "sin_theta": sin, "angular_velocity": omega})


@dataclass(frozen=True)
class GymTask:
    """A Gymnasium environment, its tutor (which sees the true state) and how learners observe it."""

    name: str
    env_id: str
    signals: tuple[str, ...]  # names of the observation vector's entries
    tutor: Callable[[np.ndarray], Hashable]
    actions: Any  # ALEX's action_space
    figure: str  # "steps" (to the goal), "length" or "return"
    continuous: bool = False
    noise: tuple[str, ...] = ()  # pure-noise signals, uniform in [-1, 1] at each step
    absent: Mapping[str, float] = field(default_factory=dict)  # signal -> probability it is missing at a step
    #: A continuous action of several parts: one learner per part (the paper's one ALEX per effector),
    #: each on ``actions``; the action is then a tuple in this order.
    effectors: tuple[str, ...] = ()
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def make_env(self) -> gym.Env:
        return gym.make(self.env_id, **self.env_kwargs)

    @property
    def features(self) -> tuple[str, ...]:
        return self.signals + self.noise

    def observe(self, state: np.ndarray, rng: np.random.Generator) -> dict[str, float]:
        x = {s: float(v) for s, v in zip(self.signals, state)}
        for n in self.noise:
            x[n] = float(rng.uniform(-1.0, 1.0))
        for s, p in self.absent.items():
            if rng.random() < p:
                del x[s]
        return x

    def to_env(self, action: Hashable | None) -> Any:
        if action is None:
            raise ValueError(f"{self.name}: a learner gave no action after its demonstration")
        if self.continuous:
            lo, hi = self.actions.low, self.actions.high
            parts = action if self.effectors else (action,)
            return np.array([min(hi, max(lo, float(a))) for a in parts], dtype=np.float32)  # type: ignore[union-attr]
        return int(action)  # type: ignore[call-overload]

    def disagree(self, proposal: Hashable | None, action: Hashable) -> bool:
        """Whether the tutor corrects: another action; continuous, more than 10% of the range apart."""
        if proposal is None:
            return True
        if self.continuous:
            span = self.actions.high - self.actions.low
            pairs = zip(proposal, action) if self.effectors else ((proposal, action),)  # type: ignore[call-overload]
            return any(abs(float(p) - float(a)) > CONTINUOUS_TOLERANCE * span for p, a in pairs)
        return proposal != action


class _Lander:
    """What Gymnasium's lander heuristic reads of its environment: whether the engines are throttled."""

    def __init__(self, continuous: bool) -> None:
        self.continuous = continuous

    @property
    def unwrapped(self) -> _Lander:
        return self


def lunar_tutor(continuous: bool) -> Callable[[np.ndarray], Hashable]:
    """Gymnasium's own heuristic lander pilot (``gymnasium.envs.box2d.lunar_lander.heuristic``): an
    engine (0 none, 1 left, 2 main, 3 right), or the two engines' throttles in [-1, 1] (main, lateral)."""
    from gymnasium.envs.box2d.lunar_lander import heuristic

    lander = _Lander(continuous)
    if continuous:
        return lambda state: tuple(float(a) for a in heuristic(lander, state))
    return lambda state: int(heuristic(lander, state))


MC_SIGNALS = ("position", "velocity")
ACROBOT_SIGNALS = ("cos_theta1", "sin_theta1", "cos_theta2", "sin_theta2", "theta1_dot", "theta2_dot")
LUNAR_SIGNALS = ("x", "y", "vx", "vy", "angle", "angular_velocity", "left_leg", "right_leg")
GYM_TASKS = {
    t.name: t
    for t in (
        GymTask("mountaincar", "MountainCar-v0", MC_SIGNALS, mountain_car_tutor, {0, 1, 2}, "steps"),
        GymTask("mountaincar-noise", "MountainCar-v0", MC_SIGNALS, mountain_car_tutor, {0, 1, 2}, "steps",
                noise=("noise_a", "noise_b")),
        GymTask("mountaincar-absent", "MountainCar-v0", MC_SIGNALS, mountain_car_tutor, {0, 1, 2}, "steps",
                absent={"velocity": 0.2}),
        GymTask("cartpole", "CartPole-v1", ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"),
                cartpole_tutor, {0, 1}, "length"),
        GymTask("pendulum", "Pendulum-v1", ("cos_theta", "sin_theta", "angular_velocity"), pendulum_tutor,
                Interval(-2.0, 2.0), "return", continuous=True),
        GymTask("acrobot", "Acrobot-v1", ACROBOT_SIGNALS, acrobot_tutor, {0, 1, 2}, "steps"),
        GymTask("lunar", "LunarLander-v3", LUNAR_SIGNALS, lunar_tutor(False), {0, 1, 2, 3}, "return"),
        GymTask("lunar-continuous", "LunarLander-v3", LUNAR_SIGNALS, lunar_tutor(True), Interval(-1.0, 1.0), "return",
                continuous=True, effectors=("main", "lateral"), env_kwargs={"continuous": True}),
    )
}
ROVER_TASKS = {f"rover-{kind}": kind for kind in rover.TUTORS}
TASKS = tuple(GYM_TASKS) + tuple(ROVER_TASKS)


def gym_learners(task: GymTask, seed: int) -> dict[str, Imitator]:
    """Fresh imitators for ``task``, seeded by the training draw (one per effector where it has several)."""
    continuous, features = task.continuous, task.features
    bounds = (task.actions.low, task.actions.high) if continuous else None

    def each(k: int) -> tuple[Imitator, ...]:
        return (AlexImitator(Alex(seed=seed * 8 + k, action_space=task.actions)),
                make_tree(continuous, features, seed * 8 + k, bounds),
                make_nearest(continuous, features, bool(task.absent), bounds), make_hoeffding(continuous, bounds))

    if not task.effectors:
        return {i.name: i for i in each(0)}
    parts = [each(k) for k in range(len(task.effectors))]
    joint = [JointImitator(dict(zip(task.effectors, column))) for column in zip(*parts)]
    return {i.name: i for i in joint}


# -- episodes ---------------------------------------------------------------------------------------------

@dataclass
class Episode:
    total: float  # the return
    steps: int
    terminated: bool  # MountainCar: the goal reached


Policy = Callable[[np.ndarray, dict[str, float]], Hashable | None]


def run_episode(env: gym.Env, task: GymTask, seed: int, policy: Policy) -> Episode:
    """One episode from ``env.reset(seed=seed)``; ``policy(state, observations)`` gives the action.

    The noise and the absences are drawn from a generator seeded by ``seed`` too, so that every learner
    sees the same observations wherever it goes the same way.
    """
    state, _ = env.reset(seed=seed)
    rng = np.random.default_rng([seed, 1])
    total, steps = 0.0, 0
    while True:
        action = policy(state, task.observe(state, rng))
        state, reward, terminated, truncated, _ = env.step(task.to_env(action))
        total, steps = total + float(reward), steps + 1
        if terminated or truncated:
            return Episode(total, steps, bool(terminated))


def demonstration(env: gym.Env, task: GymTask, seed: int) -> list[tuple[dict[str, float], Hashable]]:
    """The tutor's episode from ``seed``, as the labelled observations every learner is then taught."""
    shown: list[tuple[dict[str, float], Hashable]] = []

    def tutor(state: np.ndarray, x: dict[str, float]) -> Hashable:
        action = task.tutor(state)
        shown.append((x, action))
        return action

    run_episode(env, task, seed, tutor)
    return shown


def teach(learner: Imitator, shown: Iterable[tuple[dict[str, float], Hashable]]) -> int:
    """Every step of a demonstration as a labelled step; returns the labels given."""
    n = 0
    for x, action in shown:
        learner.step(x, action)
        n += 1
    return n


def corrected_episode(env: gym.Env, task: GymTask, seed: int, learner: Imitator) -> tuple[int, int]:
    """The learner acts; the tutor gives its action only where the learner's proposal disagrees, and that
    action is applied and learnt. Returns ``(corrections, steps)``."""
    corrections = 0

    def act(state: np.ndarray, x: dict[str, float]) -> Hashable | None:
        nonlocal corrections
        action = task.tutor(state)
        if task.disagree(learner.propose(x), action):
            corrections += 1
            return learner.step(x, action)
        return learner.step(x)

    episode = run_episode(env, task, seed, act)
    return corrections, episode.steps


# -- results ------------------------------------------------------------------------------------------------

@dataclass
class Cell:
    """One learner (or the tutor) at one budget, over the test starts and the training draws."""

    scores: list[float] = field(default_factory=list)  # per test episode (rover: per window): the figure
    reached: list[bool] = field(default_factory=list)
    labels: list[int] = field(default_factory=list)  # per draw: demonstration steps + corrections
    corrections: list[int] = field(default_factory=list)  # per draw
    sizes: list[int] = field(default_factory=list)  # per draw
    seconds: float = 0.0
    calls: int = 0
    sources: Counter = field(default_factory=Counter)

    def metered(self, learner: Imitator) -> None:
        self.seconds += learner.seconds
        self.calls += learner.calls
        for s, n in learner.sources.items():
            self.sources[SOURCES.get(s, s)] += n

    @property
    def mean(self) -> float:
        return float(np.mean(self.scores)) if self.scores else math.nan

    @property
    def se(self) -> float:
        """The standard error of the figure (over test episodes x draws; rover: windows)."""
        n = len(self.scores)
        return float(np.std(self.scores, ddof=1) / math.sqrt(n)) if n > 1 else math.nan

    @property
    def us(self) -> float:
        return 1e6 * self.seconds / self.calls if self.calls else math.nan

    def shares(self) -> dict[str, float]:
        n = sum(self.sources.values())
        return {s: self.sources[s] / n for s in SHARES} if n else {}

    def to_dict(self) -> dict[str, Any]:
        return {"mean": _finite(self.mean), "scores": self.scores, "reached": sum(self.reached),
                "episodes": len(self.scores), "labels": _mean(self.labels), "corrections": _mean(self.corrections),
                "size": _mean(self.sizes), "us_per_decision": _finite(self.us), "decisions": self.calls,
                "sources": self.shares() or None}


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _finite(v: float) -> float | None:
    """JSON has no NaN: a figure that was not measured is null."""
    return v if math.isfinite(v) else None


@dataclass
class Row:
    protocol: str  # "demonstrations" or "supervised"
    budget: str  # demonstrations; "1+k": one demonstration and k correction episodes; rover: minutes
    demos: int  # demonstrations used (1 for the supervised protocol)
    cells: dict[str, Cell]
    tutor: Cell

    def demo_labels(self) -> float:
        """The demonstration's labels (the same for every learner)."""
        cell = next(iter(self.cells.values()))
        return float(np.mean(np.subtract(cell.labels, cell.corrections)))


@dataclass
class TaskResult:
    name: str
    figure: str  # "steps", "length", "return" or "boxes"
    rows: list[Row]
    seconds: float = 0.0

    def value(self, cell: Cell) -> float:
        """The plotted figure: MountainCar's mean return is minus its mean steps."""
        return -cell.mean if self.figure == "steps" else cell.mean

    def to_dict(self) -> dict[str, Any]:
        return {"figure": self.figure, "seconds": self.seconds, "rows": [
            {"protocol": r.protocol, "budget": r.budget, "demonstrations": r.demos, "demo_labels": r.demo_labels(),
             "tutor": r.tutor.to_dict(), "learners": {n: c.to_dict() for n, c in r.cells.items()},
             "verdict": verdict(self, r)} for r in self.rows]}


# -- the protocols --------------------------------------------------------------------------------------------

def evaluate(env: gym.Env, task: GymTask, learner: Imitator, seeds: Iterable[int], cell: Cell) -> None:
    """The learner alone from each test start, each from a copy of it as trained."""
    learner.settle()
    cell.sizes.append(learner.size())
    for seed in seeds:
        alone = copy.deepcopy(learner)
        alone.reset_meter()
        ep = run_episode(env, task, seed, lambda _s, x: alone.step(x))
        cell.scores.append(float(ep.steps if task.figure in ("steps", "length") else ep.total))
        cell.reached.append(ep.terminated)
        cell.metered(alone)


def run_gym(task: GymTask, tests: int, repeats: int, demos: Sequence[int] = DEMOS,
            corrections: Sequence[int] = CORRECTION_EPISODES, learners: Callable[[GymTask, int], dict[str, Imitator]]
            = gym_learners, log: Callable[[str], None] = lambda _m: None) -> TaskResult:
    """Both protocols on ``tests`` test starts, for ``repeats`` training draws."""
    start = time.perf_counter()
    env = task.make_env()
    test_seeds = range(TEST_SEED0, TEST_SEED0 + tests)
    tutor = Cell()
    for seed in test_seeds:
        ep = run_episode(env, task, seed, lambda s, _x: task.tutor(s))
        tutor.scores.append(float(ep.steps if task.figure in ("steps", "length") else ep.total))
        tutor.reached.append(ep.terminated)
    names = tuple(learners(task, 0))
    rows = [Row("demonstrations", str(n), n, {k: Cell() for k in names}, tutor) for n in demos]
    rows += [Row("supervised", f"1+{k}", 1, {k: Cell() for k in names}, tutor) for k in corrections]
    for r in range(repeats):
        assert max(demos) <= 50 and max(corrections, default=0) <= 50 and r < TEST_SEED0 // 100
        shown = [demonstration(env, task, 100 * r + j) for j in range(max(demos))]
        for name in names:
            learner = learners(task, r)[name]
            labels = 0
            for j, episode in enumerate(shown, 1):
                labels += teach(learner, episode)
                if j in demos:
                    cell = rows[demos.index(j)].cells[name]
                    cell.labels.append(labels)
                    cell.corrections.append(0)
                    evaluate(env, task, learner, test_seeds, cell)
            learner = learners(task, r)[name]
            labels, fixed = teach(learner, shown[0]), 0
            for k in range(1, max(corrections, default=0) + 1):
                fixed += corrected_episode(env, task, 100 * r + 50 + k, learner)[0]
                if k in corrections:
                    cell = rows[len(demos) + corrections.index(k)].cells[name]
                    cell.labels.append(labels + fixed)
                    cell.corrections.append(fixed)
                    evaluate(env, task, learner, test_seeds, cell)
        log(f"{task.name}: draw {r + 1}/{repeats} done at {time.perf_counter() - start:.0f} s")
    return TaskResult(task.name, task.figure, rows, time.perf_counter() - start)


#: The wheel commands' range (rover.LEARNER_PARAMS's action space).
WHEEL_RANGE = (rover.LEARNER_PARAMS["action_space"].low, rover.LEARNER_PARAMS["action_space"].high)


def rover_learners(seed: int) -> dict[str, dict[str, Imitator]]:
    """Per learner kind, one imitator per wheel on the camera observations (ALEX: ``make_learners``)."""
    alex = rover.make_learners(seed)
    return {
        "ALEX": {w: AlexImitator(alex[w]) for w in WHEELS},
        "tree": {w: make_tree(True, OBSERVATIONS, seed * 2 + i, WHEEL_RANGE) for i, w in enumerate(WHEELS)},
        "1-NN": {w: make_nearest(True, OBSERVATIONS, True, WHEEL_RANGE) for w in WHEELS},
        "hoeffding": {w: make_hoeffding(True, WHEEL_RANGE) for w in WHEELS},
    }


def _windows(session: rover.Session, windows: int, cell: Cell) -> None:
    """``windows`` 5-minute windows of complete autonomy; boxes, decisions and sizes into ``cell``."""
    for learner in session.learners.values():
        learner.reset_meter()
    for _ in range(windows):
        boxes, _ = session.autonomy(rover.WINDOW_MINUTES * rover.STEPS_PER_MINUTE)
        cell.scores.append(float(boxes))
    cell.sizes.append(sum(learner.size() for learner in session.learners.values()))
    for learner in session.learners.values():
        cell.metered(learner)


def run_rover(tutor: str, seeds: Sequence[int], windows: int = 3, supervise: float = 5.0,
              learners: Callable[[int], dict[str, dict[str, Imitator]]] = rover_learners,
              log: Callable[[str], None] = lambda _m: None) -> TaskResult:
    """The session of ``sim/experiments/rover.py`` for each learner kind: the 5-minute demonstration,
    then either the windows at once or ``supervise`` minutes of correction (``rover.agree``) first."""
    start = time.perf_counter()
    minute = rover.STEPS_PER_MINUTE
    demo_steps, sup_steps = rover.WINDOW_MINUTES * minute, round(supervise * minute)
    names = tuple(learners(0))
    plain_tutor, sup_tutor = Cell(), Cell()
    rows = [Row("demonstrations", f"{rover.WINDOW_MINUTES} min", 1, {k: Cell() for k in names}, plain_tutor),
            Row("supervised", f"{rover.WINDOW_MINUTES}+{supervise:g} min", 1, {k: Cell() for k in names}, sup_tutor)]
    for seed in seeds:
        if supervise == rover.WINDOW_MINUTES:  # one drive gives both: windows from minute 5, and from minute 10
            own = rover.tutor_reference(seed, tutor, 0, windows + 1)
            plain_tutor.scores += own[:windows]
            sup_tutor.scores += own[1:]
        else:
            plain_tutor.scores += rover.tutor_reference(seed, tutor, 0, windows)
            sup_tutor.scores += rover.tutor_reference(seed, tutor, supervise, windows)
        for row, supervised in zip(rows, (0, sup_steps)):
            for name, wheels in learners(seed).items():  # a fresh session each time: pymunk's copies drift
                session = rover.Session(seed, tutor, learners=wheels)
                session.demonstrate(demo_steps)
                fixed = session.supervise(supervised) if supervised else 0
                cell = row.cells[name]
                cell.labels.append(demo_steps + fixed)
                cell.corrections.append(fixed)
                _windows(session, windows, cell)
        log(f"rover-{tutor}: seed {seed} done at {time.perf_counter() - start:.0f} s")
    return TaskResult(f"rover-{tutor}", "boxes", rows, time.perf_counter() - start)


# -- a Minari dataset ---------------------------------------------------------------------------------------

@dataclass
class DatasetResult:
    """The imitators on a dataset's episodes: per learner kind, agreement with the held-out episodes'
    actions and (when the dataset's environment can be made) the return on unseen seeds."""

    dataset_id: str
    train: int  # episodes taught
    held_out: int  # episodes compared with
    names: tuple[str, ...]  # the dataset's learners (action columns)
    agreement: dict[str, float]
    returns: dict[str, list[float]]
    sizes: dict[str, int]
    us: dict[str, float]
    dataset_return: float  # the mean return of the dataset's own episodes
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"dataset_id": self.dataset_id, "train_episodes": self.train, "held_out_episodes": self.held_out,
                "learners": list(self.names), "agreement": self.agreement, "returns": self.returns,
                "sizes": self.sizes, "us_per_decision": self.us, "dataset_return": self.dataset_return,
                "seconds": self.seconds}


def dataset_learners(reading: Any, seed: int, absent: bool) -> dict[str, dict[str, Imitator]]:
    """Per learner kind, one imitator per dataset learner: ALEX as the dataset's learners are made
    (:meth:`app.datasets.teach.Reading.learners`), the others on the same signals and action spaces."""
    out: dict[str, dict[str, Imitator]] = {"ALEX": {n: AlexImitator(a) for n, a in reading.learners(seed).items()}}
    out["tree"], out["1-NN"], out["hoeffding"] = {}, {}, {}
    for i, (name, space) in enumerate(reading.spaces.items()):
        continuous = isinstance(space, Interval)
        bounds = (space.low, space.high) if continuous else None
        out["tree"][name] = make_tree(continuous, reading.signals, seed * 8 + i, bounds)
        out["1-NN"][name] = make_nearest(continuous, reading.signals, absent, bounds)
        out["hoeffding"][name] = make_hoeffding(continuous, bounds)
    return out


def _agree(reading: Any, name: str, proposal: Hashable | None, action: float) -> bool:
    if proposal is None:
        return False
    space = reading.spaces[name]
    if isinstance(space, Interval):
        return abs(float(proposal) - action) <= CONTINUOUS_TOLERANCE * (space.high - space.low)  # type: ignore[arg-type]
    return proposal == reading.action(name, action)


def _env_action(env: gym.Env, reading: Any, actions: dict[str, Hashable | None]) -> Any:
    if any(a is None for a in actions.values()):
        raise ValueError(f"a learner gave no action on {env.spec.id if env.spec else 'the environment'}")
    if isinstance(env.action_space, gym.spaces.Discrete):
        return int(next(iter(actions.values())))  # type: ignore[call-overload]
    if isinstance(env.action_space, gym.spaces.MultiDiscrete):
        return np.array([int(a) for a in actions.values()], dtype=env.action_space.dtype)  # type: ignore[call-overload]
    space = env.action_space
    return np.clip(np.array([float(a) for a in actions.values()], dtype=space.dtype), space.low, space.high)  # type: ignore[arg-type]


def run_dataset(dataset_id: str, eval_seeds: Sequence[int], holdout: float = 0.25, seed: int = 0,
                directory: str | None = None, log: Callable[[str], None] = lambda _m: None) -> DatasetResult:
    """Every imitator taught the dataset's first episodes in order, compared with the held-out last ones
    (``holdout`` of them, at least one when there are two or more; none for 0) step by step, and run from ``eval_seeds``
    in the dataset's environment when it can be made (each from a copy of it as taught)."""
    from app.datasets.intake import registered_environment
    from app.datasets.teach import read, teach_episode

    start = time.perf_counter()
    reading, episodes = read(dataset_id, directory)
    n = len(episodes)
    held = 0 if holdout <= 0 or n < 2 else min(n - 1, max(1, round(holdout * n)))
    train, test = episodes[:len(episodes) - held], episodes[len(episodes) - held:]
    absent = any(np.isnan(np.asarray(e.observations, dtype=np.float64)).any() for e in episodes)
    imitators = dataset_learners(reading, seed, absent)
    for kind, parts in imitators.items():
        for episode in train:
            # ALEX takes every step as the dataset's learners do (an idle one decides alone); the others
            # only the labelled ones (a batch learner's fit and a tree's learn_one have no use for the rest).
            teach_episode(reading, parts, episode, idle=kind == "ALEX")
        for p in parts.values():
            p.settle()
    log(f"{dataset_id}: {len(train)} episodes taught at {time.perf_counter() - start:.0f} s")
    agreement, sizes, us, returns = {}, {}, {}, {}
    for kind, parts in imitators.items():
        hits = total = 0
        for episode in test:
            obs, taken = np.asarray(episode.observations, dtype=np.float64), reading.actions(episode)
            obs = obs.reshape(len(obs), -1)
            for t in range(len(taken)):
                x = reading.observations(obs[t])
                for i, (name, learner) in enumerate(parts.items()):
                    hits += _agree(reading, name, learner.propose(x), float(taken[t, i]))
                    total += 1
        agreement[kind] = hits / total if total else math.nan
        sizes[kind] = sum(p.size() for p in parts.values())
    # A stranger's dataset names its environment: made only from Gymnasium's registry (never from the
    # entry point the dataset's spec names, app.datasets.intake).
    spec = reading.dataset.spec.env_spec
    env, why = registered_environment(spec.id if spec is not None else None)
    if env is None:
        log(f"{dataset_id}: its environment is not made here ({why}); agreement only")
    for kind, parts in imitators.items():
        returns[kind], seconds, calls = [], 0.0, 0
        for s in eval_seeds if env is not None else ():
            alone = {n: copy.deepcopy(p) for n, p in parts.items()}
            for p in alone.values():
                p.reset_meter()
            obs, _ = env.reset(seed=int(s))
            total_reward = 0.0
            while True:
                x = reading.observations(np.asarray(obs, dtype=np.float64))
                obs, reward, terminated, truncated, _ = env.step(_env_action(env, reading,
                                                                             {n: p.step(x) for n, p in alone.items()}))
                total_reward += float(reward)
                if terminated or truncated:
                    break
            returns[kind].append(total_reward)
            seconds += sum(p.seconds for p in alone.values())
            calls += sum(p.calls for p in alone.values())
        us[kind] = 1e6 * seconds / calls if calls else math.nan
        log(f"{dataset_id}: {kind} done at {time.perf_counter() - start:.0f} s")
    dataset_return = float(np.mean([np.sum(e.rewards) for e in episodes]))
    return DatasetResult(dataset_id, len(train), len(test), tuple(reading.spaces), agreement, returns, sizes, us,
                         dataset_return, time.perf_counter() - start)


def dataset_report(result: DatasetResult, eval_seeds: Sequence[int]) -> str:
    lines = [[kind, f"{100 * result.agreement[kind]:.1f}" if math.isfinite(result.agreement[kind]) else "-",
              f"{np.mean(result.returns[kind]):.1f} +- {np.std(result.returns[kind]):.1f}" if result.returns[kind]
              else "-", str(result.sizes[kind]), f"{result.us[kind]:.0f}" if math.isfinite(result.us[kind]) else "-"]
             for kind in result.agreement]
    seeds = f"seeds {min(eval_seeds)}-{max(eval_seeds)}" if eval_seeds else "no seeds"
    return "\n".join([
        f"dataset {result.dataset_id}: learners {', '.join(result.names)}; taught {result.train} episodes, "
        f"compared with {result.held_out} held out",
        _table(["learner", "agreement %", f"return ({len(eval_seeds)} unseen {seeds})", "size", "us/decision"], lines),
        f"agreement: held-out steps where the learner proposes the dataset's action (a number: within "
        f"{100 * CONTINUOUS_TOLERANCE:.0f}% of its range); the dataset's own episodes: return {result.dataset_return:.1f}",
        f"wall time {result.seconds:.0f} s"])


# -- the report --------------------------------------------------------------------------------------------------

def _figure(result: TaskResult, cell: Cell, corrections: bool = False) -> str:
    if not cell.scores:
        return "-"
    if result.figure == "steps":
        text = f"{cell.mean:.1f} {sum(cell.reached)}/{len(cell.reached)}"
    elif result.figure == "return":
        text = f"{cell.mean:.0f}"
    else:
        text = f"{cell.mean:.1f}"
    if corrections and cell.corrections:
        text += f" +{np.mean(cell.corrections):.0f}"
    return text


def _table(header: Sequence[str], lines: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *lines]) for i in range(len(header))]
    fmt = lambda r: "  ".join(str(v).ljust(w) if i < 3 else str(v).rjust(w)  # noqa: E731
                              for i, (v, w) in enumerate(zip(r, widths)))
    return "\n".join([fmt(header), "  ".join("-" * w for w in widths), *map(fmt, lines)])


#: What ALEX is measured against on every row: the better of these (issue: at least the best plain imitator).
PLAIN = ("tree", "1-NN")
#: Context agents at most this share of the labels.
AGENT_SHARE = 0.2


def verdict(result: TaskResult, row: Row) -> dict[str, Any]:
    """ALEX beside the better plain imitator of the row: ``meets`` when ALEX's figure plus one standard
    error reaches it (lower is better for steps), and its agents against the labels."""
    alex = row.cells.get("ALEX")
    plain = [row.cells[n] for n in PLAIN if n in row.cells and row.cells[n].scores]
    if alex is None or not alex.scores or not plain:
        return {}
    best = max(plain, key=result.value)
    se = alex.se
    reach = result.value(alex) + (se if math.isfinite(se) else 0.0)
    agents, labels = _mean(alex.sizes) or 0.0, _mean(alex.labels) or 0.0
    return {"best": next(n for n in PLAIN if n in row.cells and row.cells[n] is best), "se": _finite(se),
            "meets": bool(reach >= result.value(best)), "agents_per_label": agents / labels if labels else None,
            "within_budget": bool(labels and agents <= AGENT_SHARE * labels)}


def report(results: Sequence[TaskResult]) -> str:
    """The two tables: figures (supervised rows: ``+corrections`` beside each learner's figure), then
    microseconds per decision / model size and ALEX's sources."""
    names = list(results[0].rows[0].cells) if results else []
    figures, costs = [], []
    for result in results:
        for row in result.rows:
            sup = row.protocol == "supervised"
            v = verdict(result, row)
            judged = ["-", "-"] if not v else [
                f"{'yes' if v['meets'] else 'NO'} ({v['best']}; SE {v['se']:.1f})" if v["se"] is not None
                else f"{'yes' if v['meets'] else 'NO'} ({v['best']})",
                f"{'yes' if v['within_budget'] else 'NO'} ({v['agents_per_label']:.2f})"]
            figures.append([result.name, row.protocol, row.budget, f"{row.demo_labels():.0f}",
                            *(_figure(result, row.cells[n], sup) for n in names), _figure(result, row.tutor), *judged])
            shares = row.cells["ALEX"].shares() if "ALEX" in row.cells else {}
            costs.append([result.name, row.protocol, row.budget,
                          *(f"{row.cells[n].us:.0f} / {_mean(row.cells[n].sizes) or 0:.0f}" for n in names),
                          " / ".join(f"{100 * shares[s]:.0f}" for s in SHARES) if shares
                          else "-"])
    units = ("figures: MountainCar steps to the goal and goals reached (out of test starts x draws; the tutor, "
             "deterministic, out of test starts); CartPole episode length; Pendulum return; rover boxes per 5-minute "
             "window (the tutor: its own windows).\nsupervised rows: +corrections beside each learner's figure "
             "(labels = the demonstration's + corrections).")
    return "\n".join([
        _table(["task", "protocol", "budget", "labels", *names, TUTOR, "ALEX >= best plain", "agents <= labels/5"],
               figures), units,
        "ALEX >= best plain: ALEX's figure plus one standard error reaches the better of tree and 1-NN; agents <= "
        "labels/5: ALEX's Context agents (all its learners) per label used, in brackets.", "",
        _table(["task", "protocol", "budget", *(f"{n} us/size" for n in names), "ALEX valid/validable/guess/kept %"], costs),
        "us: microseconds per test decision; size: ALEX agents, tree nodes, 1-NN samples, hoeffding nodes "
        "(rover: both wheels).",
        "wall time: " + ", ".join(f"{r.name} {r.seconds:.0f} s" for r in results),
    ])


def plot(result: TaskResult, out: Path) -> Path:
    """The figure against the demonstrations (left; not for the rover) and against the labels used (right:
    solid, demonstrations only; dashed, one demonstration and then corrections)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    ylabel = {"steps": "mean return (= -steps to the goal)", "length": "mean episode length",
              "return": "mean return", "boxes": "boxes per 5-minute window"}[result.figure]
    gym_task = result.figure != "boxes"
    fig, axes = plt.subplots(1, 2 if gym_task else 1, figsize=(11 if gym_task else 6.5, 4.2), squeeze=False)
    plain = [r for r in result.rows if r.protocol == "demonstrations"]
    sup = [r for r in result.rows if r.protocol == "supervised"]
    palette = ("#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b")
    colours = {name: palette[i % len(palette)] for i, name in enumerate(plain[0].cells)}
    tutor = float(np.mean([result.value(r.tutor) for r in result.rows]))
    by_labels = axes[0, -1]
    for name, colour in colours.items():
        if gym_task:
            axes[0, 0].plot([r.demos for r in plain], [result.value(r.cells[name]) for r in plain], "o-", color=colour)
        line = ([plain[0]] if gym_task else plain) + sup
        by_labels.plot([_mean(r.cells[name].labels) for r in line], [result.value(r.cells[name]) for r in line],
                       "s--", color=colour)
        by_labels.plot([_mean(r.cells[name].labels) for r in plain], [result.value(r.cells[name]) for r in plain],
                       "o-", color=colour)
    for ax in axes[0]:
        ax.axhline(tutor, color="black", linestyle=":")
        if gym_task:  # from one demonstration to ten, and labels from ~100 to ~5,000
            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=c, marker="o", label=n) for n, c in colours.items()]
    handles.append(Line2D([], [], color="black", linestyle=":", label="tutor" + ("" if gym_task else
                                                                                 " (its own windows)")))
    styles = [Line2D([], [], color="grey", marker="o", label="demonstrations only"),
              Line2D([], [], color="grey", marker="s", linestyle="--",
                     label="1 demonstration + corrections" if gym_task else "then 5 supervised minutes")]
    if gym_task:
        axes[0, 0].set_xticks([r.demos for r in plain])
        axes[0, 0].set_xlabel("tutor demonstrations (episodes)")
        axes[0, 0].set_title(f"{result.name}: demonstrations")
        axes[0, 0].legend(handles=handles, fontsize=8)
        by_labels.legend(handles=styles, fontsize=8)
    else:
        by_labels.legend(handles=handles + styles, fontsize=8)
    by_labels.set_xlabel("labels used (demonstration steps + corrections)")
    by_labels.set_title(f"{result.name}: labels")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{result.name}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def select(tokens: Sequence[str]) -> list[str]:
    """Task names: each token is a task's name, or a prefix naming a group (``rover``: both tutors)."""
    chosen: list[str] = []
    for token in tokens:
        hit = [token] if token in TASKS else [t for t in TASKS if t.startswith(token + "-")]
        if not hit:
            raise SystemExit(f"unknown task {token!r}; tasks: {', '.join(TASKS)} (or the group 'rover')")
        chosen += [t for t in hit if t not in chosen]
    return chosen


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", help=f"a subset of {', '.join(TASKS)}, or 'rover' (default: all)")
    parser.add_argument("--tests", "--seeds", type=int, default=20, dest="tests", help="test starts per task")
    parser.add_argument("--repeats", type=int, default=2, help="independent training draws (Gymnasium tasks)")
    parser.add_argument("--rover-seeds", type=int, default=3, help="rover sessions (seeds 0..N-1), each its own draw")
    parser.add_argument("--windows", type=int, default=1, help="rover: 5-minute autonomous windows per session")
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run: 3 starts, one draw, small budgets, one rover session (collector unless asked)")
    parser.add_argument("--dataset", metavar="DATASET_ID",
                        help="instead of the tasks: the imitators on a Minari dataset's episodes")
    parser.add_argument("--eval-seeds", type=int, nargs="*", default=list(range(TEST_SEED0, TEST_SEED0 + 10)),
                        help="--dataset: the unseen seeds its environment is run from (default 10000-10009)")
    parser.add_argument("--holdout", type=float, default=0.25, help="--dataset: the share of its last episodes held out")
    parser.add_argument("--dir", help="--dataset: Minari's data root (default: MINARI_DATASETS_PATH or ~/.minari/datasets)")
    parser.add_argument("--json", metavar="FILE", help="write every figure to FILE")
    parser.add_argument("--out", default="bench-results", help="folder for the PNGs")
    args = parser.parse_args(argv)
    if args.dataset:
        from app.datasets import DatasetError

        try:
            result = run_dataset(args.dataset, args.eval_seeds, args.holdout, directory=args.dir,
                                 log=lambda m: print(m, file=sys.stderr, flush=True))
        except DatasetError as e:
            raise SystemExit(f"imitation.py --dataset: {e}") from None
        print(dataset_report(result, args.eval_seeds))
        if args.json:
            Path(args.json).write_text(json.dumps({"dataset": result.to_dict()}, indent=1))
        return
    demos, corrections = DEMOS, CORRECTION_EPISODES
    if args.quick:
        args.tests, args.repeats, args.rover_seeds, args.windows = min(args.tests, 3), 1, 1, 1
        demos, corrections = (1, 3), (1,)
    tasks = select(args.tasks) if args.tasks else [t for t in TASKS if not args.quick or t != "rover-human"]
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    start = time.perf_counter()
    results = []
    for name in tasks:
        if name in GYM_TASKS:
            results.append(run_gym(GYM_TASKS[name], args.tests, args.repeats, demos, corrections, log=log))
        else:
            results.append(run_rover(ROVER_TASKS[name], range(args.rover_seeds), args.windows, log=log))
    wall = time.perf_counter() - start
    print(report(results))
    plots = [str(plot(r, Path(args.out))) for r in results]
    print(f"plots: {', '.join(plots)}")
    print(f"{wall:.0f} s wall; test starts {args.tests} x {args.repeats} draws; rover seeds 0-{args.rover_seeds - 1}, "
          f"{args.windows} windows each")
    if args.json:
        settings = {"tests": args.tests, "repeats": args.repeats, "rover_seeds": args.rover_seeds,
                    "windows": args.windows, "demonstrations": list(demos), "correction_episodes": list(corrections)}
        Path(args.json).write_text(json.dumps({"settings": settings, "seconds": wall, "plots": plots,
                                               "tasks": {r.name: r.to_dict() for r in results}}, indent=1))


if __name__ == "__main__":
    main()
