"""Worlds: a simulation and the ALEX instances that control its effectors, stepped as one.

A world knows nothing of the web or of threads (its owner, :mod:`app.ownership.owner`, serialises every
access). One step: the learners read the observations, each takes its tutor's action (or none: idle),
and the actions they return drive the simulation. The step's record (:class:`app.worlds.step.Step`:
observations, tutor actions, applied actions, feedback) is what the store keeps and what a replay feeds
to fresh learners.

**A kind of world is one module of** :mod:`app.kinds`: a subclass of :class:`World` that declares
everything the rest of the server reads from it, and nothing else needs to know of it:

- ``controls``: per learner, its action space as a control a person holds (:class:`Choice`: a few
  actions, buttons and keys; :class:`Amount`: a number in a range, a pad, a stick axis and two keys),
  with the *rest* value (the control untouched); the learners' names, their action spaces, the check of a
  tutor's action and the drive page's controls all come from it;
- ``signals`` (what its learners observe), ``rate`` (decisions per second in real time), ``PARTS`` (how
  often a real-time period is shown), ``policy_axes`` (the two signals the policy map starts on);
- ``fields``: the names and types of what its state adds to the common fields (the API's schema is built
  from them);
- ``view``: how it is drawn, as 2-D shapes in its own units (:func:`polygon`, :func:`line`,
  :func:`circle`): the fixed scenery once, and :meth:`World.drawing` for what moves. The viser scene and
  the drive page's canvas both draw these shapes, so a new kind is seen everywhere without code of its own.
"""

from __future__ import annotations

import functools

import math
import secrets
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from alex import Alex, Interval

from .learners import Asked, Learner, LocalTeam, Team
from .step import Step


class WorldDone(Exception):
    """The episode is over (the car reached the goal): reset the world to go on."""


# -- controls: a learner's action space as a person holds it -------------------------------------------------


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


@dataclass(frozen=True)
class Choice:
    """A learner that takes one of a few actions (the car's motor: -1, 0, 1).

    ``labels`` name the actions on the drive page's buttons; ``keys`` are the keyboard keys
    (``KeyboardEvent.key``, lower case; ``""``: none) and ``buttons`` the standard-mapping gamepad buttons
    (``-1``: none) that hold each one; ``axis`` is a gamepad axis whose two directions pick the first and
    the last action.
    """

    actions: tuple[int, ...]
    labels: tuple[str, ...]
    #: The action of the control untouched; ``None``: it has none (the cart-pole is always pushed one way
    #: or the other): a stop is then hands off, and the world waits for an action.
    rest: int | None
    keys: tuple[str, ...] = ()
    buttons: tuple[int, ...] = ()
    axis: int | None = None

    def __post_init__(self) -> None:
        if len(self.labels) != len(self.actions) or (self.rest is not None and self.rest not in self.actions):
            raise ValueError(f"a Choice needs a label per action and its rest among {self.actions} (or None)")
        for name in ("keys", "buttons"):
            if getattr(self, name) and len(getattr(self, name)) != len(self.actions):
                raise ValueError(f"a Choice's {name} are one per action")

    @property
    def space(self) -> tuple[int, ...]:
        """The learner's ``action_space``."""
        return self.actions

    def check(self, learner: str, action: Any) -> int:
        """The action as the learner takes it, or ``ValueError`` naming what is wrong."""
        if not _is_number(action) or action not in self.actions:
            raise ValueError(f"action {action!r} for {learner} is not one of {list(self.actions)}")
        return int(action)

    def describe(self) -> dict[str, Any]:
        return {"type": "choice", "actions": list(self.actions), "labels": list(self.labels), "rest": self.rest,
                "keys": list(self.keys), "buttons": list(self.buttons), "axis": self.axis}


@dataclass(frozen=True)
class Amount:
    """A learner that takes a number in ``[low, high]`` (a wheel's speed, a torque).

    On the drive page: a pad (``vertical`` or not), the gamepad ``axis`` of the standard mapping and
    ``keys`` = (low, high) holding the ends. A stick's axis and a pad are positive down and right;
    ``invert`` makes up (or left) the high end, as a wheel's speed on a stick pushed forward.
    Commands within ``tolerance`` are the same action to the learner (a person's hand is never twice
    at the same place).
    """

    low: float
    high: float
    rest: float
    label: str
    unit: str = ""
    keys: tuple[str, str] | tuple[()] = ()
    axis: int | None = None
    invert: bool = False
    vertical: bool = True
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        if not self.low <= self.rest <= self.high:
            raise ValueError(f"an Amount's rest {self.rest} is outside [{self.low}, {self.high}]")

    @property
    def space(self) -> Interval:
        return Interval(self.low, self.high)

    def check(self, learner: str, action: Any) -> float:
        if not _is_number(action) or not self.low <= action <= self.high:
            raise ValueError(f"action {action!r} for {learner} is not a number in [{self.low:g}, {self.high:g}]")
        return float(action)

    @property
    def resolution(self) -> float:
        """The step a live input (a pad, a stick) is quantised to before it is taught: the learner's
        tolerance (commands closer are one action to it), else a two-hundredth of the range."""
        return self.tolerance if self.tolerance > 0 else (self.high - self.low) / 200

    def describe(self) -> dict[str, Any]:
        return {"type": "amount", "low": self.low, "high": self.high, "rest": self.rest, "label": self.label,
                "unit": self.unit, "keys": list(self.keys), "axis": self.axis, "invert": self.invert,
                "vertical": self.vertical, "resolution": self.resolution}


Control = Choice | Amount


# -- drawing: 2-D shapes in a world's own units, y up ---------------------------------------------------------

Shape = dict[str, Any]


def polygon(points: Iterable[tuple[float, float]], fill: str) -> Shape:
    """A filled convex polygon; ``fill`` is ``#rrggbb``."""
    return {"shape": "polygon", "points": [[float(x), float(y)] for x, y in points], "fill": fill}


def line(points: Iterable[tuple[float, float]], stroke: str, width: float) -> Shape:
    """A polyline ``width`` wide (in the world's units)."""
    return {"shape": "line", "points": [[float(x), float(y)] for x, y in points], "stroke": stroke,
            "width": float(width)}


def circle(x: float, y: float, r: float, fill: str) -> Shape:
    return {"shape": "circle", "x": float(x), "y": float(y), "r": float(r), "fill": fill}


def rectangle(cx: float, cy: float, length: float, width: float, heading: float, fill: str) -> Shape:
    """A ``length`` x ``width`` rectangle centred on ``(cx, cy)``, its length along ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    corners = ((length / 2, width / 2), (-length / 2, width / 2), (-length / 2, -width / 2), (length / 2, -width / 2))
    return polygon(((cx + c * x - s * y, cy + s * x + c * y) for x, y in corners), fill)


@dataclass(frozen=True)
class View:
    """How a kind is drawn: the drawing's ``bounds`` (x0, y0, x1, y1), the ``viewpoint`` it is seen
    from (``"above"``, ``"side"``: a caption for the reader) and the shapes that never move."""

    bounds: tuple[float, float, float, float]
    viewpoint: str
    scenery: tuple[Shape, ...] = field(default=())

    def describe(self) -> dict[str, Any]:
        return {"bounds": list(self.bounds), "viewpoint": self.viewpoint, "scenery": list(self.scenery)}


# -- the world ----------------------------------------------------------------------------------------------


def episode_seed(seed: int, episode: int) -> int:
    """The seed an episode's simulation starts from: the world's own for its first, one drawn from both
    numbers for the others (numpy's ``SeedSequence``: independent of the neighbouring seeds' episodes)."""
    if episode == 0:
        return seed
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


class World:
    """The common part of every kind (see the module docstring for what a kind declares)."""

    kind: ClassVar[str] = ""
    #: What a person calls it.
    title: ClassVar[str] = ""
    controls: ClassVar[dict[str, Control]] = {}
    #: The observations its learners see (a snapshot ranging over any other is refused).
    signals: ClassVar[tuple[str, ...]] = ()
    #: Their units, for the UI's axes (a signal left out has none).
    units: ClassVar[dict[str, str]] = {}
    #: Decisions per second when it runs in real time (the default; a server may set its own).
    rate: ClassVar[float] = 1.0
    #: Parts a real-time decision period is cut into: the simulation is shown (and a live tutor's command
    #: takes effect) at each part, the learners decide once per period.
    PARTS: ClassVar[int] = 1
    #: The two signals the policy map shows first.
    policy_axes: ClassVar[tuple[str, str]] = ("", "")
    #: A differential drive's (left, right) learners, two amounts: the drive page then offers an arcade
    #: mode (one stick or the arrow keys: forward and turn, mixed into the two wheels) besides one control
    #: per wheel.
    arcade: ClassVar[tuple[str, str] | None] = None
    #: The sensor name its observations are published under when its learners are devices on a broker.
    sensor: ClassVar[str] = "sensors"
    #: What its state adds to the common fields: name -> type (the API's schema is built from these).
    fields: ClassVar[dict[str, Any]] = {}
    view: ClassVar[View] = View((0.0, 0.0, 1.0, 1.0), "above")
    #: The kind's simulation: an environment under ``sim/`` (Gymnasium-style), made by the kind's ``__init__``.
    env: Any
    #: Derived from ``controls``: the learners' names, and the tutor's input with the controls at rest.
    learner_names: ClassVar[tuple[str, ...]] = ()
    rest: ClassVar[dict[str, Hashable | None]] = {}
    MAX_MARKS = 2000
    TRAIL = 400

    def __init_subclass__(cls, abstract: bool = False, **kwargs: Any) -> None:
        """A kind's declaration is checked when its module is read: a mistake in a new kind's file is
        found at start-up, with its name, not at the first request that needs it. (``abstract``: a common
        part of several kinds, not a kind, is not checked.)"""
        super().__init_subclass__(**kwargs)
        if abstract:
            return
        cls.learner_names = tuple(cls.controls)
        cls.rest = {n: c.rest for n, c in cls.controls.items()}
        if not cls.kind or not cls.controls or not cls.signals or cls.rate <= 0 or cls.PARTS < 1:
            raise TypeError(f"world kind {cls.__name__} must declare kind, controls, signals, a rate and PARTS")
        if not set(cls.policy_axes) <= set(cls.signals) or len(set(cls.policy_axes)) != 2:
            raise TypeError(f"{cls.kind}: policy_axes {cls.policy_axes} must be two of its signals {cls.signals}")
        if cls.arcade is not None and (len(set(cls.arcade)) != 2 or not all(
                isinstance(cls.controls.get(n), Amount) for n in cls.arcade)):
            raise TypeError(f"{cls.kind}: arcade {cls.arcade} must name two of its amount controls")

    def __init__(self, world_id: str, seed: int | None, realtime: bool) -> None:  # noqa: D107
        self.id = world_id
        # Always a concrete seed: a replay of the record into fresh learners must make the same choices.
        self.seed = seed if seed is not None else secrets.randbelow(2**31)
        self.realtime = realtime
        self.mode = "demonstration"
        self.steps = 0
        #: Its learners, in this process or on devices (:mod:`app.worlds.learners`): stepped one way.
        self.team: Team = LocalTeam(self.make_learners())
        self.observations: dict[str, float] = {}
        self.actions: dict[str, Hashable | None] = {n: None for n in self.learner_names}
        #: Where the world was when a learner created a Context agent (the most recent :attr:`MAX_MARKS`).
        self.creations: list[tuple[float, float]] = []
        #: Where it was at its latest :attr:`TRAIL` decisions (what the UI draws as its trail).
        self.trail: deque[tuple[float, float]] = deque(maxlen=self.TRAIL)
        #: What the simulation gave since the last decision (a kind's :meth:`advance` adds its rewards).
        self.reward = 0.0
        #: The record of the decision whose period is under way (completed by :meth:`finish`).
        self._open: Step | None = None
        #: The step of the frame the decision asked is learnt with, when not its own (:meth:`ask`).
        self._answered: int | None = None
        #: The joint commands the tutor gave (a kind of several learners: the rover's pair of wheel speeds),
        #: what :meth:`judge` holds the learners' joint proposals to.
        self.shown: set[tuple[float, ...]] = set()
        self._shown_array = np.zeros((0, len(self.controls)))

    @property
    def learners(self) -> Mapping[str, Learner]:
        """The learners by name, to read (:class:`app.worlds.learners.Learner`)."""
        return self.team.learners

    @property
    def devices(self) -> Team | None:
        """The team of devices its learners are on (:class:`app.worlds.device_team.DeviceTeam`), or ``None``."""
        return self.team if self.team.remote else None

    def use_team(self, team: Team) -> None:
        """From now on the learners are ``team``'s (started; a device world's devices on a broker)."""
        self.team = team

    def put_learner(self, name: str, learner: Alex) -> None:
        """``learner`` in place of the learner ``name`` (on its device, for a device world)."""
        self.team.put(name, learner)

    # -- what a kind provides ---------------------------------------------------------------------------

    @classmethod
    def scripted_tutor(cls) -> Callable[[Mapping[str, float]], dict[str, Hashable]]:
        """A fresh competent scripted tutor of the kind: observations -> an action per learner (the tests,
        the API's fuzzing and the benches teach every kind with it, so none of them names a kind)."""
        raise NotImplementedError(f"kind {cls.kind} has no scripted tutor")

    def make_learners(self) -> dict[str, Alex]:
        """One ALEX per control, on its action space (and tolerance), seeded apart; the library's
        defaults otherwise (a kind may choose its own parameters)."""
        return {n: Alex(seed=self.seed * len(self.controls) + i, action_space=c.space,
                        action_tolerance=getattr(c, "tolerance", 0.0))
                for i, (n, c) in enumerate(self.controls.items())}

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        """Drive the simulation ``1 / parts`` of a decision period with these actions (``None``: at rest)."""
        raise NotImplementedError

    def end_period(self) -> None:
        """The decision period is over: the observations of the next decision (nothing to do where one
        ``advance`` is the whole period)."""

    def reset(self, episode: int = 0) -> None:
        """The simulation at the start of ``episode``, no action applied yet: seeded by the world's seed and
        the episode's number (:func:`episode_seed`), so each episode a person teaches starts somewhere else
        (the arena's rover and box, the pendulum's angle) and every one is reproducible; the first starts
        from the world's seed itself. By default the kind's environment (``self.env``, under ``sim/``) is
        reset the Gymnasium way, ``reset(seed=...)`` giving the first observations."""
        self.observations, _ = self.env.reset(seed=episode_seed(self.seed, episode), options=self.start_options(episode))
        self.actions = {n: None for n in self.learner_names}

    def start_options(self, episode: int) -> dict[str, Any] | None:
        """The environment's reset options for ``episode`` (a kind whose start the seed does not draw gives
        one here: the arena's box somewhere drawn after the first episode)."""
        return None

    def marks_state(self) -> dict[str, Any]:
        """The creation marks and the trail, to keep (rounded: they are a picture)."""
        return {"created": [[round(x, 5), round(y, 5)] for x, y in self.creations],
                "trail": [[round(x, 5), round(y, 5)] for x, y in self.trail]}

    def restore_marks(self, saved: Mapping[str, Any]) -> None:
        """The marks and trail kept (:meth:`marks_state`); what does not look like them is left out."""
        def points(key: str) -> list[tuple[float, float]]:
            out = []
            for p in saved.get(key) or ():
                if isinstance(p, (list, tuple)) and len(p) == 2 and all(isinstance(v, (int, float)) for v in p):
                    out.append((float(p[0]), float(p[1])))
            return out

        self.creations = points("created")[-self.MAX_MARKS:]
        self.trail = deque(points("trail"), maxlen=self.TRAIL)

    def where(self) -> tuple[float, float]:
        """A 2-D place in the drawing's units, for marks and trails: the car on its hill, the rover."""
        raise NotImplementedError

    @property
    def terminated(self) -> bool:
        """The simulation is in a terminal state (the car at its goal, the pole fallen)."""
        return False

    @property
    def truncated(self) -> bool:
        """The simulation reached its time limit (the cart-pole's 500 steps)."""
        return False

    @property
    def done(self) -> bool:
        """The episode is over: no decision until a reset."""
        return self.terminated or self.truncated

    def extra_state(self) -> dict[str, Any]:
        """The values of :attr:`fields` now."""
        raise NotImplementedError

    def drawing(self) -> list[Shape]:
        """What moves, drawn over :attr:`view`'s scenery."""
        raise NotImplementedError

    def caption(self) -> str:
        """A line on where the world is (the UI and the drive page show it)."""
        return ""

    def tally(self) -> dict[str, int]:
        """What the kind counts as done (the arena's boxes), kept with every record: an episode's tally
        is its last record's less its first's."""
        return {}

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

    @classmethod
    def describe(cls) -> dict[str, Any]:
        """The kind's declaration as JSON (``GET /api/kinds``: what the drive page builds itself from)."""
        return {"kind": cls.kind, "title": cls.title, "signals": list(cls.signals), "units": dict(cls.units),
                "rate": cls.rate,
                "parts": cls.PARTS, "policy_axes": list(cls.policy_axes), "rest": dict(cls.rest),
                "controls": {n: c.describe() for n, c in cls.controls.items()}, "view": cls.view.describe(),
                "arcade": list(cls.arcade) if cls.arcade else None}

    def check_action(self, learner: str, action: Any) -> Hashable:
        """The action as the learner takes it, or ``ValueError`` naming what is wrong."""
        return self.controls[learner].check(learner, action)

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

    def step(self, tutor: Mapping[str, Hashable | None], episode: int = 0) -> Step:
        """One whole decision cycle with checked tutor actions; returns the step's record (in ``episode``)."""
        self.decide(tutor, episode)
        self.advance(self.actions)
        record = self.finish()
        assert record is not None
        return record

    def finish(self) -> Step | None:
        """End the decision period begun by :meth:`decide`; returns its record, completed with what the
        simulation gave over the period (``None`` if no decision began it)."""
        self.end_period()
        self.steps += 1
        record, self._open = self._open, None
        if record is None:
            return None
        return replace(record, reward=float(self.reward), terminated=self.terminated, truncated=self.truncated)

    def decide(self, tutor: Mapping[str, Hashable | None], episode: int = 0) -> Step:
        """The learners' decision on the current observations (the simulation does not move yet)."""
        asked = self.ask(tutor)
        asked.wait()
        return self.decided(asked, episode)

    def ask(self, tutor: Mapping[str, Hashable | None], answered: int | None = None,
            learned: Mapping[str, float] | None = None) -> Asked:
        """Start the learners' decision (:mod:`app.worlds.learners`); :meth:`decided` ends it. ``answered``
        and ``learned``: a live tutor's command answered an earlier frame, of that step and those
        observations: the learners decide and learn on them (the world goes on from where it is)."""
        if self.done:
            raise WorldDone(f"world {self.id} is done: reset it to go on")
        self._answered = answered if learned is not None else None
        judge = None
        if len(self.controls) > 1 and self.shown:
            shown = self.shown_matrix()  # a device team judges outside the lock: against these, as they are now
            judge = functools.partial(self.judge, shown=shown)
        return self.team.ask(self.observations if learned is None else learned, tutor, self.actions, judge)

    #: The most joint commands kept (a human's imprecise sticks give a new one at every step).
    MAX_SHOWN = 10_000

    def judge(self, proposals: Mapping[str, Hashable | None], shown: np.ndarray | None = None) -> bool:
        """Whether the learners' joint proposal is a command the tutor gave (each learner's action within its
        control's tolerance): the world's judgement of the joint command, the one thing each learner is
        told of the others (:meth:`alex.Alex.step`'s ``follow``). ``shown``: the commands given
        (:meth:`shown_matrix`, by default as they are now)."""
        values = [proposals.get(n) for n in self.learner_names]
        if any(not _is_number(v) for v in values):
            return False
        shown = self.shown_matrix() if shown is None else shown
        tolerance = np.array([getattr(c, "tolerance", 0.0) for c in self.controls.values()])
        return bool((np.abs(shown - np.array(values, dtype=float)) <= tolerance + 1e-9).all(axis=1).any())

    def shown_matrix(self) -> np.ndarray:
        """The joint commands the tutor gave, one row each (rebuilt only when one was added)."""
        if len(self._shown_array) != len(self.shown):
            self._shown_array = np.array(sorted(self.shown), dtype=float).reshape(-1, len(self.controls))
        return self._shown_array

    def _show(self, applied: Mapping[str, Hashable | None]) -> None:
        """A joint command the tutor gave (every learner's action given), kept for :meth:`judge`."""
        values = [applied.get(n) for n in self.learner_names]
        if len(self.controls) > 1 and all(_is_number(v) for v in values) and len(self.shown) < self.MAX_SHOWN:
            self.shown.add(tuple(round(float(v), 6) for v in values))  # type: ignore[arg-type]

    def decided(self, asked: Asked, episode: int = 0) -> Step:
        """The decision ``asked`` is over: its actions are the world's, and its record (in ``episode``, as
        its owner counts them) is returned; :meth:`finish` completes it at the end of the period."""
        applied = asked.applied()
        feedback: dict[str, str] = {}
        created: list[str] = []
        for name, learner in self.learners.items():
            decision = learner.last_decision
            feedback[name] = decision.feedback.name.lower() if decision else "none"
            if decision is not None and decision.created is not None:
                created.append(name)
        place = self.where()
        if created:
            self.creations.append(place)
            del self.creations[: -self.MAX_MARKS]
        if not self.trail or self.trail[-1] != place:
            self.trail.append(place)
        self.actions = applied
        self.reward = 0.0
        answered, self._answered = self._answered, None
        learned = None if answered is None else dict(asked.observations)
        if all(asked.tutor.get(n) is not None for n in self.learner_names):
            self._show(applied)
        self._open = Step(self.steps, self.mode, dict(self.observations) if answered is not None else asked.observations,
                          asked.tutor, applied, feedback, self.tally(), episode, answered=answered, learned=learned,
                          created=tuple(created), followed=asked.followed)
        return self._open

    def state(self) -> dict[str, Any]:
        """The world's state as the API serves it."""
        return {
            "id": self.id, "kind": self.kind, "seed": self.seed, "realtime": self.realtime, "step": self.steps,
            "done": self.done, "mode": self.mode, "observations": dict(self.observations),
            "actions": dict(self.actions), "learners": list(self.learner_names),
            "agents": {n: learner.agent_count for n, learner in self.learners.items()},
            "unsure": self.unsure(), "caption": self.caption(),
            "devices": self.team.status(), **self.extra_state(),
        }

    def unsure(self) -> list[str]:
        """The learners that have no valid or validable agent for the situation now: ALEX does not know
        what to do here (it would guess, or nothing was taught yet) and asks the tutor to show it (the
        paper's collaboration with the tutor). Read from what the learners hold (``propose`` changes
        nothing), so it is the same after a restart."""
        return [n for n, learner in self.learners.items()
                if learner.propose(self.observations, guess=False) is None]

    def meta(self) -> dict[str, Any]:
        """What identifies the world (persisted once, on creation)."""
        return {"id": self.id, "kind": self.kind, "seed": self.seed, "realtime": self.realtime,
                "devices": self.devices is not None}
