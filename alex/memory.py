"""A bounded memory of what the tutor showed: the guard that keeps agents from growing over it.

Boxes that grow freely over situations where the tutor did something else are what made box learners
worse than a nearest neighbour (Wettschereck & Dietterich's comparison of NGE with k-NN, 1995: forbidding
a box to cover another class's examples was the largest single gain). A Context agent therefore never
grows, and is never created wide, over a situation the tutor labelled with another action: before a
range moves, the learner asks this memory whether the new box would contain such a point
(:meth:`Demonstrations.contradicts`).

The memory keeps at most ``capacity`` labelled situations (the learner's ``memory`` parameter, 2,048 by
default): every one while it has room, then a uniform sample of all seen so far (reservoir sampling,
Vitter's algorithm R, each draw seeded by the count of situations seen: learners shown the same situations
keep the same sample). Per point it holds the observation
vector (``-inf`` for an absent signal: presence is checked by the same comparison as a range, see
:mod:`alex.context_agents`), the tutor's action (its index in the actions table, and its value when
numeric: numbers are compared by value, the index is then -1), the step it was shown at and whether it
was doubted as a slip (:mod:`alex.doubt`). Its size is ``capacity x (signals + 4)``
numbers per learner, nothing per agent.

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

CAPACITY = 2048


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

    def nearest(self, x: np.ndarray, metric: np.ndarray, k: int, exclude: tuple[int, int]) -> np.ndarray:
        """The rows of the ``k`` kept points nearest to ``x`` with the same signals present, leaving out
        those shown at steps ``exclude[0]`` to ``exclude[1]`` (fewer rows if there are not so many),
        nearest first. Distances divide each gap by ``metric``, as the agents' do."""
        n = self.n
        if n == 0 or k == 0:
            return np.zeros(0, dtype=np.intp)
        px, when = self.x[:n], self.when[:n]
        present = np.isfinite(x)
        ok = ((when < exclude[0]) | (when > exclude[1])) & (np.isfinite(px) == present).all(axis=1)
        rows = np.flatnonzero(ok)
        if rows.size <= k:
            return rows
        cols = np.flatnonzero(present)
        gaps = (px[np.ix_(rows, cols)] - x[cols]) / metric[cols]
        d = np.einsum("ij,ij->i", gaps, gaps)
        near = np.argpartition(d, k - 1)[:k]
        return rows[near[np.argsort(d[near], kind="stable")]]

    def anchor(self, x: np.ndarray, scale: np.ndarray, skip: set[int] | frozenset[int] = frozenset(),
               around: float = 0.0) -> int:
        """The row of the kept point nearest to ``x`` among those with the same signals present, neither in
        ``skip`` nor within ``around`` (a fraction of each domain, every signal) of one in it (-1: none):
        the demonstrated situation a guess follows (:func:`alex.proposal.follow`).
        Distances divide each gap by ``scale`` (the domains' widths), not by learnt relevance: two
        learners that saw the same demonstrations find the same point, and skip the same."""
        n = self.n
        if n == 0:
            return -1
        px = self.x[:n]
        present = np.isfinite(x)
        # Doubted points too: each learner doubts its own wheel's slips, and learners that skipped different
        # points would follow different situations, into a command nobody gave.
        ok = (np.isfinite(px) == present).all(axis=1)
        held = [r for r in skip if r < n]
        if held:
            ok[held] = False
            cols = np.flatnonzero(present)
            for r in held:  # a stretch of demonstration that led back is set aside, not one point of it
                if (np.isfinite(px[r]) == present).all():
                    ok &= ~(np.abs(px[:, cols] - px[r, cols]) <= around * scale[cols]).all(axis=1)
        rows = np.flatnonzero(ok)
        if rows.size <= 1:
            return int(rows[0]) if rows.size else self._partial(x, scale, held, around)
        cols = np.flatnonzero(present)
        gaps = (px[np.ix_(rows, cols)] - x[cols]) / scale[cols]
        return int(rows[int(np.argmin(np.einsum("ij,ij->i", gaps, gaps)))])

    def _partial(self, x: np.ndarray, scale: np.ndarray, held: list[int], around: float) -> int:
        """No point was shown with the situation's signals (two artefacts seen at once where the tutor only
        ever saw one): the nearest among those shown with some of them and none other, the most shared
        first, distances over what they share (-1: none)."""
        n = self.n
        px, present = self.x[:n], np.isfinite(x)
        shown = np.isfinite(px)
        ok = shown.any(axis=1) & ~(shown & ~present).any(axis=1)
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
        gaps = np.where(shown[rows], (px[rows] - np.where(present, x, 0.0)) / scale, 0.0)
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
                "when": self.when[: self.n].tolist(), "doubted": self.doubted[: self.n].tolist()}

    @classmethod
    def from_dict(cls, d: Any, s: int, actions: int) -> Demonstrations:
        """The inverse of :meth:`to_dict`; ``ValueError`` naming what does not fit."""
        m = cls(int(d["capacity"]), s)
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
        return m
