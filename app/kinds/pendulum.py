"""Gymnasium's ``Pendulum-v1``: swing a pendulum up and hold it upright with a torque.

Its natural control, one learner ``torque`` in [-2, 2] N m (positive turns it counter-clockwise), on its
natural observations ``cos_theta``, ``sin_theta`` and ``angular_velocity`` (theta 0 upright), at its own
rate, one decision per 50 ms step. Gymnasium's environment runs as it is, without its 200-step time
limit: a world goes on until it is reset, and reset puts it back where its seed starts it. Drawn from the
side: the rod from its pivot.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import Any

import numpy as np
from sim import tutors

from ..worlds.world import Amount, View, circle, line
from .classic_control import ClassicWorld

ROD = 1.0  # Gymnasium's length, metres


class PendulumWorld(ClassicWorld):
    kind = "pendulum"
    title = "Pendulum (Gymnasium Pendulum-v1)"
    env_id = "Pendulum-v1"
    max_steps = 0
    # Left turns it counter-clockwise (positive), as a steering wheel: on the keys, the stick and the pad.
    # Torques within 10% of the range are the same action to the learner.
    controls = {"torque": Amount(-2.0, 2.0, 0.0, "torque, + counter-clockwise", unit="N m",
                                 keys=("arrowright", "arrowleft"), axis=0, invert=True, vertical=False, tolerance=0.4)}
    signals = ("cos_theta", "sin_theta", "angular_velocity")
    units = {"angular_velocity": "rad/s"}
    rate = 20.0  # 1 / PendulumEnv.dt
    policy_axes = ("sin_theta", "angular_velocity")
    fields = {"angle": float, "angular_velocity": float, "upright": bool}
    view = View(bounds=(-1.3, -1.3, 1.3, 1.3), viewpoint="side",
                scenery=(line(((-0.3, 0.0), (0.3, 0.0)), "#787878", 0.02),))

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        return lambda obs: {"torque": tutors.pendulum_tutor(obs)}

    def env_action(self, actions: Mapping[str, Hashable | None]) -> Any:
        u = actions["torque"]
        return np.array([0.0 if u is None else float(u)], dtype=np.float32)  # type: ignore[arg-type]

    @property
    def angle(self) -> float:
        """Theta in (-pi, pi], 0 upright."""
        return math.atan2(self.observations["sin_theta"], self.observations["cos_theta"])

    def where(self) -> tuple[float, float]:
        th = self.angle
        return -ROD * math.sin(th), ROD * math.cos(th)

    def extra_state(self) -> dict[str, Any]:
        return {"angle": self.angle, "angular_velocity": self.observations["angular_velocity"],
                "upright": abs(self.angle) < math.pi / 12}

    def drawing(self) -> list[dict[str, Any]]:
        x, y = self.where()
        return [line(((0.0, 0.0), (x, y)), "#c85028", 0.08), circle(x, y, 0.07, "#c85028"),
                circle(0.0, 0.0, 0.05, "#303030")]

    def caption(self) -> str:
        th = math.degrees(self.angle)
        return f"angle {th:+.0f}° from upright, {self.observations['angular_velocity']:+.2f} rad/s" + (
            " — upright" if abs(th) < 15 else "")

    def restore_env(self, state: Mapping[str, Any]) -> None:
        if "state" not in state:  # kept before the environment kept its observation: Pendulum-v1's own
            theta, omega = float(state["theta"]), float(state["angular_velocity"])
            state = {**state, "state": [theta, omega],
                     "observations": {"cos_theta": math.cos(theta), "sin_theta": math.sin(theta),
                                      "angular_velocity": omega}}
        super().restore_env(state)


WORLD = PendulumWorld
