"""A bounded memory of what the tutor showed: the guard that keeps agents from growing over it.

Boxes that grow freely over situations where the tutor did something else are what made box learners
worse than a nearest neighbour (Wettschereck & Dietterich's comparison of NGE with k-NN, 1995: forbidding
a box to cover another class's examples was the largest single gain). A Context agent therefore never
grows, and is never created wide, over a situation the tutor labelled with another action: before a
range moves, the learner asks this memory whether the new box would contain such a point
(:meth:`Demonstrations.contradicts`).

The memory keeps at most ``capacity`` labelled situations (the learner's ``memory`` parameter, 4,096 by
default): every one while it has room, then a uniform sample of all seen so far (reservoir sampling,
Vitter's algorithm R, each draw seeded by the count of situations seen: learners shown the same situations
keep the same sample). Per point it holds the observation
vector (``-inf`` for an absent signal: presence is checked by the same comparison as a range, see
:mod:`alex.context_agents`), the tutor's action (its index in the actions table, and its value when
numeric: numbers are compared by value, the index is then -1), the step it was shown at and whether it
was doubted as a slip (:mod:`alex.doubt`). Its size is ``capacity x (signals + 4)``
numbers per learner, nothing per agent.

**The guess recalls it.** With the tutor idle and no agent valid or validable, the learner does what the
tutor did in the nearest demonstrated situation (:meth:`anchor`). Distances divide each gap by the
signal's spread over the labelled situations (its standard deviation, :mod:`alex.percepts`) and by the
square root of the memory's own **relevance** of the signal, learnt from the recall's mistakes
(:meth:`reinforce`, the relevance gradient of generalised learning vector quantisation, GRLVQ, Hammer &
Villmann 2002, with the kept points as prototypes). Measured on ``bench/imitation.py`` (20 test starts x 2
draws): the nearest agent's vote over the agents' relevance gave LunarLander-v3 -347, -124 and -174 after
1, 3 and 10 demonstrations where a 1-NN of the same labels gave -158, -115 and 148; recalling the nearest
point with the agents' relevance -223, -183, -52 (the agents' relevance, learnt from boxes, misleads point
distances); over the spreads alone -158, -115 and 138 (the 1-NN's), but CartPole-v1 fell from 405 to 160
after one demonstration (the cart's position drowns the pole's angle); with the memory's own relevance
-137, -84, 67 and CartPole 381, 455, 500 (these with ``stall_repeats=0`` and 8,192 points; with the
defaults, -137, -117, 28 and CartPole 350, 441, 500).

>>> m = Demonstrations(capacity=2)
>>> m.add_signals(1)
>>> m.add(np.array([0.5]), 0, 0.0, np.random.default_rng(0))
>>> bool(m.contradicts(np.array([0.0]), np.array([1.0]), lambda rows: m.action[rows] != 1))
True
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from .percepts import normalised

#: Every label of LunarLander-v3's 10 demonstrations (2,378) fits; 2,048 kept a sample and cost the recall
#: there (84 against 138 with all of them); 8,192 changed no row of ``bench/imitation.py`` and doubled the
#: cost of a learning step's scans.
CAPACITY = 4096
#: Points shown fewer than this many steps ago do not judge the recall (:meth:`reinforce`): along a
#: demonstration the last steps' points are always the nearest and always right, which teaches nothing
#: about a new visit, where the recall is used.
RECENT = 8
#: The memory's relevance moves by ``relevance_rate`` times this, per mistake of the recall: its gradient
#: step is bounded (each signal's share of the two distances), the agents' is a fixed share of the
#: weights (:meth:`alex.percepts.Percepts.reinforce`). 4 (0.2 per step) was measured best of 0.01-0.5 on
#: CartPole-v1 and LunarLander-v3 (``bench/imitation.py``).
RATE_FACTOR = 4.0


class Demonstrations:
    """Labelled situations, at most ``capacity`` of them (see the module docstring)."""

    def __init__(self, capacity: int = CAPACITY, s: int = 0) -> None:
        self.capacity = int(capacity)
        self.x = np.full((min(self.capacity, 64), s), -np.inf)
        self.action = np.zeros(self.x.shape[0], dtype=np.intp)
        self.value = np.full(self.x.shape[0], np.nan)
        #: The learner's step at which each point was shown (so that :meth:`nearest` can leave out the visit under way).
        self.when = np.zeros(self.x.shape[0], dtype=np.int64)
        #: Whether each point was a doubted step (:mod:`alex.doubt`), for whoever inspects the memory.
        self.doubted = np.zeros(self.x.shape[0], dtype=bool)
        #: Each signal's relevance in the recall's distances (:meth:`reinforce`); mean 1.
        self.weight = np.ones(s)
        #: Each point's set of present signals, as a small id (:meth:`_pattern`): the scans compare one
        #: number per point instead of a row of presences.
        self.pattern = np.zeros(self.x.shape[0], dtype=np.int64)
        self._patterns: dict[bytes, int] = {}
        self._work: np.ndarray | None = None
        self.n = 0
        #: Labelled situations offered over the learner's life (the reservoir's denominator).
        self.seen = 0
        #: :meth:`to_dict`'s last answer, until the memory changes: a learner acting on its own changes no
        #: point, and a server saving its snapshot every few seconds would otherwise convert every point
        #: again (with 200 taught worlds, that was a third of the server's time).
        self._saved: dict[str, Any] | None = None

    @property
    def s(self) -> int:
        return self.x.shape[1]

    def add_signals(self, count: int) -> None:
        """New columns: every point kept had those signals absent."""
        if count:
            self._saved = None
            self.x = np.concatenate((self.x, np.full((self.x.shape[0], count), -np.inf)), axis=1)
            self.weight = normalised(np.concatenate((self.weight, np.ones(count))))
            self._repattern()

    def add(self, x: np.ndarray, action: int, value: float, rng: np.random.Generator, when: int = 0,
            doubted: bool = False) -> None:
        """Keep a labelled situation (``action``: its index in the actions table, -1 for a number;
        ``value``: the numeric action, NaN otherwise; ``when``: the learner's step; ``doubted``: taken
        for a slip of the tutor)."""
        if self.capacity == 0:
            return
        self._saved = None
        self.seen += 1
        if self.n < self.capacity:
            if self.n == self.x.shape[0]:
                grow = min(self.capacity, max(64, 2 * self.n))
                self.x = np.concatenate((self.x, np.full((grow - self.n, self.s), -np.inf)))
                self.action = np.concatenate((self.action, np.zeros(grow - self.n, dtype=np.intp)))
                self.value = np.concatenate((self.value, np.full(grow - self.n, np.nan)))
                self.when = np.concatenate((self.when, np.zeros(grow - self.n, dtype=np.int64)))
                self.doubted = np.concatenate((self.doubted, np.zeros(grow - self.n, dtype=bool)))
                self.pattern = np.concatenate((self.pattern, np.zeros(grow - self.n, dtype=np.int64)))
            r = self.n
            self.n += 1
        else:
            # Drawn from the count of situations offered, not from the learner's own generator: the learners
            # of one machine's effectors, shown the same situations, keep the same sample (their guesses
            # follow the same demonstrated situations, :meth:`anchor`), and each is as uniform as before.
            r = int(np.random.default_rng(self.seen).integers(self.seen))
            if r >= self.capacity:
                return
        self.x[r], self.action[r], self.value[r], self.when[r], self.doubted[r] = x, action, value, when, doubted
        self.pattern[r] = self._pattern(np.isfinite(x))

    def _pattern(self, present: np.ndarray) -> int:
        """The id of a set of present signals (new sets get the next id)."""
        key = present.tobytes()
        pid = self._patterns.get(key)
        if pid is None:
            pid = self._patterns[key] = len(self._patterns)
        return pid

    def _repattern(self) -> None:
        """Every kept point's pattern id again (after new columns, or a snapshot read)."""
        self._patterns = {}
        self.pattern = np.zeros(self.x.shape[0], dtype=np.int64)
        shown = np.isfinite(self.x[: self.n])
        for r in range(self.n):
            self.pattern[r] = self._pattern(shown[r])

    def _same_signals(self, x: np.ndarray) -> np.ndarray:
        """Which kept points have exactly the signals present that ``x`` has."""
        pid = self._patterns.get(np.isfinite(x).tobytes())
        if pid is None:
            return np.zeros(self.n, dtype=bool)
        return self.pattern[: self.n] == pid

    def nearest(self, x: np.ndarray, metric: np.ndarray, k: int, exclude: tuple[int, int]) -> np.ndarray:
        """The rows of the ``k`` kept points nearest to ``x`` with the same signals present, leaving out
        those shown at steps ``exclude[0]`` to ``exclude[1]`` (fewer rows if there are not so many),
        nearest first. Distances divide each gap by ``metric``, as the agents' do."""
        n = self.n
        if n == 0 or k == 0:
            return np.zeros(0, dtype=np.intp)
        when = self.when[:n]
        ok = ((when < exclude[0]) | (when > exclude[1])) & self._same_signals(x)
        rows = np.flatnonzero(ok)
        if rows.size <= k:
            return rows
        d = self._distances(rows, x, metric)
        near = np.argpartition(d, k - 1)[:k]
        return rows[near[np.argsort(d[near], kind="stable")]]

    def metric(self, spread: np.ndarray) -> np.ndarray:
        """Per signal, what the recall divides a gap by: the spread over the square root of the memory's
        relevance (see the module docstring)."""
        return spread / np.sqrt(self.weight)

    def anchor(self, x: np.ndarray, scale: np.ndarray, skip: set[int] | frozenset[int] = frozenset(),
               around: float = 0.0, metric: np.ndarray | None = None, doubted: bool = True) -> int:
        """The row of the kept point nearest to ``x`` among those with the same signals present, neither in
        ``skip`` nor within ``around`` (a fraction of each domain ``scale``, every signal) of one in it
        (-1: none): the demonstrated situation a guess follows (:func:`alex.proposal.follow`).

        Distances divide each gap by ``metric`` (the learner's recall, :meth:`metric`), or without it by
        ``scale`` (the domains' widths, no learnt relevance): learners of one machine's effectors that saw
        the same demonstrations then find the same point, and skip the same (``Alex.step``'s ``follow``).
        ``doubted=False`` leaves out the points taken for the tutor's slips (:mod:`alex.doubt`); with
        ``follow`` they count, since each learner doubts its own effector's slips and learners that
        skipped different points would follow different situations, into a command nobody gave."""
        n = self.n
        if n == 0:
            return -1
        px = self.x[:n]
        present = np.isfinite(x)
        same = self._same_signals(x)
        ok = same.copy()
        if not doubted:
            ok &= ~self.doubted[:n]
        held = [r for r in skip if r < n]
        if held:
            ok[held] = False
            cols = np.flatnonzero(present)
            for r in held:  # a stretch of demonstration that led back is set aside, not one point of it
                if same[r]:
                    ok &= ~(np.abs(px[:, cols] - px[r, cols]) <= around * scale[cols]).all(axis=1)
        by = scale if metric is None else metric
        rows = np.flatnonzero(ok)
        if rows.size <= 1:
            if rows.size:
                return int(rows[0])
            return self._partial(x, by, held, around, scale, None if doubted else ~self.doubted[:n])
        return int(rows[int(np.argmin(self._distances(rows, x, by)))])

    def _distances(self, rows: np.ndarray, x: np.ndarray, by: np.ndarray) -> np.ndarray:
        """Squared distances from ``x`` to the kept points ``rows`` (which have ``x``'s signals present), each
        gap over ``by``, summed over those signals."""
        present = np.isfinite(x)
        # Into a kept buffer: a fresh temporary of this size costs more in page faults than the arithmetic.
        if present.all():
            buf = self._buffer((rows.size, x.size))
            if rows.size == self.n:
                np.subtract(self.x[: self.n], x, out=buf)
            else:
                np.take(self.x, rows, axis=0, out=buf)
                buf -= x
        else:
            cols = np.flatnonzero(present)
            px = self.x[np.ix_(rows, cols)]
            x, by = x[cols], by[cols]
            buf = self._buffer(px.shape)
            np.subtract(px, x, out=buf)
        np.divide(buf, by, out=buf)  # before squaring: gaps near the limits of a double stay finite
        np.square(buf, out=buf)
        return buf @ np.ones(buf.shape[1])

    def _buffer(self, shape: tuple[int, ...]) -> np.ndarray:
        size = shape[0] * shape[1]
        if self._work is None or self._work.size < size:
            self._work = np.empty(max(size, 2 * (self._work.size if self._work is not None else 0)))
        return self._work[:size].reshape(shape)

    def reinforce(self, x: np.ndarray, spread: np.ndarray, hit: Callable[[np.ndarray], np.ndarray], before: int,
                  rate: float) -> bool:
        """Learn the memory's relevance from one labelled situation ``x``, before it is kept: among the points
        with the same signals present, not doubted and shown before step ``before``, the nearest one with
        the tutor's action (``hit(rows)``: which rows have it) and the nearest with another. If the other is
        the nearer (the recall would have been wrong), each signal's relevance moves along the gradient
        that brings the right point nearer and pushes the wrong one away relative to each other (GRLVQ's
        ``(d+ g-^2 - d- g+^2) / (d+ + d-)^2``), ``rate`` times the signals' count; weights then keep a mean
        of 1 and the floor of :mod:`alex.percepts`. Returns whether the relevance changed."""
        n = self.n
        if n < 2 or rate <= 0.0:
            return False
        px = self.x[:n]
        present = np.isfinite(x)
        rows = np.flatnonzero((self.when[:n] < before) & ~self.doubted[:n] & self._same_signals(x))
        if rows.size < 2:
            return False
        right = hit(rows)
        if right.all() or not right.any():
            return False
        cols = np.flatnonzero(present)
        d = self._distances(rows, x, self.metric(spread))
        near_right = int(np.flatnonzero(right)[np.argmin(d[right])])
        near_wrong = int(np.flatnonzero(~right)[np.argmin(d[~right])])
        dp, dm = float(d[near_right]), float(d[near_wrong])
        if dm > dp or dp + dm <= 0.0:
            return False
        g2 = np.square((px[rows[[near_right, near_wrong]]][:, cols] - x[cols]) / spread[cols])
        step = (dp * g2[1] - dm * g2[0]) / (dp + dm) ** 2
        if not np.isfinite(step).all():
            return False
        w = self.weight.copy()
        w[cols] += rate * cols.size * step
        self.weight = normalised(w)
        self._saved = None
        return True

    def _partial(self, x: np.ndarray, by: np.ndarray, held: list[int], around: float, scale: np.ndarray,
                 kept: np.ndarray | None = None) -> int:
        """No point was shown with the situation's signals (two artefacts seen at once where the tutor only
        ever saw one): the nearest among those shown with some of them and none other, the most shared
        first, distances over what they share (-1: none)."""
        n = self.n
        px, present = self.x[:n], np.isfinite(x)
        shown = np.isfinite(px)
        ok = shown.any(axis=1) & ~(shown & ~present).any(axis=1)
        if kept is not None:
            ok &= kept
        if held:
            ok[held] = False
            for r in held:
                cols = np.flatnonzero(shown[r])
                ok &= ~(shown[:, cols].all(axis=1) & (np.abs(px[:, cols] - px[r, cols]) <= around * scale[cols]).all(axis=1))
        rows = np.flatnonzero(ok)
        if rows.size == 0:
            return -1
        shared = shown[rows].sum(axis=1)
        rows = rows[shared == shared.max()]
        gaps = np.where(shown[rows], (px[rows] - np.where(present, x, 0.0)) / by, 0.0)
        return int(rows[int(np.argmin(np.einsum("ij,ij->i", gaps, gaps)))])

    def contradicts(self, lo: np.ndarray, hi: np.ndarray, other: Callable[[np.ndarray], np.ndarray]) -> bool:
        """Whether the box ``[lo, hi]`` (an agent's bounds, presence encoded as in the store) contains a
        kept point for which ``other(rows)`` is true (rows of this memory labelled with another action
        than the agent's)."""
        rows = self.inside(lo, hi)
        return bool(rows.size and np.any(other(rows)))

    def inside(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The rows of the kept points within ``[lo, hi]``, found a signal at a time: most points fall
        out at the first one or two, and the others are only looked at for those left."""
        rows = None
        for c in range(self.s):
            col = self.x[: self.n, c] if rows is None else self.x[rows, c]
            ok = (col >= lo[c]) & (col <= hi[c])
            rows = np.flatnonzero(ok) if rows is None else rows[ok]
            if rows.size == 0:
                return rows
        return np.arange(self.n) if rows is None else rows

    def __deepcopy__(self, memo: dict[int, Any]) -> Demonstrations:
        """A copy with arrays of its own that shares the last :meth:`to_dict` answer (never changed, only
        replaced): a copy taken to be saved (:meth:`alex.Alex.clone_state`) is told unchanged by its ``x``
        list as the original is."""
        new = copy.copy(self)
        memo[id(self)] = new
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(new, name, value.copy())
        new._patterns = dict(self._patterns)
        new._work = None
        return new

    # -- snapshots -------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The points as JSON-ready lists (non-finite numbers as ``None``). Read-only: the same lists are
        given again until the memory changes (so that whoever encodes snapshots can tell an unchanged
        memory by its ``x`` list, as the server's store does)."""
        if self._saved is None:
            self._saved = self._as_dict()
        return dict(self._saved)

    def _as_dict(self) -> dict[str, Any]:
        x = self.x[: self.n]
        return {"capacity": self.capacity, "seen": self.seen,
                "x": [[float(v) if np.isfinite(v) else None for v in row] for row in x.tolist()],
                "action": self.action[: self.n].tolist(),
                "value": [float(v) if np.isfinite(v) else None for v in self.value[: self.n].tolist()],
                "when": self.when[: self.n].tolist(), "doubted": self.doubted[: self.n].tolist(),
                "weight": self.weight.tolist()}

    @classmethod
    def from_dict(cls, d: Any, s: int, actions: int) -> Demonstrations:
        """The inverse of :meth:`to_dict`; ``ValueError`` naming what does not fit."""
        m = cls(int(d["capacity"]), s)
        # Snapshots before the memory's relevance: every signal counts alike.
        try:
            weight = np.array(d.get("weight", [1.0] * s), dtype=float)
        except (TypeError, ValueError):
            weight = np.zeros(0)
        if weight.shape != (s,) or not np.isfinite(weight).all() or (weight <= 0).any():
            raise ValueError(f"memory: weight must be {s} positive numbers, one per signal")
        m.weight = weight
        rows, acts, vals = d["x"], d["action"], d["value"]
        n = len(rows)
        if not (len(acts) == len(vals) == n) or n > m.capacity or int(d["seen"]) < n:
            raise ValueError("memory: x, action and value must be as long as each other, within capacity and seen")
        if n:
            x = np.array([[-np.inf if v is None else v for v in row] for row in rows], dtype=float)
            if x.shape != (n, s) or np.isnan(x).any() or np.isposinf(x).any():
                raise ValueError(f"memory: each point must be {s} numbers (null where absent)")
            a = np.array(acts, dtype=np.intp)
            if a.min() < -1 or a.max() >= actions:
                raise ValueError("memory: an action index is outside the actions table")
            m.x = x
            m.action = a
            m.value = np.array([np.nan if v is None else v for v in vals], dtype=float)
            # Snapshots before the time stamps: every point counts as shown at step 0.
            when = d.get("when", [0] * n)
            if len(when) != n or any(isinstance(t, bool) or not isinstance(t, int) or t < 0 for t in when):
                raise ValueError("memory: when must be one step number (a non-negative int) per point")
            m.when = np.array(when, dtype=np.int64)
            doubted = d.get("doubted", [False] * n)
            if len(doubted) != n or any(not isinstance(b, bool) for b in doubted):
                raise ValueError("memory: doubted must be one boolean per point")
            m.doubted = np.array(doubted, dtype=bool)
        else:
            m.x = np.full((0, s), -np.inf)
        m.n, m.seen = n, int(d["seen"])
        m._repattern()
        return m
