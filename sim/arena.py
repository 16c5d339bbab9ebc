"""The box-collecting arena of paper 4.2: a Boe-bot-like rover, a green box, a blue area, a camera.

A top-down pymunk world (no gravity), Gymnasium-style: :meth:`Arena.reset` and :meth:`Arena.step`
return dict observations. See :class:`Arena` for the specification.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk
from gymnasium import spaces

#: The camera's observations (paper Figure 7), as the learners receive them.
OBSERVATIONS = ("green_distance", "green_angle", "blue_distance", "blue_angle")
WHEELS = ("left", "right")

WALL_FRICTION = 0.0  # smooth walls: a box pushed along a wall slides instead of wedging the rover
BOX_FRICTION = 0.5
GEAR_TORQUE = 10.0  # the wheels turn the rover hard enough to skid it off a wall it spins against
CM = 100.0  # pymunk works in centimetres (its default slop and iterations suit numbers of that size)


@dataclass(frozen=True)
class Pose:
    """Where the rover is: metres from the arena's lower-left corner, heading in radians (CCW from +x)."""

    x: float
    y: float
    heading: float


def is_number(v: Any) -> bool:
    """A real number, numpy's included, and not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def wrap_angle(a: float) -> float:
    """``a`` in (-pi, pi]."""
    return math.pi - (math.pi - a) % (2 * math.pi)


class Arena:
    """A 2 m x 2 m walled arena seen by an overhead camera, with a rover that pushes a box to a blue area.

    **Geometry (metres).** The floor is ``[0, 2] x [0, 2]`` inside four walls. The blue area is the
    square ``[0, 0.5] x [1.5, 2]`` (the upper-left corner). The green box is a 6 cm cube of 50 g.

    **The rover** is sized and geared like a Parallax Boe-bot: a 13 cm x 11 cm chassis of 0.7 kg, two
    wheels 10.5 cm apart driven by continuous-rotation servos whose top speed is 0.17 m/s at the wheel
    rim (about 50 rpm on 6.6 cm wheels). A wheel command is a percentage of that speed in
    [-100, 100], the sign giving the direction, so ``(100, 100)`` drives straight ahead at 0.17 m/s and
    ``(-50, 50)`` spins counter-clockwise in place at about 92 degrees per second. Two rigid, smooth
    whiskers, 9 cm long, stick out from the front corners and flare out by 3 cm at their tips, a
    funnel that guides a box met off-centre in between them (straight whiskers pinned such a box
    against the walls); the 6 cm box fits between them and is pushed, or carried round a turn, by them.
    The walls are smooth too (frictionless), so a box pushed along a wall slides. Floor friction is
    emulated as in pymunk's ``tank.py`` example: a kinematic control body carries the wheel velocities
    and drags the rover through a pivot joint and a gear joint whose forces are bounded (the wheels'
    traction), so a wall or a stuck box stops the rover; the box is held to the floor the same way,
    with less force.

    **Time.** One decision every 250 ms of simulated time (:attr:`STEP_S`), with the physics run in
    between at 100 Hz (25 sub-steps) with the wheel commands held.

    **The camera** hangs 2 m above the arena's centre and images the 2 m floor on 480 x 480 pixels
    (240 px per metre, so the diagonal is the paper's 680 px). For the green box and the blue area's
    centre it gives the distance to the rover's centre in pixels and the angle between the rover's
    front and the artefact in radians (positive to the left, in (-pi, pi]); a pair is sent only when the
    artefact is in front of the rover (``|angle| < pi / 2``). A step thus carries zero, two or four
    observations, named as in :data:`OBSERVATIONS`. The detection is not exact: each artefact's centre
    (and so each pair) is off by a seeded Gaussian error of ``camera_noise`` pixels (default 1) per
    axis, as a camera's blob centroid is; ``camera_noise=0`` gives exact geometry.

    **Collection.** When the box's centre is inside the blue area it counts as collected (``boxes``
    grows, ``step``'s reward is 1) and it is moved to a random place drawn from the arena's seeded
    generator: anywhere on the floor at least 12 cm from the walls, outside the blue area and at least
    30 cm from the rover. There is no terminal state; ``truncated`` comes when ``max_steps`` is given
    and reached.
    """

    SIZE = 2.0
    BLUE = (0.0, 1.5, 0.5, 2.0)  # x0, y0, x1, y1
    BOX_SIZE = 0.06
    BOX_MASS = 0.05
    ROVER_LENGTH = 0.13
    ROVER_WIDTH = 0.11
    ROVER_MASS = 0.7
    WHEEL_TRACK = 0.105
    MAX_WHEEL_SPEED = 0.17
    WHISKER_LENGTH = 0.09
    WHISKER_RADIUS = 0.004
    WHISKER_FLARE = 0.03
    WHISKER_FRICTION = 0.0
    STEP_S = 0.25
    PHYSICS_HZ = 100
    CAMERA_PIXELS = 480
    PX_PER_M = CAMERA_PIXELS / SIZE
    FIELD_OF_VIEW = math.pi  # the half-plane in front of the rover
    SPAWN_MARGIN = 0.12
    CORNER = 0.0
    SPAWN_CLEARANCE = 0.30
    START = Pose(1.0, 0.6, math.pi / 2)
    BOX_START = (1.3, 1.3)

    #: Gymnasium's spaces: each pair of the observation is there only when its artefact is in front (a
    #: ``Dict`` lists them all); the action is the two wheels' commands, percent of full speed.
    observation_space = spaces.Dict({
        "green_distance": spaces.Box(0.0, 680.0, dtype=np.float64),
        "green_angle": spaces.Box(-math.pi / 2, math.pi / 2, dtype=np.float64),
        "blue_distance": spaces.Box(0.0, 680.0, dtype=np.float64),
        "blue_angle": spaces.Box(-math.pi / 2, math.pi / 2, dtype=np.float64)})
    action_space = spaces.Box(-100.0, 100.0, shape=(2,), dtype=np.float64)

    def __init__(self, max_steps: int | None = None, camera_noise: float = 1.0) -> None:
        if not isinstance(camera_noise, (int, float)) or isinstance(camera_noise, bool) or not 0 <= camera_noise < 50:
            raise ValueError(f"camera_noise must be a number of pixels in [0, 50), not {camera_noise!r}")
        self.camera_noise = float(camera_noise)
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1):
            raise ValueError(f"max_steps must be a positive int or None, not {max_steps!r}")
        self.max_steps = max_steps
        self._rng = np.random.default_rng()
        self._camera_rng = np.random.default_rng()
        self._obs: dict[str, float] = {}
        self._build()

    # -- the world ------------------------------------------------------------------------------------

    def _build(self) -> None:
        space = pymunk.Space()
        space.iterations = 15
        space.collision_slop = 0.05
        static = space.static_body
        s = self.SIZE * CM
        c = self.CORNER * CM
        walls = [((0, 0), (s, 0)), ((s, 0), (s, s)), ((s, s), (0, s)), ((0, s), (0, 0))]
        if c > 0:
            walls += [((c, 0), (0, c)), ((s - c, 0), (s, c)), ((s, s - c), (s - c, s)), ((0, s - c), (c, s))]
        for a, b in walls:
            wall = pymunk.Segment(static, a, b, 1.0)
            wall.friction = WALL_FRICTION
            space.add(wall)

        box = pymunk.Body()
        shape = pymunk.Poly.create_box(box, (self.BOX_SIZE * CM, self.BOX_SIZE * CM), 0.1)
        shape.mass = self.BOX_MASS
        shape.friction = BOX_FRICTION
        space.add(box, shape)
        self._hold_to_floor(space, static, box, linear=0.3, angular=2.0)

        rover = pymunk.Body()
        half_l, half_w = self.ROVER_LENGTH * CM / 2, self.ROVER_WIDTH * CM / 2
        chassis = pymunk.Poly.create_box(rover, (2 * half_l, 2 * half_w), 0.2)
        chassis.mass = self.ROVER_MASS
        chassis.friction = 0.5
        space.add(rover, chassis)
        r = self.WHISKER_RADIUS * CM
        for side in (-1, 1):
            y = side * (half_w - r)
            tip = (half_l + self.WHISKER_LENGTH * CM, y + side * self.WHISKER_FLARE * CM)
            whisker = pymunk.Segment(rover, (half_l, y), tip, r)
            whisker.mass = 0.005
            whisker.friction = self.WHISKER_FRICTION
            space.add(whisker)

        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        space.add(control)
        pivot = pymunk.PivotJoint(control, rover, (0, 0), (0, 0))
        pivot.max_bias = 0  # no positional correction: the joint only matches velocities (traction)
        pivot.max_force = 30.0 * CM  # the wheels' traction (kg cm / s^2: about 4 g on the rover)
        gear = pymunk.GearJoint(control, rover, 0.0, 1.0)
        gear.max_bias = 0
        gear.max_force = GEAR_TORQUE * CM * CM
        space.add(pivot, gear)

        self._space, self._box, self._rover, self._control = space, box, rover, control
        self._dt = 1.0 / self.PHYSICS_HZ
        self._substeps = round(self.STEP_S * self.PHYSICS_HZ)

    @staticmethod
    def _hold_to_floor(space: pymunk.Space, static: pymunk.Body, body: pymunk.Body, linear: float,
                       angular: float) -> None:
        pivot = pymunk.PivotJoint(static, body, (0, 0), (0, 0))
        pivot.max_bias = 0
        pivot.max_force = linear * CM
        gear = pymunk.GearJoint(static, body, 0.0, 1.0)
        gear.max_bias = 0
        gear.max_force = angular * CM * CM
        space.add(pivot, gear)

    # -- Gymnasium-style API --------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[dict[str, float], dict[str, Any]]:
        """Rover at :attr:`START`, box at :attr:`BOX_START` (``options``: ``rover`` as ``(x, y, heading)``,
        ``box`` as ``(x, y)``, ``random_box`` for a drawn place); returns ``(observations, info)``."""
        options = dict(options or {})
        unknown = set(options) - {"rover", "box", "random_box"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}")
        if options.get("random_box") and "box" in options:
            raise ValueError("reset options 'box' and 'random_box' exclude each other")
        pose = Pose(*self._numbers("rover", options.get("rover", (self.START.x, self.START.y, self.START.heading)), 3))
        self._check_inside("rover", pose.x, pose.y, self.ROVER_LENGTH / 2)
        box = None if options.get("random_box") else self._numbers("box", options.get("box", self.BOX_START), 2)
        if box is not None:
            self._check_inside("box", box[0], box[1], self.BOX_SIZE / 2)
        # Everything is valid: from here on the arena changes. A fresh world, so that a reset with a seed
        # replays exactly (pymunk keeps contact impulses between steps).
        if seed is not None:
            self._rng, self._camera_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        self._build()
        for body in (self._rover, self._control):
            body.angle = pose.heading  # first: pymunk turns a body about its centre of gravity
            body.position = (pose.x * CM, pose.y * CM)
        self._space.reindex_shapes_for_body(self._rover)
        bx, by = self._spawn_point() if box is None else box
        self._place_box(bx, by)
        self._space.reindex_shapes_for_body(self._rover)
        self.boxes = 0
        self.steps = 0
        self.time_s = 0.0
        self.command = (0.0, 0.0)
        self._obs = self._look()
        return self.observe(), self.info()

    def step(self, action: Mapping[str, float] | Sequence[float]) -> tuple[dict[str, float], int, bool, bool, dict]:
        """Hold the wheel commands for one decision period; returns ``(obs, reward, terminated, truncated, info)``.

        ``action`` is ``{"left": l, "right": r}`` or ``(l, r)``, each in [-100, 100]; reward is the
        number of boxes collected during the period.
        """
        collected = self.drive(action, self.STEP_S)
        return self.end_period(), collected, False, self._truncated(), self.info()

    def drive(self, action: Mapping[str, float] | Sequence[float], seconds: float) -> int:
        """Physics only: hold the wheel commands for ``seconds`` (a part of a decision period, for a live
        view or a live tutor whose commands take effect at once); returns the boxes collected. The
        decision period ends with :meth:`end_period`."""
        left, right = self._check_action(action)
        substeps = round(seconds * self.PHYSICS_HZ)
        if not 0 < substeps <= self._substeps:
            raise ValueError(f"seconds must be within one decision period (0, {self.STEP_S}], not {seconds!r}")
        self.command = (left, right)
        v_l, v_r = left / 100 * self.MAX_WHEEL_SPEED * CM, right / 100 * self.MAX_WHEEL_SPEED * CM
        forward, turn = (v_l + v_r) / 2, (v_r - v_l) / (self.WHEEL_TRACK * CM)
        collected = 0
        # Every call into pymunk's C library lets the interpreter's lock go (cffi), and in a busy server
        # each costs a wait to get it back: the kinematic control body keeps its angular velocity (no
        # force or impulse acts on it), so it is set once, only the heading is read at each substep.
        control, rover, space, dt = self._control, self._rover, self._space, self._dt
        control.angular_velocity = turn
        for _ in range(substeps):
            heading = rover.angle
            control.velocity = (forward * math.cos(heading), forward * math.sin(heading))
            space.step(dt)
            if self._box_in_blue():
                collected += 1
                self._place_box(*self._spawn_point())
        self.boxes += collected
        self.time_s += substeps * self._dt
        return collected

    def end_period(self) -> dict[str, float]:
        """A decision period is over: count it; the camera sends a new frame (returned)."""
        self.steps += 1
        self.time_s = self.steps * self.STEP_S
        self._obs = self._look()
        return self.observe()

    def _truncated(self) -> bool:
        return self.max_steps is not None and self.steps >= self.max_steps

    def observe(self) -> dict[str, float]:
        """What the camera sent at the last step: a (distance, angle) pair per artefact in front."""
        return dict(self._obs)

    def _look(self) -> dict[str, float]:
        obs: dict[str, float] = {}
        rx, ry = self._rover.position
        heading = self._rover.angle
        sigma = self.camera_noise / self.PX_PER_M * CM
        jitter = self._camera_rng.normal(0.0, sigma, 4) if sigma else np.zeros(4)
        for k, (name, (tx, ty)) in enumerate((("green", self._box.position), ("blue", self.blue_centre_cm))):
            dx, dy = tx + jitter[2 * k] - rx, ty + jitter[2 * k + 1] - ry
            angle = wrap_angle(math.atan2(dy, dx) - heading)
            if abs(angle) < self.FIELD_OF_VIEW / 2:
                obs[f"{name}_distance"] = math.hypot(dx, dy) / CM * self.PX_PER_M
                obs[f"{name}_angle"] = angle
        return obs

    def info(self) -> dict[str, Any]:
        """Ground truth for plots and the UI (never given to the learners)."""
        p = self.pose
        bx, by = self.box_position
        return {"boxes": self.boxes, "time_s": self.time_s, "rover": {"x": p.x, "y": p.y, "heading": p.heading},
                "box": {"x": bx, "y": by}}

    # -- state ------------------------------------------------------------------------------------------

    @property
    def pose(self) -> Pose:
        x, y = self._rover.position
        return Pose(x / CM, y / CM, wrap_angle(self._rover.angle))

    @property
    def box_position(self) -> tuple[float, float]:
        x, y = self._box.position
        return x / CM, y / CM

    @property
    def blue_centre_cm(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.BLUE
        return (x0 + x1) / 2 * CM, (y0 + y1) / 2 * CM

    # -- internals --------------------------------------------------------------------------------------

    def _box_in_blue(self) -> bool:
        x, y = self.box_position
        x0, y0, x1, y1 = self.BLUE
        return x0 <= x <= x1 and y0 <= y <= y1

    def _place_box(self, x: float, y: float) -> None:
        self._box.position = (x * CM, y * CM)
        self._box.velocity = (0, 0)
        self._box.angular_velocity = 0
        self._box.angle = 0
        self._space.reindex_shapes_for_body(self._box)

    def _spawn_point(self) -> tuple[float, float]:
        m, s = self.SPAWN_MARGIN, self.SIZE
        x0, y0, x1, y1 = self.BLUE
        rx, ry = self.pose.x, self.pose.y
        while True:
            x, y = (float(v) for v in self._rng.uniform(m, s - m, 2))
            in_blue = x0 - self.BOX_SIZE <= x <= x1 + self.BOX_SIZE and y0 - self.BOX_SIZE <= y <= y1 + self.BOX_SIZE
            if not in_blue and math.hypot(x - rx, y - ry) >= self.SPAWN_CLEARANCE:
                return x, y

    @staticmethod
    def _numbers(what: str, value: Any, n: int) -> tuple[float, ...]:
        """``value`` as ``n`` finite floats, or a ``ValueError`` naming ``what``."""
        try:
            items = list(value)
        except TypeError:
            raise ValueError(f"{what} must be {n} numbers, not {value!r}") from None
        if len(items) != n or not all(is_number(v) and math.isfinite(v) for v in items):
            raise ValueError(f"{what} must be {n} finite numbers, not {value!r}")
        return tuple(float(v) for v in items)

    def _check_inside(self, what: str, x: float, y: float, margin: float) -> None:
        if not (margin <= x <= self.SIZE - margin and margin <= y <= self.SIZE - margin):
            raise ValueError(f"{what} position ({x}, {y}) is outside the arena")

    @staticmethod
    def _check_action(action: Mapping[str, float] | Sequence[float]) -> tuple[float, float]:
        if isinstance(action, Mapping):
            missing = [w for w in WHEELS if w not in action]
            if missing or len(action) != 2:
                raise ValueError(f"action must give exactly the wheels {WHEELS}, not {sorted(action)}")
            values = [action[w] for w in WHEELS]
        else:
            values = list(action)
            if len(values) != 2:
                raise ValueError(f"action must be (left, right), not {action!r}")
        out = []
        for w, v in zip(WHEELS, values):
            if not is_number(v) or not math.isfinite(v) or not -100 <= v <= 100:
                raise ValueError(f"{w} wheel command must be a number in [-100, 100], not {v!r}")
            out.append(float(v))
        return out[0], out[1]
