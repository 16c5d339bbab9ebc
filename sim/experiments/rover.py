"""The paper's box-collecting experiment (Algorithm 4), headless: demonstration, supervision, autonomy.

Two independent ALEX, ``left`` and ``right``, each receive every camera observation and their own
wheel's tutor command; they never talk to each other. The world is never reset between phases: the
rover goes on from where it is, as in a continuous session with a person.

1. **Demonstration** (5 minutes, 1,200 decisions): the tutor drives; both learners learn every step.
2. **Supervised autonomy** (``supervise`` minutes): the learners drive, and the tutor acts only on the
   steps where its command differs from the joint command the learners propose (a correction, which
   both learners take in as a demonstration step).
3. **Autonomy**: ``windows`` windows of 5 minutes; the tutor never acts; boxes are counted per window.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from alex import Alex, Interval

from ..arena import WHEELS, Arena
from ..tutors import CollectorTutor, HumanTutor

STEPS_PER_MINUTE = round(60 / Arena.STEP_S)
WINDOW_MINUTES = 5
#: The effector, and one learning choice: otherwise the learning parameters are the library's defaults,
#: the same ones that pass the Mountain Car.
#: Wheel commands within ``ACTION_TOLERANCE`` percent are the same action (a person's stick is never
#: twice at the same place: the human-like tutor's imprecision is +-10).
ACTION_TOLERANCE = 20.0
#: Four learning choices for the wheels, measured against the library's defaults. With the guess
#: recalling the nearest demonstrated situation (seeds 0-39, three windows each, beside the tutor's own
#: windows): the collector needs none of them (0.995 with the defaults, no seed below 0.8; 0.996 with
#: them), the human-like tutor still does (0.81 with the defaults, 10 seeds below 0.8; ``doubt=5`` alone
#: 0.93; the four 0.995, 3 seeds below 0.8). Measured when each was chosen:
#:
#: - ``condense=False``: the two wheels learn independently, and condensing (an agent only where a
#:   wheel's own guess was wrong) gave each wheel other decision boundaries, so their guesses paired into
#:   commands the tutor never gave (half speed ahead on 12% of autonomous steps, seed 0; 0.5% without
#:   condensing; boxes per window after the collector's demonstration 17.5 against 18.4, seeds 0-4);
#: - ``initial_width=0.02`` and ``action_model="mean"``: the human-like tutor's sticks are off by up to
#:   10 and late; with point-sized new agents and local linear models fitted on such commands ALEX
#:   collected 9.3 boxes per window after its demonstration (seeds 0-2) against 16.7 with these.
#: - ``doubt=5``: a command that the five nearest situations of earlier visits contradict, against an
#:   agent that knows the place, is taken for a slip (:mod:`alex.doubt`): with the human-like tutor
#:   ALEX's windows went from 0.72 and 0.81 of the tutor's own (seeds 0-19, 20-39) to 0.93 and 0.93,
#:   with the collector from 0.975 and 0.983 to 0.986 and 0.985.
LEARNER_PARAMS: Mapping[str, Any] = {"action_space": Interval(-100.0, 100.0), "action_tolerance": ACTION_TOLERANCE,
                                     "condense": False, "initial_width": 0.02, "action_model": "mean", "doubt": 5}
TUTORS = ("collector", "human")


@dataclass
class Trace:
    """What happened at each step of a phase (ground truth, for the figures)."""

    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    created: list[tuple[float, float, str]] = field(default_factory=list)  # where, and which wheel's learner
    #: Per learner: each agent created in the phase, its ranges at birth (for Figure 10).
    born: dict[str, dict[int, dict[str, Any]]] = field(default_factory=lambda: {w: {} for w in WHEELS})


@dataclass
class Result:
    """What ``python -m sim rover`` prints."""

    tutor_boxes: int
    corrections: int
    alex_boxes: list[int]
    agents: dict[str, int]
    created: dict[str, int]
    destroyed: dict[str, int]
    mistakes: int  # steps of the human-like tutor's mistakes during the demonstration (0 for the collector)
    #: Per learner: agents born on a step where its wheel's command was a mistake (not the one the person
    #: meant: a wrong arc can leave one wheel's command right), created / destroyed / surviving.
    mistake_agents: dict[str, dict[str, int]]
    unshown_pairs: float  # fraction of autonomous steps whose joint command the tutor never gave (within the tolerance)
    seed: int
    tutor: str
    supervise_minutes: float
    #: With ``reference``: the tutor's own boxes in the same windows had it gone on driving.
    tutor_windows: list[int] | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def make_learners(seed: int) -> dict[str, Alex]:
    """One ALEX per wheel, seeded apart."""
    return {w: Alex(seed=seed * 2 + i, **LEARNER_PARAMS) for i, w in enumerate(WHEELS)}


def make_tutor(kind: str, seed: int, delay: int = 0) -> CollectorTutor | HumanTutor:
    """A scripted tutor; ``delay``: it decides on the frame of that many decisions ago."""
    if kind == "collector":
        return CollectorTutor(delay=delay)
    if kind == "human":
        return HumanTutor(seed=seed, delay=delay)
    raise ValueError(f"tutor must be one of {TUTORS}, not {kind!r}")


def agree(proposal: list[float | None], command: tuple[float, float]) -> bool:
    """Whether the learners' joint proposal is the tutor's command (each wheel within the tolerance)."""
    return all(p is not None and abs(p - c) <= ACTION_TOLERANCE for p, c in zip(proposal, command))


class Session:
    """An arena, its two learners and a tutor, stepped through the phases of the experiment."""

    def __init__(self, seed: int = 0, tutor: str = "collector", learners: Mapping[str, Any] | None = None,
                 delay: int = 0, lag: int = 0, joint: bool = True) -> None:
        """``learners`` (default: :func:`make_learners`, two ALEX) maps each wheel to a learner with
        :class:`alex.Alex`'s ``step(observations, tutor_action)`` and ``propose(observations)``, so that
        other imitators can go through exactly the same phases (``bench/imitation.py``).

        ``delay``: the tutor decides on the frame of that many decisions ago (a person late by a fixed
        time: a reaction and a display's latency); ``lag``: the learners take each command the tutor
        gives in with the frame of that many decisions ago, the one it answered if ``lag`` is the
        tutor's delay. Measured (collector, seeds 0-9, 5 supervised minutes, 3 windows): with a delay
        of one decision, paired with the current frame 562 agents and 433 boxes, paired with the frame
        it answered 134 agents and 524 boxes (the late tutor itself: 323); with a delay of two, 918 and
        271 against 150 and 507 (the tutor: 365). The learners always decide on the current frame."""
        for name, v in (("delay", delay), ("lag", lag)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative int of decisions, not {v!r}")
        if learners is not None and set(learners) != set(WHEELS):
            raise ValueError(f"learners must map exactly the wheels {WHEELS}, not {sorted(learners)}")
        self.seed = seed
        self.arena = Arena()
        self.obs, _ = self.arena.reset(seed=seed)
        self.learners = make_learners(seed) if learners is None else dict(learners)
        self.tutor_kind = tutor
        self.delay, self.lag = delay, lag
        #: The world judges the learners' joint command (:meth:`follows`).
        self.joint = joint
        self.tutor = make_tutor(tutor, seed, delay)
        #: The last ``lag + 1`` frames, the current one last (what a late command is paired with).
        self.frames: list[dict[str, float]] = [self.obs]
        self.shown: set[tuple[float, float]] = set()
        self._shown_array = np.zeros((0, 2))
        self.mistake_born: dict[str, set[int]] = {w: set() for w in WHEELS}

    def demonstrate(self, steps: int, trace: Trace | None = None) -> int:
        """The tutor drives ``steps`` steps; returns the boxes collected."""
        start = self.arena.boxes
        for _ in range(steps):
            self._step(self.tutor(self.obs), trace)
        return self.arena.boxes - start

    def supervise(self, steps: int, trace: Trace | None = None) -> int:
        """The learners drive, the tutor correcting where it disagrees; returns the corrections."""
        corrections = 0
        for _ in range(steps):
            command = self.tutor(self.obs)
            proposal = self.propose()
            if not agree(proposal, command):
                corrections += 1
                self._step(command, trace)
            else:
                self._step(None, trace)
        return corrections

    def propose(self) -> list[float | None]:
        """What each wheel's learner would do now, learning nothing (in the order of ``WHEELS``)."""
        return [self.learners[w].propose(self.obs) for w in WHEELS]

    def final_learners(self) -> Mapping[str, Any]:
        """The learners as they are at the end of the run (what the result counts)."""
        return self.learners

    def autonomy(self, steps: int, trace: Trace | None = None) -> tuple[int, int]:
        """The learners drive alone; returns the boxes and the steps whose joint command was never shown."""
        start, unshown = self.arena.boxes, 0
        for _ in range(steps):
            applied = self._step(None, trace)
            unshown += not self.was_shown(applied)
        return self.arena.boxes - start, unshown

    def follows(self) -> bool:
        """Whether the learners must follow the nearest demonstrated situation (``step(..., follow=True)``):
        what they would do together where they know is no command the tutor gave, or one of them knows
        nothing of the situation (it would guess). Each is told only that (the world's judgement of the joint
        command), never what the other would do. Without it (``joint=False``), seeds 0-39: the human-like
        tutor's windows 0.93 of the tutor's own, 7 seeds below 0.8, up to 31% of autonomous steps a pair
        of commands never given; with it 0.998, 3 seeds below 0.8, and none."""
        if not self.joint or not self.judged():
            return False  # other imitators, and a session told not to judge the joint command
        known = self.known()
        return any(p is None for p in known) or not self.was_shown((known[0], known[1]))

    def judged(self) -> bool:
        """Whether the learners are ALEX, with a memory of demonstrated situations to follow."""
        return all(hasattr(learner, "last_decision") for learner in self.learners.values())

    def known(self) -> list[float | None]:
        """What each wheel's learner knows to do now (``None`` where it would guess), learning nothing."""
        return [self.learners[w].propose(self.obs, guess=False) for w in WHEELS]

    def was_shown(self, pair: tuple[float, float]) -> bool:
        """Whether the tutor ever gave this joint command (each wheel within the tolerance)."""
        if pair in self.shown:
            return True
        if len(self._shown_array) != len(self.shown):
            self._shown_array = np.array(sorted(self.shown)).reshape(-1, 2)
        return bool((np.abs(self._shown_array - pair) <= ACTION_TOLERANCE).all(axis=1).any())

    def _step(self, command: tuple[float, float] | None, trace: Trace | None) -> tuple[float, float]:
        mistaken = command is not None and getattr(self.tutor, "mistaken", False)
        # A command is taken in with the frame it answered; the learners decide on the current one.
        seen = self.obs if command is None else self.frames[max(0, len(self.frames) - 1 - self.lag)]
        follow = command is None and self.follows()
        applied = []
        for w, i in zip(WHEELS, range(2)):
            learner = self.learners[w]
            a = learner.step(seen, follow=True) if follow else learner.step(seen, None if command is None else command[i])
            applied.append(0.0 if a is None else float(a))
            decision = getattr(learner, "last_decision", None)  # only ALEX tells where its action came from
            created = decision.created if decision else None
            if created is not None:
                if mistaken and self.wheel_mistaken(command, i):
                    self.mistake_born[w].add(created)
                if trace is not None:
                    p = self.arena.pose
                    trace.created.append((p.x, p.y, w))
                    agent = next(a for a in reversed(learner.agents) if a.id == created)
                    trace.born[w][created] = dict(agent.ranges)
        return self._move((applied[0], applied[1]), command, trace)

    def wheel_mistaken(self, command: tuple[float, float], i: int) -> bool:
        """Whether wheel ``i``'s part of the tutor's mistaken ``command`` is a mistake: not the command
        the person meant (a wrong arc can leave one wheel's command right)."""
        return abs(command[i] - self.tutor.intended[i]) > ACTION_TOLERANCE

    def _move(self, pair: tuple[float, float], command: tuple[float, float] | None,
              trace: Trace | None) -> tuple[float, float]:
        """The arena driven one step with the wheels' ``pair`` (the tutor's ``command``, if it gave one)."""
        if command is not None:
            self.shown.add(pair)
        self.obs, *_ = self.arena.step(pair)
        self.frames.append(self.obs)
        del self.frames[: -self.lag - 1]
        if trace is not None:
            p = self.arena.pose
            trace.x.append(p.x)
            trace.y.append(p.y)
        return pair


def tutor_reference(seed: int, tutor: str, supervise: float, windows: int, delay: int = 0) -> list[int]:
    """Boxes the tutor itself collects in the autonomous windows if it goes on driving (same seed).

    The fair yardstick for ALEX's windows: the tutor's own count varies from window to window with
    where the boxes reappear, so one 5-minute demonstration is a noisy reference.
    """
    arena = Arena()
    obs, _ = arena.reset(seed=seed)
    driver = make_tutor(tutor, seed, delay)
    minute = STEPS_PER_MINUTE
    for _ in range(WINDOW_MINUTES * minute + round(supervise * minute)):
        obs, *_ = arena.step(driver(obs))
    out = []
    for _ in range(windows):
        start = arena.boxes
        for _ in range(WINDOW_MINUTES * minute):
            obs, *_ = arena.step(driver(obs))
        out.append(arena.boxes - start)
    return out


def run(seed: int = 0, tutor: str = "collector", supervise: float = 5.0, windows: int = 3,
        progress: Callable[[int, int], None] | None = None, traces: dict[str, Trace] | None = None,
        snapshots: dict[str, Any] | None = None, reference: bool = False,
        session: Session | None = None) -> Result:
    """The whole experiment; ``progress(done, total)`` is called once per simulated minute.

    ``traces`` (if given) is filled with a :class:`Trace` per phase; ``snapshots`` with the learners'
    agents at the end of the demonstration (for Figure 10). ``reference`` adds
    :func:`tutor_reference` (the tutor's own windows) to the result. ``session`` (default a fresh
    :class:`Session` of ``seed`` and ``tutor``) runs the phases, e.g. one whose wheels are devices on a
    broker (:mod:`sim.experiments.rover_devices`).
    """
    if supervise < 0:
        raise ValueError(f"supervise must be >= 0 minutes, not {supervise}")
    if windows < 0:
        raise ValueError(f"windows must be >= 0, not {windows}")
    session = Session(seed, tutor) if session is None else session
    minute = STEPS_PER_MINUTE
    demo_steps, sup_steps = WINDOW_MINUTES * minute, round(supervise * minute)
    total = demo_steps + sup_steps + windows * WINDOW_MINUTES * minute
    done = 0

    def tick(n: int) -> None:
        nonlocal done
        done += n
        if progress:
            progress(done, total)

    trace = Trace() if traces is not None else None
    tutor_boxes = 0
    for _ in range(WINDOW_MINUTES):
        tutor_boxes += session.demonstrate(minute, trace)
        tick(minute)
    if traces is not None:
        traces["demonstration"] = trace  # type: ignore[assignment]
    mistakes = getattr(session.tutor, "mistakes", 0)
    if snapshots is not None:
        for w, learner in session.learners.items():
            snapshots[w] = {a.id: a for a in learner.agents}
    corrections = 0
    left = sup_steps
    while left:
        n = min(minute, left)
        corrections += session.supervise(n)
        left -= n
        tick(n)
    alex_boxes, unshown = [], 0
    for _ in range(windows):
        boxes = 0
        for _ in range(WINDOW_MINUTES):
            b, u = session.autonomy(minute)
            boxes, unshown = boxes + b, unshown + u
            tick(minute)
        alex_boxes.append(boxes)
    learners = session.final_learners()
    alive = {w: {a.id for a in learners[w].agents} for w in WHEELS}
    born = session.mistake_born
    return Result(
        tutor_boxes=tutor_boxes,
        corrections=corrections,
        alex_boxes=alex_boxes,
        agents={w: len(learners[w].agents) for w in WHEELS},
        created={w: learners[w].created_count for w in WHEELS},
        destroyed={w: learners[w].destroyed_count for w in WHEELS},
        mistakes=mistakes,
        mistake_agents={w: {"created": len(born[w]), "destroyed": len(born[w] - alive[w]),
                            "surviving": len(born[w] & alive[w])} for w in WHEELS},
        unshown_pairs=unshown / max(1, windows * WINDOW_MINUTES * minute),
        seed=seed, tutor=tutor, supervise_minutes=supervise,
        tutor_windows=tutor_reference(seed, tutor, supervise, windows, session.delay) if reference else None,
    )


def progress_bar(stream=sys.stderr) -> Callable[[int, int], None] | None:
    """A one-line progress bar on a terminal (``None`` when ``stream`` is not one)."""
    if not stream.isatty():
        return None

    def show(done: int, total: int) -> None:
        width = 40
        filled = round(width * done / total)
        stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done * Arena.STEP_S / 60:5.1f} / "
                     f"{total * Arena.STEP_S / 60:.1f} simulated minutes")
        if done >= total:
            stream.write("\n")
        stream.flush()

    return show
