"""Gymnasium's ``Pendulum-v1``: swing a pendulum up and hold it upright with a torque.

Its natural control, one learner ``torque`` in [-2, 2] N m (positive turns it counter-clockwise), on its
natural observations ``cos_theta``, ``sin_theta`` and ``angular_velocity`` (theta 0 upright), at its own
rate, one decision per 50 ms step. Gymnasium's environment runs as it is, without its 200-step time
limit: a world goes on until it is reset, and reset puts it back where its seed starts it. Drawn from the
side: the rod from its pivot.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from gymnasium.envs.classic_control.pendulum import PendulumEnv

from ..worlds import Amount, View, World, circle, line

ROD = 1.0  # Gymnasium's length, metres


class PendulumWorld(World):
    kind = "pendulum"
    title = "Pendulum (Gymnasium Pendulum-v1)"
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

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = PendulumEnv()
        super().__init__(world_id, seed, realtime)
        self.reset()

    def _observe(self) -> None:
        cos, sin, omega = (float(v) for v in self.env._get_obs())
        self.observations = {"cos_theta": cos, "sin_theta": sin, "angular_velocity": omega}

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        u = actions["torque"]
        self.env.step(np.array([0.0 if u is None else float(u)], dtype=np.float32))  # type: ignore[arg-type]
        self._observe()

    def reset(self) -> None:
        self.env.reset(seed=self.seed)
        self._observe()
        self.actions = {n: None for n in self.learner_names}

    @property
    def angle(self) -> float:
        """Theta in (-pi, pi], 0 upright."""
        th = float(self.env.state[0])
        return math.atan2(math.sin(th), math.cos(th))

    def where(self) -> tuple[float, float]:
        th = self.angle
        return -ROD * math.sin(th), ROD * math.cos(th)

    def extra_state(self) -> dict[str, Any]:
        return {"angle": self.angle, "angular_velocity": float(self.env.state[1]),
                "upright": abs(self.angle) < math.pi / 12}

    def drawing(self) -> list[dict[str, Any]]:
        x, y = self.where()
        return [line(((0.0, 0.0), (x, y)), "#c85028", 0.08), circle(x, y, 0.07, "#c85028"),
                circle(0.0, 0.0, 0.05, "#303030")]

    def caption(self) -> str:
        th = math.degrees(self.angle)
        return f"angle {th:+.0f}° from upright, {float(self.env.state[1]):+.2f} rad/s" + (
            " — upright" if abs(th) < 15 else "")

    def env_state(self) -> dict[str, Any]:
        return {"theta": float(self.env.state[0]), "angular_velocity": float(self.env.state[1]),
                "actions": dict(self.actions)}

    def restore_env(self, state: Mapping[str, Any]) -> None:
        self.env.reset(seed=self.seed)
        self.env.state = np.array([float(state["theta"]), float(state["angular_velocity"])])
        self._observe()
        self.actions = self.saved_actions(state)


WORLD = PendulumWorld
