"""The box-collecting rover (paper 4.2): learners ``left`` and ``right`` (wheel speeds in [-100, 100]) on
the camera's signals, drawn from above: walls, blue area, box, the rover with its whiskers and the
camera's field of view."""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import Any

from alex import Alex
from pydantic import BaseModel
from sim.arena import OBSERVATIONS, WHEELS, Arena
from sim.experiments import rover as experiment
from sim.tutors import CollectorTutor

from ..worlds.world import Amount, View, World, line, polygon, rectangle


class Point(BaseModel):
    x: float
    y: float


class Pose(Point):
    heading: float


def _wheel(name: str, keys: tuple[str, str], axis: int) -> Amount:
    return Amount(-100.0, 100.0, 0.0, f"{name} wheel", unit="%", keys=keys, axis=axis, invert=True,
                  tolerance=experiment.ACTION_TOLERANCE)


S = Arena.SIZE
X0, Y0, X1, Y1 = Arena.BLUE
FOV_RADIUS = 0.35  # the camera sees the half-plane in front; drawn as a half-disc of this radius


class ArenaWorld(World):
    kind = "arena"
    title = "Rover arena"
    #: On a broker, its observations are the camera's reading (green_* and blue_*, each only when seen).
    sensor = "camera"
    controls = {"left": _wheel("left", ("s", "w"), 1), "right": _wheel("right", ("k", "i"), 3)}
    signals = OBSERVATIONS
    units = {"green_distance": "camera px", "blue_distance": "camera px", "green_angle": "rad", "blue_angle": "rad"}
    rate = 1.0 / Arena.STEP_S  # one decision per cycle of its camera (250 ms)
    #: Shown at 20 Hz in real time: 50 ms of physics per part, a decision every 250 ms.
    PARTS = 5
    policy_axes = ("green_angle", "green_distance")
    arcade = ("left", "right")
    fields = {"boxes": int, "time_s": float, "rover": Pose, "box": Point}
    view = View(bounds=(-0.05, -0.05, S + 0.05, S + 0.05), viewpoint="above", scenery=(
        polygon(((0, 0), (S, 0), (S, S), (0, S)), "#eeeee8"),
        polygon(((X0, Y0), (X1, Y0), (X1, Y1), (X0, Y1)), "#3c6edc"),
        line(((0, 0), (S, 0), (S, S), (0, S), (0, 0)), "#787878", 0.02)))

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = Arena()
        super().__init__(world_id, seed, realtime)
        self.reset()

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        collector = CollectorTutor()
        return lambda obs: dict(zip(WHEELS, collector(obs), strict=True))

    def start_options(self, episode: int) -> dict[str, Any] | None:
        """The rover starts where the paper's does; after the first episode the box lies somewhere drawn
        from the episode's seed (the seed alone changes only the camera's noise)."""
        return {"random_box": True} if episode else None

    def make_learners(self) -> dict[str, Alex]:
        return experiment.make_learners(self.seed)

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        command = tuple(0.0 if actions.get(w) is None else float(actions[w]) for w in WHEELS)  # type: ignore[arg-type]
        self.reward += self.env.drive(command, Arena.STEP_S / parts)  # the boxes collected

    def end_period(self) -> None:
        self.observations = self.env.end_period()

    def where(self) -> tuple[float, float]:
        pose = self.env.pose
        return pose.x, pose.y

    def extra_state(self) -> dict[str, Any]:
        pose = self.env.pose
        bx, by = self.env.box_position
        return {"boxes": self.env.boxes, "time_s": self.env.time_s,
                "rover": {"x": pose.x, "y": pose.y, "heading": pose.heading}, "box": {"x": bx, "y": by}}

    def drawing(self) -> list[dict[str, Any]]:
        p = self.env.pose
        c, s = math.cos(p.heading), math.sin(p.heading)

        def at(x: float, y: float) -> tuple[float, float]:  # rover coordinates -> the arena's
            return p.x + c * x - s * y, p.y + s * x + c * y

        L, W = Arena.ROVER_LENGTH, Arena.ROVER_WIDTH
        tip = L / 2 + Arena.WHISKER_LENGTH
        arc = [at(FOV_RADIUS * math.cos(a), FOV_RADIUS * math.sin(a))
               for a in (-math.pi / 2 + i * math.pi / 18 for i in range(19))]
        bx, by = self.env.box_position
        return [
            line([at(0, 0), *arc, at(0, 0)], "#fabe28", 0.006),
            rectangle(bx, by, Arena.BOX_SIZE, Arena.BOX_SIZE, 0.0, "#28aa3c"),
            rectangle(p.x, p.y, L, W, p.heading, "#c85028"),
            *(line((at(L / 2, side * W / 2), at(tip, side * (W / 2 + Arena.WHISKER_FLARE))), "#282828", 0.008)
              for side in (-1, 1)),
            line((at(0, 0), at(0.12, 0)), "#dc1e1e", 0.012),
        ]

    def tally(self) -> dict[str, int]:
        return {"boxes": self.env.boxes}

    def caption(self) -> str:
        return f"boxes {self.env.boxes}, time {self.env.time_s:.1f} s"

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


WORLD = ArenaWorld
