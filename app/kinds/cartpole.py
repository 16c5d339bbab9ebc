"""Gymnasium's ``CartPole-v1``: keep a pole upright on a cart by pushing the cart left or right.

One learner ``push`` with Gymnasium's actions, 0 (push left) and 1 (push right), on its observations
``cart_position``, ``cart_velocity``, ``pole_angle`` and ``pole_angular_velocity``, one decision per
20 ms step. There is no rest action: the cart is always pushed, so with nobody at the controls a world in
demonstration waits, and a stop (Space) is hands off. Done when the pole falls (more than 12 degrees,
or the cart off the track) or after 500 steps, Gymnasium's limit. Drawn from the side.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import Any

from sim import tutors

from ..worlds.world import Choice, View, circle, line, rectangle
from .classic_control import ClassicWorld

TRACK = 2.4  # Gymnasium's x_threshold: past it the episode ends
POLE = 1.0  # the pole's length (Gymnasium's ``length`` is half of it)
CART_WIDTH, CART_HEIGHT = 0.5, 0.3


class CartPoleWorld(ClassicWorld):
    kind = "cartpole"
    title = "Cart-pole (Gymnasium CartPole-v1)"
    env_id = "CartPole-v1"
    max_steps = None  # Gymnasium's registered 500 steps
    controls = {"push": Choice(actions=(0, 1), labels=("← push left", "push right →"), rest=None,
                               keys=("arrowleft", "arrowright"), buttons=(14, 15), axis=0)}
    signals = tutors.CARTPOLE_SIGNALS
    units = {"cart_position": "m", "cart_velocity": "m/s", "pole_angle": "rad", "pole_angular_velocity": "rad/s"}
    rate = 50.0  # 1 / CartPoleEnv.tau: its own time (the speed control slows it for a person)
    policy_axes = ("pole_angle", "pole_angular_velocity")
    fields = {"cart_position": float, "pole_angle": float, "balancing_steps": int}
    view = View(bounds=(-TRACK - 0.3, -0.4, TRACK + 0.3, 1.4), viewpoint="side",
                scenery=(line(((-TRACK, 0.0), (TRACK, 0.0)), "#505050", 0.02),
                         line(((-TRACK, -0.1), (-TRACK, 0.1)), "#dc1e1e", 0.02),
                         line(((TRACK, -0.1), (TRACK, 0.1)), "#dc1e1e", 0.02)))

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        return lambda obs: {"push": tutors.cartpole_tutor(obs)}

    def env_action(self, actions: Mapping[str, Hashable | None]) -> Any | None:
        return actions["push"]

    def where(self) -> tuple[float, float]:
        return self.observations["cart_position"], CART_HEIGHT / 2

    def extra_state(self) -> dict[str, Any]:
        return {"cart_position": self.observations["cart_position"], "pole_angle": self.observations["pole_angle"],
                "balancing_steps": self.env.steps}

    def drawing(self) -> list[dict[str, Any]]:
        x, th = self.observations["cart_position"], self.observations["pole_angle"]
        top = (x + POLE * math.sin(th), CART_HEIGHT + POLE * math.cos(th))
        return [rectangle(x, CART_HEIGHT / 2, CART_WIDTH, CART_HEIGHT, 0.0, "#303030"),
                line(((x, CART_HEIGHT), top), "#c85028", 0.06), circle(x, CART_HEIGHT, 0.04, "#787878")]

    def caption(self) -> str:
        ending = ""
        if self.env.terminated:
            ending = " — the pole fell (reset to go on)"
        elif self.env.truncated:
            ending = f" — balanced for {self.env.max_steps} steps (reset to go on)"
        return (f"pole {math.degrees(self.observations['pole_angle']):+.1f}°, cart at "
                f"{self.observations['cart_position']:+.2f} m, step {self.env.steps}" + ending)


WORLD = CartPoleWorld
