"""Scripted tutors: they act as a person would, from what the learners perceive."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np


def mountain_car_tutor(observations: Mapping[str, float]) -> int:
    """The virtual tutor of the paper's Algorithm 2: push in the direction of the velocity.

    >>> mountain_car_tutor({"position": -0.5, "velocity": 0.0}), mountain_car_tutor({"velocity": -0.01})
    (1, -1)
    """
    return -1 if observations["velocity"] < 0 else 1


# -- Gymnasium's classic control -------------------------------------------------------------------------

#: The direction of the LQR gain of the cart-pole linearised upright (Q = I, R = 1, Gymnasium's masses
#: and lengths), rounded: for a bang-bang push only the direction matters. Reaches 500 on every test seed.
CARTPOLE_GAINS = np.array([1.0, 2.3, 31.9, 8.2])
CARTPOLE_SIGNALS = ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity")


def cartpole_tutor(observations: Mapping[str, float]) -> int:
    """Linear state feedback on CartPole-v1: push right (1) when ``k @ s > 0``, else left (0).

    >>> cartpole_tutor({"cart_position": 0.0, "cart_velocity": 0.0, "pole_angle": 0.05, "pole_angular_velocity": 0.0})
    1
    """
    return 1 if float(CARTPOLE_GAINS @ [observations[s] for s in CARTPOLE_SIGNALS]) > 0 else 0


#: Pendulum-v1's dynamics: angular acceleration ``G * sin(theta) + 3 * torque`` (g = 10, m = l = 1).
PENDULUM_G = 15.0
PENDULUM_KP, PENDULUM_KD, PENDULUM_KE = 12.0, 3.0, 2.0
#: PD near the top: within acos(0.9) = 26 degrees (the 2 N m motor holds the pendulum against gravity
#: only within asin(3 * 2 / 15) = 24 degrees; the swing-up brings it there nearly at rest).
PENDULUM_TOP = 0.9


def pendulum_tutor(observations: Mapping[str, float]) -> float:
    """Pendulum-v1's swing-up: energy shaping (torque along the velocity while the energy is short of the
    upright's), a PD controller near the top; torque clipped to [-2, 2]."""
    cos, sin, omega = observations["cos_theta"], observations["sin_theta"], observations["angular_velocity"]
    if cos > PENDULUM_TOP:
        u = -(PENDULUM_KP * math.atan2(sin, cos) + PENDULUM_KD * omega)
    else:
        energy = 0.5 * omega * omega + PENDULUM_G * (cos - 1.0)  # 0 upright at rest
        u = -PENDULUM_KE * energy * (omega if omega != 0.0 else 1.0)
    return float(min(2.0, max(-2.0, u)))


def acrobot_tutor(observations: Mapping[str, float]) -> int:
    """Acrobot-v1's swing-up by pumping: the torque (-1 or 1) along the second joint's velocity, which
    feeds the swing energy; the tip crosses the line in 65 to 125 steps from the seeds tested.

    >>> acrobot_tutor({"theta2_dot": 0.3}), acrobot_tutor({"theta2_dot": -0.1})
    (1, -1)
    """
    return 1 if observations["theta2_dot"] > 0 else -1


# -- the rover ------------------------------------------------------------------------------------------

#: The wheel commands a person uses on a two-stick gamepad for this task: full ahead, an arc to either
#: side (one stick half-way), a spin in place either way (sticks half-way, opposite). ``(left, right)``.
FORWARD = (100.0, 100.0)
ARC_LEFT = (50.0, 100.0)
ARC_RIGHT = (100.0, 50.0)
SPIN_LEFT = (-50.0, 50.0)
SPIN_RIGHT = (50.0, -50.0)
COMMANDS = (FORWARD, ARC_LEFT, ARC_RIGHT, SPIN_LEFT, SPIN_RIGHT)

Command = tuple[float, float]


class CollectorTutor:
    """A competent box collector driving from the camera's observations only (paper 4.2).

    No box in front: spin left to look for it. Box in front but not between the whiskers: steer to it.
    Box held (close and centred): steer to the blue area if it is in front, else arc left with the box
    until it is (a spin would jam a box held against a wall). Steering: straight ahead when the target
    is within ``aim`` radians of the front, an arc when it is a little off, a spin when it is far off.

    It never errs and, by default, reacts at once (``delay`` decisions late if asked: a reaction time
    makes the commands a function of past frames, which the learners cannot see).

    >>> CollectorTutor().policy({"green_distance": 100.0, "green_angle": 0.0})
    (100.0, 100.0)
    >>> CollectorTutor().policy({})
    (-50.0, 50.0)
    """

    #: The box is held when it is this close (camera pixels, centre to centre) and this centred.
    HELD_DISTANCE = 40.0
    HELD_ANGLE = 0.35

    def __init__(self, aim: float = 0.15, spin: float = 0.6, delay: int = 0) -> None:
        if delay < 0:
            raise ValueError(f"delay must be >= 0 steps, not {delay}")
        self.aim = aim
        self.spin = spin
        self.delay = delay
        self.reset()

    def steer(self, angle: float) -> Command:
        """The command that brings a target at ``angle`` (radians, positive left) ahead."""
        if abs(angle) <= self.aim:
            return FORWARD
        if abs(angle) <= self.spin:
            return ARC_LEFT if angle > 0 else ARC_RIGHT
        return SPIN_LEFT if angle > 0 else SPIN_RIGHT

    def __call__(self, obs: Mapping[str, float]) -> Command:
        """The command given now: the decision on what the camera showed ``delay`` steps ago."""
        self._seen.append(dict(obs))
        if len(self._seen) > self.delay + 1:
            self._seen.pop(0)
        return self.policy(self._seen[0])

    def policy(self, obs: Mapping[str, float]) -> Command:
        """The decision for one camera frame."""
        if "green_angle" not in obs:
            return SPIN_LEFT
        held = obs["green_distance"] <= self.HELD_DISTANCE and abs(obs["green_angle"]) <= self.HELD_ANGLE
        if not held:
            return self.steer(obs["green_angle"])
        if "blue_angle" in obs:
            return self.steer(obs["blue_angle"])
        return ARC_LEFT

    def reset(self) -> None:
        """Forget the frames seen (a new session)."""
        self._seen: list[dict[str, float]] = []


class HumanTutor:
    """A person on a gamepad: the collector's decisions, late, imprecise and now and then wrong (seeded).

    - **Reaction time**: when what the person means to do changes, the sticks follow only after a
      random 0 to ``reaction`` decisions (default 1: up to 250 ms, 125 ms on average); meanwhile the
      previous command goes on. (A fixed lag on every frame instead, ``delay``, makes the commands a
      function of frames the learners no longer see: even a nearest-neighbour imitator of such a
      demonstration fails. The paper assumes a tutor whose decisions the camera explains.)
    - **Imprecision**: each stick is off by a random amount up to ``jitter`` percent (default 10).
    - **Mistakes**: with probability ``mistake_rate`` per step (default 2%) the person starts a wrong
      command (another of :data:`COMMANDS`) and keeps it 2 to 4 steps before noticing.
    """

    def __init__(self, seed: int | None = None, reaction: int = 1, jitter: float = 10.0, mistake_rate: float = 0.02,
                 delay: int = 0) -> None:
        for name, v in (("reaction", reaction), ("delay", delay)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative int of steps, not {v!r}")
        if not 0 <= jitter <= 100:
            raise ValueError(f"jitter must be in [0, 100] percent, not {jitter!r}")
        if not 0 <= mistake_rate <= 1:
            raise ValueError(f"mistake_rate must be a probability, not {mistake_rate!r}")
        self._rng = np.random.default_rng(seed)
        self.collector = CollectorTutor(delay=delay)
        self.reaction, self.jitter, self.mistake_rate = reaction, jitter, mistake_rate
        self.reset()

    def reset(self) -> None:
        """A new session: forget the frames seen and any mistake under way."""
        self.collector.reset()
        self._wanted: list[Command] = []
        self._acted = 0
        self._mistake: Command | None = None
        self._mistake_left = 0
        self.mistaken = False
        #: What the person meant to command at the last step (before imprecision and any mistake).
        self.intended: Command | None = None
        #: Steps on which the person was making a mistake.
        self.mistakes = 0

    def intent(self, obs: Mapping[str, float]) -> Command:
        """What the person means to do now, reaction time included (before imprecision and mistakes).

        The decision taken on the frame of ``k`` steps ago, ``k`` drawn in 0..``reaction`` at each step,
        never on an older frame than the one acted on at the previous step.
        """
        self._wanted.append(self.collector(obs))
        t = len(self._wanted) - 1
        self._acted = max(self._acted, t - int(self._rng.integers(0, self.reaction + 1)))
        del self._wanted[: max(0, len(self._wanted) - self.reaction - 1)]
        offset = t + 1 - len(self._wanted)
        return self._wanted[self._acted - offset]

    def __call__(self, obs: Mapping[str, float]) -> Command:
        intended = self.intent(obs)
        self.intended = intended
        if self._mistake_left == 0 and self._rng.random() < self.mistake_rate:
            wrong = [c for c in COMMANDS if c != intended]
            self._mistake = wrong[int(self._rng.integers(len(wrong)))]
            self._mistake_left = int(self._rng.integers(2, 5))
        #: Whether the command just given is a mistake.
        self.mistaken = self._mistake_left > 0
        if self.mistaken:
            self._mistake_left -= 1
            self.mistakes += 1
            intended = self._mistake  # type: ignore[assignment]
        noise = self._rng.uniform(-self.jitter, self.jitter, 2)
        return tuple(float(min(100.0, max(-100.0, round(c + n)))) for c, n in zip(intended, noise))  # type: ignore[return-value]
