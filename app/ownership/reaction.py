"""How late a live tutor answers what the page showed, and so which frame each command is learnt with.

A person at the drive page answers what the page drew a reaction time before. Learnt with the
observations of the decision at which it arrives, a late command teaches the situation *after* the one
it answered: every stretch driven looks like a new situation with a new command, and the learners made
an agent at one decision in three (issue 24 measured it in the simulation: one decision late and paired
with the current frame, 562 agents and 433 boxes; paired with the frame it answered, 134 and 524).

**The frame answered.** The page sends with each input the step of the last state it drew and how long
ago it drew it (``seen``, ``seen_ms``). Each real-time world keeps its recent frames (:class:`Frames`, the
last :data:`FRAMES_S` seconds): per step, when a state of that step was first published and its
observations, which are those its decision is taken on. A command the page sends answers the frame that
was on its screen a reaction time ``R`` before: the latest published at or before ``P(seen) + seen_ms -
R``, ``P(seen)`` being when the frame the page showed was published (the page's and the network's latency
cancel out: the page says how long the frame had been on its screen).

**The reaction time**, each tutor's own, is estimated from their commands while they teach
(:class:`ReactionEstimate`): the ``R`` at which their commands are the most consistent function of the
frames they are paired with. Of each tutored decision, was the nearest situation of another visit (not
within :data:`VISIT_S` seconds of it: the same stretch driven) given the same command? (Leave-one-out
1-NN agreement; distances on standardised signals, only between situations with the same signals present.)
TAMER (Knox and Stone 2009) credits a person's signal to the steps before it by a fixed distribution of
human delays; here the delay is learnt, per tutor. Tried in the simulation on the collector and the
human-like tutor late by 0, 1 and 2 decisions, seeds 0-2: the best agreement was at the tutor's delay
every time, by far (one decision late, the collector: 0.88 against 0.62 and 0.60 at zero and two).
Until :data:`MIN_SAMPLES` tutored decisions, ``R`` is :data:`DEFAULT_MS`; a person may set their own.
"""

from __future__ import annotations

import bisect
import concurrent.futures
import math
from collections import deque
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: The reaction times tried, and the one used before a tutor's own is known (a person's simple reaction
#: time to what a screen shows is about a quarter of a second).
CANDIDATES_MS = tuple(range(0, 1001, 50))
DEFAULT_MS = 250.0
#: Seconds of frames a world keeps (the longest reaction tried, and a page's latency, fit in it).
FRAMES_S = 3.0
#: Tutored decisions an estimate needs, and the most it is made from (the latest).
MIN_SAMPLES = 40
SAMPLES = 400
#: Two situations closer in time than this are the same visit (driving on), not evidence of a policy.
VISIT_S = 2.0
#: How often an estimate is made again while a tutor teaches.
ESTIMATE_EVERY_S = 5.0


@dataclass(frozen=True)
class Frame:
    """One decision as a live page showed it: its step, when it was published (the world's clock), and the
    learners' observations."""

    step: int
    at: float
    observations: Mapping[str, float]


class Frames:
    """A real-time world's recent frames (the last :data:`FRAMES_S` seconds), oldest first."""

    def __init__(self, keep_s: float = FRAMES_S) -> None:
        self.keep_s = keep_s
        self._frames: deque[Frame] = deque()

    def add(self, step: int, at: float, observations: Mapping[str, float]) -> None:
        self._frames.append(Frame(step, at, dict(observations)))
        while self._frames and at - self._frames[0].at > self.keep_s:
            self._frames.popleft()

    def clear(self) -> None:
        """A reset or a pause: what the page showed before is not this episode's."""
        self._frames.clear()

    @property
    def last_step(self) -> int | None:
        """The step of the latest frame kept (``None``: none)."""
        return self._frames[-1].step if self._frames else None

    def __len__(self) -> int:
        return len(self._frames)

    def _published(self, step: int) -> float | None:
        for f in reversed(self._frames):
            if f.step == step:
                return f.at
            if f.step < step:
                return None
        return None

    def answered(self, seen: int | None, seen_ms: float | None, reaction_ms: float) -> Frame | None:
        """The frame a command answered (see the module docstring); ``None`` when it cannot be told (the
        page said nothing of what it drew, or drew a frame the world no longer keeps)."""
        got = self.answering(seen, seen_ms, (reaction_ms,))
        return got[0] if got else None

    def answering(self, seen: int | None, seen_ms: float | None,
                  reactions_ms: Sequence[float]) -> list[Frame] | None:
        """The frame answered for each reaction time of ``reactions_ms`` (``None``: unknown, as above)."""
        if seen is None or seen_ms is None or not self._frames:
            return None
        shown = self._published(seen)
        if shown is None:
            return None
        times = [f.at for f in self._frames]
        out = []
        for r in reactions_ms:
            i = bisect.bisect_right(times, shown + (seen_ms - r) / 1000.0) - 1
            out.append(self._frames[max(i, 0)])
        return out


class ReactionEstimate:
    """One tutor's reaction time, estimated from their tutored decisions (see the module docstring).

    ``signals``: the learners' signals, in an order; ``tolerances``: per learner, within how much two of its
    actions are one (its control's tolerance)."""

    def __init__(self, signals: Sequence[str], tolerances: Mapping[str, float]) -> None:
        self.signals = tuple(signals)
        self.tolerances = dict(tolerances)
        #: Per tutored decision: when it was made, the command, and per candidate reaction the frame's
        #: observations as a row over :attr:`signals` (NaN: absent).
        self._times: deque[float] = deque(maxlen=SAMPLES)
        self._commands: deque[np.ndarray] = deque(maxlen=SAMPLES)
        self._rows: deque[np.ndarray] = deque(maxlen=SAMPLES)
        #: The estimate (ms) once there is one, and the work under way.
        self.value: float | None = None
        self._due = -math.inf
        self._job: concurrent.futures.Future[float | None] | None = None

    def __len__(self) -> int:
        return len(self._times)

    def add(self, at: float, command: Mapping[str, Hashable | None], frames: Sequence[Frame]) -> None:
        """A tutored decision at ``at``: the ``command`` given, and the frame each of :data:`CANDIDATES_MS`
        pairs it with."""
        try:
            values = [float(command[n]) for n in self.tolerances]  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError):
            return  # a command of another shape (not every control given): not evidence
        self._times.append(at)
        self._commands.append(np.array(values))
        self._rows.append(np.array([[f.observations.get(s, math.nan) for s in self.signals] for f in frames]))

    def update(self, now: float, wait: bool = False) -> float | None:
        """The estimate now (``None``: too few decisions yet), made again every :data:`ESTIMATE_EVERY_S` in a
        worker thread (the world's tick never waits for it; ``wait``: it does, as a test may)."""
        if self._job is not None and (wait or self._job.done()):
            result = self._job.result()
            self._job = None
            if result is not None:
                self.value = result
        if self._job is None and len(self) >= MIN_SAMPLES and now >= self._due:
            self._due = now + ESTIMATE_EVERY_S
            args = (np.array(self._times), np.array(self._commands), np.stack(self._rows),
                    np.array(list(self.tolerances.values())), DEFAULT_MS if self.value is None else self.value)
            self._job = _WORKER.submit(best_reaction, *args)
            if wait:
                return self.update(now, wait=True)
        return self.value


def agreement(times: np.ndarray, commands: np.ndarray, rows: np.ndarray, tolerances: np.ndarray) -> float:
    """Leave-one-out 1-NN agreement of ``commands`` as a function of ``rows`` (situations, NaN absent), the
    neighbours from other visits only (see the module docstring); NaN when no decision has one."""
    present = ~np.isnan(rows)
    spread = np.nanstd(rows, axis=0)
    spread = np.where(np.isfinite(spread) & (spread > 0), spread, 1.0)
    z = np.where(present, rows / spread, 0.0)
    gaps = z[:, None, :] - z[None, :, :]
    d = np.einsum("ijk,ijk->ij", gaps, gaps)
    d[~(present[:, None, :] == present[None, :, :]).all(axis=2)] = np.inf
    d[np.abs(times[:, None] - times[None, :]) <= VISIT_S] = np.inf
    nearest = d.argmin(axis=1)
    found = np.isfinite(d[np.arange(len(d)), nearest])
    if not found.any():
        return math.nan
    same = (np.abs(commands[nearest] - commands) <= tolerances).all(axis=1)
    return float(same[found].mean())


#: How much better (leave-one-out agreement) a reaction time must make the pairing than the one used
#: before (:data:`DEFAULT_MS` at first) for the estimate to move to it: a few stray agreements are no reason
#: to pair every command with another frame.
MARGIN = 0.005


def best_reaction(times: np.ndarray, commands: np.ndarray, rows: np.ndarray, tolerances: np.ndarray,
                  before: float = DEFAULT_MS) -> float | None:
    """The reaction time (ms, one of :data:`CANDIDATES_MS`) whose pairing makes the commands most consistent;
    ``before`` (the one used so far) unless the best does better by :data:`MARGIN`. Candidates that pair
    every decision with the same frame score alike: of the best ones, the middle."""
    scores: dict[bytes, float] = {}
    per: list[float] = []
    for k in range(rows.shape[1]):
        column = rows[:, k, :]
        key = np.nan_to_num(column, nan=np.inf).tobytes()
        if key not in scores:
            scores[key] = agreement(times, commands, column, tolerances)
        per.append(scores[key])
    best = np.nanmax(per) if not all(math.isnan(s) for s in per) else math.nan
    if math.isnan(best):
        return None
    tied = [CANDIDATES_MS[k] for k, s in enumerate(per) if s >= best - 1e-12]
    now = min(range(len(CANDIDATES_MS)), key=lambda k: abs(CANDIDATES_MS[k] - before))
    if not math.isnan(per[now]) and best - per[now] < MARGIN:
        return float(before)  # as good as the one in use, within the margin: kept
    return float(tied[len(tied) // 2])


#: One thread for every world's estimates: they are rare (every few seconds, one per tutor teaching) and
#: must not hold up a world's tick.
_WORKER = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="alex-reaction")
