"""The Mountain Car (paper 4.1): learner ``motor`` with actions -1, 0, 1 on ``position`` and ``velocity``,
drawn from the side: the car on its hill."""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import Any

from alex import Alex
from sim.experiments import mountain_car as experiment
from sim.mountain_car import MountainCar
from sim.tutors import mountain_car_tutor

from ..worlds.world import Choice, View, World, circle, line, rectangle

_XS = [MountainCar.min_position + i * (MountainCar.max_position - MountainCar.min_position) / 120 for i in range(121)]
CAR_LENGTH, CAR_HEIGHT, WHEEL = 0.12, 0.05, 0.018


class MountainCarWorld(World):
    kind = "mountain_car"
    title = "Mountain Car"
    controls = {"motor": Choice(actions=MountainCar.actions, labels=("← left", "neutral", "right →"), rest=0,
                                keys=("arrowleft", "arrowdown", "arrowright"), buttons=(14, 13, 15), axis=0)}
    signals = ("position", "velocity")
    units = {"position": "m", "velocity": "m per step"}
    rate = 20.0  # the car's steps at a pace a person can watch and drive
    policy_axes = ("position", "velocity")
    fields = {"position": float, "velocity": float}
    view = View(
        # Room for the whole car at either end of the track (at the goal, half of it is past the last point).
        bounds=(MountainCar.min_position - 0.05, -0.05, MountainCar.max_position + CAR_LENGTH, 1.1), viewpoint="side",
        scenery=(line(((x, MountainCar.height(x)) for x in _XS), "#505050", 0.012),
                 line(((MountainCar.goal_position, MountainCar.height(MountainCar.goal_position)),
                       (MountainCar.goal_position, MountainCar.height(MountainCar.goal_position) + 0.15)), "#28aa3c",
                      0.01)))

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = MountainCar(max_steps=10**12)
        super().__init__(world_id, seed, realtime)
        self.reset()

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        return lambda obs: {"motor": mountain_car_tutor(obs)}

    def make_learners(self) -> dict[str, Alex]:
        return {"motor": experiment.make_learner(self.seed)}

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        a = actions["motor"]
        self.observations, reward, *_ = self.env.step(0 if a is None else int(a))  # type: ignore[arg-type]
        self.reward += reward

    @property
    def terminated(self) -> bool:
        return self.env.done  # the goal (its time limit is out of reach: the world goes on until reset)

    def where(self) -> tuple[float, float]:
        return self.env.position, MountainCar.height(self.env.position)

    def extra_state(self) -> dict[str, Any]:
        return {"position": self.env.position, "velocity": self.env.velocity}

    def drawing(self) -> list[dict[str, Any]]:
        x = self.env.position
        slope = math.atan(0.45 * 3 * math.cos(3 * x))  # the track's angle under the car
        nx, ny = -math.sin(slope), math.cos(slope)  # the track's normal, up
        cx, cy = x + nx * (WHEEL + CAR_HEIGHT / 2), MountainCar.height(x) + ny * (WHEEL + CAR_HEIGHT / 2)
        tx, ty = math.cos(slope), math.sin(slope)
        wheels = [circle(x + tx * d + nx * WHEEL, MountainCar.height(x) + ty * d + ny * WHEEL, WHEEL, "#303030")
                  for d in (-CAR_LENGTH / 3, CAR_LENGTH / 3)]
        return [rectangle(cx, cy, CAR_LENGTH, CAR_HEIGHT, slope, "#c85028"), *wheels]

    def caption(self) -> str:
        return (f"position {self.env.position:.3f}, velocity {self.env.velocity:.4f}"
                + (" — goal (reset to go on)" if self.done else ""))

    def env_state(self) -> dict[str, Any]:
        return {"position": self.env.position, "velocity": self.env.velocity, "episode_steps": self.env.steps,
                "actions": dict(self.actions)}

    def restore_env(self, state: Mapping[str, Any]) -> None:
        self.env.reset(options={"position": state["position"], "velocity": state["velocity"]})
        self.env.steps = int(state.get("episode_steps", 0))
        self.observations = self.env.observation
        self.actions = self.saved_actions(state)


WORLD = MountainCarWorld
