"""Worlds: a simulation and the ALEX instances that control its effectors, stepped as one.

A world knows nothing of the web or of threads (its owner, :mod:`app.owner`, serialises every access).
One step: the learners read the observations, each takes its tutor's action (or none: idle), and the
actions they return drive the simulation. The step's record (observations, tutor actions, applied
actions, feedback) is what the store keeps and what a replay feeds to fresh learners.
"""

from __future__ import annotations

import math
import secrets
from collections.abc import Hashable, Mapping
from typing import Any

from alex import Alex
from sim.arena import OBSERVATIONS, WHEELS, Arena
from sim.experiments import mountain_car as mc_experiment
from sim.experiments import rover as rover_experiment
from sim.mountain_car import MountainCar

MODES = ("demonstration", "autonomy")


class WorldDone(Exception):
    """The episode is over (the car reached the goal): reset the world to go on."""


class World:
    """The common part of the two kinds; subclasses bind a simulation and name the learners."""

    kind = ""
    MAX_MARKS = 2000
    learner_names: tuple[str, ...] = ()
    #: The observations its learners see (a snapshot ranging over any other is refused).
    signals: tuple[str, ...] = ()
    #: Decisions per second when it runs in real time (the default; a server may set its own).
    rate: float = 1.0
    #: The tutor's input with the controls at rest (what a live tutor sends when touching nothing).
    rest: dict[str, Hashable] = {}

    def __init__(self, world_id: str, seed: int | None, realtime: bool) -> None:  # noqa: D107
        self.id = world_id
        # Always a concrete seed: a replay of the record into fresh learners must make the same choices.
        self.seed = seed if seed is not None else secrets.randbelow(2**31)
        self.realtime = realtime
        self.mode = "demonstration"
        self.steps = 0
        self.learners: dict[str, Alex] = self.make_learners()
        self.observations: dict[str, float] = {}
        self.actions: dict[str, Hashable | None] = {n: None for n in self.learner_names}
        #: Where the world was when a learner created a Context agent (the most recent :attr:`MAX_MARKS`).
        self.creations: list[tuple[float, float]] = []

    # -- what subclasses provide ------------------------------------------------------------------------

    def make_learners(self) -> dict[str, Alex]:
        raise NotImplementedError

    def check_action(self, learner: str, action: Any) -> Hashable:
        """The action as the learner takes it, or ``ValueError`` naming what is wrong."""
        raise NotImplementedError

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        """Drive the simulation ``1 / parts`` of a decision period with these actions (``None``: at rest)."""
        raise NotImplementedError

    def end_period(self) -> None:
        """The decision period is over: the observations of the next decision."""
        raise NotImplementedError

    def reset(self) -> None:
        raise NotImplementedError

    def where(self) -> tuple[float, float]:
        """A 2-D place for marks: the car's position and height, the rover's (x, y)."""
        raise NotImplementedError

    @property
    def done(self) -> bool:
        return False

    def extra_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def env_state(self) -> dict[str, Any]:
        """What is needed to put the simulation back where it was (persistence)."""
        raise NotImplementedError

    def restore_env(self, state: Mapping[str, Any]) -> None:
        raise NotImplementedError

    def saved_actions(self, state: Mapping[str, Any]) -> dict[str, Hashable | None]:
        """The last applied actions kept by :meth:`env_state` (none in a database from before they were kept)."""
        saved = state.get("actions") or {}
        return {n: saved.get(n) for n in self.learner_names}

    # -- shared behaviour -------------------------------------------------------------------------------

    def check_tutor(self, tutor: Mapping[str, Any] | None) -> dict[str, Hashable | None]:
        """Per learner, the tutor's action (``None``: idle); ``ValueError`` names a bad learner or action."""
        out: dict[str, Hashable | None] = {n: None for n in self.learner_names}
        if tutor is None:
            return out
        unknown = sorted(set(tutor) - set(self.learner_names))
        if unknown:
            raise ValueError(f"unknown learner(s) {unknown}; this world's learners are {list(self.learner_names)}")
        for name, action in tutor.items():
            out[name] = None if action is None else self.check_action(name, action)
        return out

    #: Parts a real-time decision period is cut into: the simulation is shown (and a live tutor's command
    #: takes effect) at each part, the learners decide once per period.
    PARTS = 1

    def step(self, tutor: Mapping[str, Hashable | None]) -> dict[str, Any]:
        """One whole decision cycle with checked tutor actions; returns the step's record."""
        record = self.decide(tutor)
        self.advance(self.actions)
        self.finish()
        return record

    def finish(self) -> None:
        """End the decision period begun by :meth:`decide`."""
        self.end_period()
        self.steps += 1

    def decide(self, tutor: Mapping[str, Hashable | None]) -> dict[str, Any]:
        """The learners' decision on the current observations (the simulation does not move yet)."""
        if self.done:
            raise WorldDone(f"world {self.id} is done: reset it to go on")
        obs = dict(self.observations)
        applied: dict[str, Hashable | None] = {}
        feedback: dict[str, str] = {}
        created = False
        for name, learner in self.learners.items():
            applied[name] = learner.step(obs, tutor.get(name))
            decision = learner.last_decision
            feedback[name] = decision.feedback.name.lower() if decision else "none"
            created = created or (decision is not None and decision.created is not None)
        if created:
            self.creations.append(self.where())
            del self.creations[: -self.MAX_MARKS]
        record = {"step": self.steps, "observations": obs, "tutor": dict(tutor), "applied": applied,
                  "feedback": feedback}
        self.actions = applied
        return record

    def state(self) -> dict[str, Any]:
        """The world's state as the API serves it."""
        return {
            "id": self.id, "kind": self.kind, "seed": self.seed, "realtime": self.realtime, "step": self.steps,
            "done": self.done, "mode": self.mode, "observations": dict(self.observations),
            "actions": dict(self.actions), "learners": list(self.learner_names),
            "agents": {n: learner.agent_count for n, learner in self.learners.items()},
            **self.extra_state(),
        }

    def meta(self) -> dict[str, Any]:
        """What identifies the world (persisted once, on creation)."""
        return {"id": self.id, "kind": self.kind, "seed": self.seed, "realtime": self.realtime}


class MountainCarWorld(World):
    """Paper 4.1: learner ``motor`` with actions -1, 0, 1 on ``position`` and ``velocity``."""

    kind = "mountain_car"
    learner_names = ("motor",)
    signals = ("position", "velocity")
    rate = 20.0  # the car's steps at a pace a person can watch and drive
    rest = {"motor": 0}

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = MountainCar(max_steps=10**12)
        super().__init__(world_id, seed, realtime)
        self.reset()

    def make_learners(self) -> dict[str, Alex]:
        return {"motor": Alex(seed=self.seed, **mc_experiment.LEARNER_PARAMS)}

    def check_action(self, learner: str, action: Any) -> Hashable:
        if isinstance(action, bool) or not isinstance(action, (int, float)) or action not in MountainCar.actions:
            raise ValueError(f"action {action!r} for {learner} is not one of {list(MountainCar.actions)}")
        return int(action)

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        a = actions["motor"]
        self.observations, *_ = self.env.step(0 if a is None else int(a))  # type: ignore[arg-type]

    def end_period(self) -> None:
        pass  # the car's update is one step: its observations are already there

    def reset(self) -> None:
        self.observations, _ = self.env.reset(seed=self.seed)
        self.actions = {n: None for n in self.learner_names}

    @property
    def done(self) -> bool:
        return self.env.done

    def where(self) -> tuple[float, float]:
        return self.env.position, MountainCar.height(self.env.position)

    def extra_state(self) -> dict[str, Any]:
        return {"position": self.env.position, "velocity": self.env.velocity}

    def env_state(self) -> dict[str, Any]:
        return {"position": self.env.position, "velocity": self.env.velocity, "episode_steps": self.env.steps,
                "actions": dict(self.actions)}

    def restore_env(self, state: Mapping[str, Any]) -> None:
        self.env.reset(options={"position": state["position"], "velocity": state["velocity"]})
        self.env.steps = int(state.get("episode_steps", 0))
        self.observations = self.env.observation
        self.actions = self.saved_actions(state)


class ArenaWorld(World):
    """Paper 4.2: learners ``left`` and ``right`` (wheel speeds in [-100, 100]) on the camera's signals."""

    kind = "arena"
    learner_names = WHEELS
    signals = OBSERVATIONS
    rate = 1.0 / Arena.STEP_S  # one decision per cycle of its camera (250 ms)
    rest = {"left": 0.0, "right": 0.0}

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = Arena()
        super().__init__(world_id, seed, realtime)
        self.reset()

    def make_learners(self) -> dict[str, Alex]:
        return rover_experiment.make_learners(self.seed)

    def check_action(self, learner: str, action: Any) -> Hashable:
        if isinstance(action, bool) or not isinstance(action, (int, float)) or not math.isfinite(action) \
                or not -100 <= action <= 100:
            raise ValueError(f"wheel command {action!r} for {learner} is not a number in [-100, 100]")
        return float(action)

    #: Shown at 20 Hz in real time: 50 ms of physics per part, a decision every 250 ms.
    PARTS = 5

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        command = tuple(0.0 if actions.get(w) is None else float(actions[w]) for w in WHEELS)  # type: ignore[arg-type]
        self.env.drive(command, Arena.STEP_S / parts)

    def end_period(self) -> None:
        self.observations = self.env.end_period()

    def reset(self) -> None:
        self.observations, _ = self.env.reset(seed=self.seed)
        self.actions = {n: None for n in self.learner_names}

    def where(self) -> tuple[float, float]:
        pose = self.env.pose
        return pose.x, pose.y

    def extra_state(self) -> dict[str, Any]:
        pose = self.env.pose
        bx, by = self.env.box_position
        return {"boxes": self.env.boxes, "time_s": self.env.time_s,
                "rover": {"x": pose.x, "y": pose.y, "heading": pose.heading}, "box": {"x": bx, "y": by}}

    def env_state(self) -> dict[str, Any]:
        pose = self.env.pose
        return {"rover": [pose.x, pose.y, pose.heading], "box": list(self.env.box_position),
                "boxes": self.env.boxes, "episode_steps": self.env.steps, "actions": dict(self.actions),
                "observations": dict(self.observations)}

    def restore_env(self, state: Mapping[str, Any]) -> None:
        self.observations, _ = self.env.reset(seed=self.seed, options={"rover": state["rover"], "box": state["box"]})
        self.env.boxes = int(state["boxes"])
        self.env.steps = int(state["episode_steps"])
        self.env.time_s = self.env.steps * Arena.STEP_S
        if "observations" in state:  # what the camera showed last, not a new (differently noisy) look
            self.observations = {k: float(v) for k, v in state["observations"].items()}
        self.actions = self.saved_actions(state)


#: Every kind of world, by name.
WORLDS: dict[str, type[World]] = {cls.kind: cls for cls in (MountainCarWorld, ArenaWorld)}
KINDS = tuple(WORLDS)


def make_world(kind: str, world_id: str, seed: int | None = None, realtime: bool = False) -> World:
    """A new world of ``kind`` (one of :data:`KINDS`)."""
    if kind not in WORLDS:
        raise ValueError(f"kind must be one of {list(KINDS)}, not {kind!r}")
    return WORLDS[kind](world_id, seed, realtime)
