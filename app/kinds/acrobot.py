"""Gymnasium's ``Acrobot-v1``: two links hanging from a pivot, a motor at the joint between them; swing
the tip above the line (a link's length above the pivot).

One learner ``torque`` with the actions -1, 0 and 1 (Gymnasium's 0, 1, 2), on its observations
``cos_theta1``, ``sin_theta1``, ``cos_theta2``, ``sin_theta2``, ``theta1_dot`` and ``theta2_dot``, one
decision per 0.2 s step. Done when the tip crosses the line; no time limit (the world goes on until it
is reset, as the pendulum does). Drawn from the side.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from typing import Any

from sim import tutors

from ..worlds.world import Choice, View, circle, line
from .classic_control import ClassicWorld

LINK = 1.0  # Gymnasium's LINK_LENGTH_1 and _2, metres


class AcrobotWorld(ClassicWorld):
    kind = "acrobot"
    title = "Acrobot (Gymnasium Acrobot-v1)"
    env_id = "Acrobot-v1"
    max_steps = 0
    controls = {"torque": Choice(actions=(-1, 0, 1), labels=("↺ -1", "none", "+1 ↻"), rest=0,
                                 keys=("arrowleft", "arrowdown", "arrowright"), buttons=(14, 13, 15), axis=0)}
    signals = ("cos_theta1", "sin_theta1", "cos_theta2", "sin_theta2", "theta1_dot", "theta2_dot")
    units = {"theta1_dot": "rad/s", "theta2_dot": "rad/s"}
    rate = 5.0  # 1 / AcrobotEnv.dt
    policy_axes = ("theta1_dot", "theta2_dot")
    fields = {"tip_height": float}
    view = View(bounds=(-2.2, -2.2, 2.2, 2.2), viewpoint="side",
                scenery=(line(((-2.2, LINK), (2.2, LINK)), "#28aa3c", 0.02),))

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        return lambda obs: {"torque": tutors.acrobot_tutor(obs)}

    def env_action(self, actions: Mapping[str, Hashable | None]) -> Any:
        a = actions["torque"]
        return 1 if a is None else int(a) + 1  # type: ignore[arg-type]

    def joints(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The elbow and the tip, the pivot at the origin, y up (the angles measured from hanging down)."""
        o = self.observations
        c1, s1 = o["cos_theta1"], o["sin_theta1"]
        c12 = c1 * o["cos_theta2"] - s1 * o["sin_theta2"]  # cos(theta1 + theta2)
        s12 = s1 * o["cos_theta2"] + c1 * o["sin_theta2"]
        elbow = (LINK * s1, -LINK * c1)
        return elbow, (elbow[0] + LINK * s12, elbow[1] - LINK * c12)

    def where(self) -> tuple[float, float]:
        return self.joints()[1]

    def extra_state(self) -> dict[str, Any]:
        return {"tip_height": self.joints()[1][1]}

    def drawing(self) -> list[dict[str, Any]]:
        elbow, tip = self.joints()
        return [line(((0.0, 0.0), elbow), "#3c6edc", 0.08), line((elbow, tip), "#c85028", 0.08),
                circle(0.0, 0.0, 0.06, "#303030"), circle(*elbow, 0.05, "#303030")]

    def caption(self) -> str:
        height = self.joints()[1][1]
        return f"tip {height:+.2f} m from the pivot (the line at {LINK:g} m)" + (
            " — above the line (reset to go on)" if self.done else "")


WORLD = AcrobotWorld
