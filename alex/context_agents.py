"""Context agents (paper 3.3): one action, a validity range per signal, a confidence.

The agents of one learner live in an agents x signals array store, so that the decision cycle is a few
numpy operations rather than a Python loop over agents. :class:`ContextAgent` is the read-only object
view of one row, built on demand.

**Presence.** Each cell (agent, signal) is in one of three states, encoded in its bounds:

* *ranged* ``lo <= hi`` finite: the signal must be present and within the range;
* *unranged* ``lo = hi = -inf``: the signal must be **absent**. A signal absent when the agent was
  created is part of the context it describes: in the arena, "the blue area is not in front of me" is
  information (NOTES.md, pitfall 2), so an agent is valid only where the set of present signals is the
  set present at its creation;
* *open* ``lo = -inf, hi = +inf``: a signal that did not exist yet when the agent was created (a new
  sensor). It is accepted present or absent; the first time the agent is judged by the tutor while it
  is present, the agent adds a validity range for it around the current value (paper 3.3.5).

Absent observations are ``-inf`` in the observation vector, so one comparison of the vector with each
agent's bounds decides presence and ranges together.

**Fast test.** ``valid`` iff ``lo <= x <= hi`` on every column, that is ``(-x, x) <= (-lo, hi)``: the
store keeps ``(-lo, hi)`` and ``(-validable_lo, validable_hi)`` side by side in one ``2 S`` wide row per
agent, so each test is one comparison and one row reduction.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import avrt
from .avt import DECREASE, GOOD, GREATER, LOWER, NONE
from .validity import ValidityRange


@dataclass(frozen=True)
class ContextAgent:
    """A read-only view of one Context agent."""

    id: int
    action: Hashable
    confidence: float
    ranges: Mapping[str, ValidityRange]
    #: Signals that appeared after the agent was created and that it accepts present or absent.
    open_signals: tuple[str, ...] = ()
    #: How often this agent's proposal was the action applied.
    selections: int = 0
    #: The learner's step count when the agent was created.
    created_at: int = 0
    #: The observations at the agent's creation (for figures such as the paper's Figure 8).
    origin: Mapping[str, float] = field(default_factory=dict)

    def is_valid(self, observations: Mapping[str, float]) -> bool:
        """Whether the agent is valid for ``observations`` (ranges and presence)."""
        present = set(observations)
        if not set(self.ranges) <= present or present - set(self.ranges) - set(self.open_signals):
            return False
        return all(r.is_valid(observations[s]) for s, r in self.ranges.items())


class ContextAgentStore:
    """The arrays of all Context agents of one learner (rows) over all signals seen (columns)."""

    def __init__(self, n_signals: int = 0, capacity: int = 16) -> None:
        self.n = 0
        self.s = n_signals
        self._alloc(capacity, n_signals)

    def _alloc(self, cap: int, s: int) -> None:
        self.cap = cap
        self.lo = np.full((cap, s), -np.inf)
        self.hi = np.full((cap, s), -np.inf)
        self.dlo = np.zeros((cap, s))
        self.dhi = np.zeros((cap, s))
        self.last_lo = np.full((cap, s), NONE, dtype=np.int8)
        self.last_hi = np.full((cap, s), NONE, dtype=np.int8)
        self.valid_bounds = np.empty((cap, 2 * s))  # (-lo, hi)
        self.validable_bounds = np.empty((cap, 2 * s))  # (-(lo - dlo), hi + dhi)
        self.confidence = np.zeros(cap)
        self.action = np.zeros(cap, dtype=np.intp)
        self.ids = np.zeros(cap, dtype=np.int64)
        self.selections = np.zeros(cap, dtype=np.int64)
        self.created_at = np.zeros(cap, dtype=np.int64)
        self.tiebreak = np.zeros(cap)
        self.origin = np.full((cap, s), -np.inf)

    _ROW_ARRAYS = ("lo", "hi", "dlo", "dhi", "last_lo", "last_hi", "valid_bounds", "validable_bounds",
                   "confidence", "action", "ids", "selections", "created_at", "tiebreak", "origin")

    def _grow(self, cap: int, s: int) -> None:
        old = {k: getattr(self, k) for k in self._ROW_ARRAYS}
        old_s = self.s
        self._alloc(cap, s)
        n = self.n
        for k, a in old.items():
            new = getattr(self, k)
            if k in ("valid_bounds", "validable_bounds"):
                continue
            if a.ndim == 2:
                new[:n, :old_s] = a[:n]
            else:
                new[:n] = a[:n]
        # Columns of new signals are open for the agents that existed before them.
        if s > old_s:
            self.lo[:n, old_s:] = -np.inf
            self.hi[:n, old_s:] = np.inf
        self.s = s
        self.refresh(np.arange(n))

    def add_signals(self, count: int) -> None:
        """Add ``count`` columns; existing agents accept the new signals present or absent (open)."""
        if count:
            self._grow(self.cap, self.s + count)

    def refresh(self, rows: np.ndarray, deltas_only: bool = False) -> None:
        """Recompute the comparison rows of ``rows`` after their bounds (or only their steps) changed."""
        s = self.s
        lo, hi = self.lo[rows], self.hi[rows]
        if not deltas_only:
            self.valid_bounds[rows, :s] = -lo
            self.valid_bounds[rows, s:] = hi
        with np.errstate(invalid="ignore"):
            self.validable_bounds[rows, :s] = -(lo - self.dlo[rows])
            self.validable_bounds[rows, s:] = hi + self.dhi[rows]

    # -- creation and destruction ------------------------------------------------------------------

    def create(self, x: np.ndarray, half_width: np.ndarray, delta: np.ndarray, action: int, agent_id: int,
               step: int, tiebreak: float, confidence: float) -> int:
        """A new agent around ``x`` (``-inf`` = absent: unranged there); returns its row."""
        if self.n == self.cap:
            self._grow(2 * self.cap, self.s)
        r = self.n
        present = np.isfinite(x)
        self.lo[r] = np.where(present, x - half_width, -np.inf)
        self.hi[r] = np.where(present, x + half_width, -np.inf)
        self.dlo[r] = np.where(present, delta, 0.0)
        self.dhi[r] = self.dlo[r]
        self.last_lo[r] = NONE
        self.last_hi[r] = NONE
        self.confidence[r] = confidence
        self.action[r] = action
        self.ids[r] = agent_id
        self.selections[r] = 0
        self.created_at[r] = step
        self.tiebreak[r] = tiebreak
        self.origin[r] = x
        self.n += 1
        self.refresh(np.array([r]))
        return r

    def remove(self, rows: np.ndarray) -> None:
        """Destroy the agents of ``rows`` (the order of the others is kept)."""
        if rows.size == 0:
            return
        keep = np.ones(self.n, dtype=bool)
        keep[rows] = False
        m = int(keep.sum())
        for k in self._ROW_ARRAYS:
            a = getattr(self, k)
            a[:m] = a[: self.n][keep]
        self.n = m

    # -- the decision cycle ---------------------------------------------------------------------------

    def candidates(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows validable for ``y = (-x, x)``, and which of them are valid."""
        rows = np.flatnonzero((y <= self.validable_bounds[: self.n]).all(axis=1))
        if rows.size == 0:
            return rows, np.zeros(0, dtype=bool)
        return rows, (y <= self.valid_bounds[rows]).all(axis=1)

    def eligible(self, present: np.ndarray) -> np.ndarray:
        """Rows whose presence pattern matches the present signals (ranges aside)."""
        n = self.n
        ok = np.where(present, self.hi[:n] > -np.inf, self.lo[:n] == -np.inf)
        return np.flatnonzero(ok.all(axis=1))

    def nearest(self, rows: np.ndarray, x: np.ndarray, cols: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Squared distance from ``x`` to each agent's validity box, per signal relative to ``scale``.

        Only the present columns ``cols`` count (eligible agents agree on the others).
        """
        xs = x[cols]
        lo = self.lo[rows][:, cols]
        hi = self.hi[rows][:, cols]
        gap = np.maximum(np.maximum(lo - xs, xs - hi), 0.0) / scale[cols]
        return (gap * gap).sum(axis=1)

    # -- self-adaptation (AVRT) ------------------------------------------------------------------------

    def include(self, r: int, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """Grow agent ``r`` so that ``x`` is valid: on each signal, the bound ``x`` lies beyond."""
        lo, hi = self.lo[r], self.hi[r]
        below = np.flatnonzero(np.isfinite(lo) & (x < lo))
        above = np.flatnonzero(np.isfinite(hi) & (x > hi))
        if below.size:
            b, d, last = avrt.grow(lo[below], self.dlo[r, below], self.last_lo[r, below], x[below], LOWER,
                                   dmin[below], dmax[below])
            self.lo[r, below], self.dlo[r, below], self.last_lo[r, below] = b, d, last
        if above.size:
            b, d, last = avrt.grow(hi[above], self.dhi[r, above], self.last_hi[r, above], x[above], GREATER,
                                   dmin[above], dmax[above])
            self.hi[r, above], self.dhi[r, above], self.last_hi[r, above] = b, d, last
        self.refresh(np.array([r]))

    def exclude(self, rows: np.ndarray, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> np.ndarray:
        """Make each agent of ``rows`` invalid at ``x`` by cutting **one** bound; return those that cannot.

        The bound cut is the one whose cut loses the smallest fraction of its range (NOTES.md, pitfall 4:
        shrinking every range of a wrong agent leaves it tiny in signals that do not matter; AMOEBA cuts
        the one dimension that loses the least volume). A zero-width range loses everything, so it is cut
        last, and cutting it inverts the range: the agent then destroys itself. An agent with no range
        at all (created while no signal was present) cannot exclude anything and is returned.
        """
        if rows.size == 0 or self.s == 0:
            return rows
        lo, hi = self.lo[rows], self.hi[rows]
        ranged = np.isfinite(lo) & np.isfinite(hi)
        with np.errstate(invalid="ignore", divide="ignore"):
            width = hi - lo
            lose_lo = np.where(ranged, np.where(width > 0, (x - lo) / width, 1.0), np.inf)
            lose_hi = np.where(ranged, np.where(width > 0, (hi - x) / width, 1.0), np.inf)
        lose = np.concatenate([lose_lo, lose_hi], axis=1)
        pick = lose.argmin(axis=1)
        helpless = ~ranged.any(axis=1)
        s = self.s
        for r, p in zip(rows[~helpless].tolist(), pick[~helpless].tolist()):
            c = p % s
            if p < s:
                b, d, last = avrt.cut(self.lo[r, c], self.dlo[r, c], self.last_lo[r, c], x[c], LOWER,
                                      dmin[c], dmax[c])
                self.lo[r, c], self.dlo[r, c], self.last_lo[r, c] = b, d, last
            else:
                b, d, last = avrt.cut(self.hi[r, c], self.dhi[r, c], self.last_hi[r, c], x[c], GREATER,
                                      dmin[c], dmax[c])
                self.hi[r, c], self.dhi[r, c], self.last_hi[r, c] = b, d, last
        self.refresh(rows)
        return rows[helpless]

    def confirm(self, rows: np.ndarray, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """A "good" to the trackers of the bound nearest ``x``, on each ranged signal of ``rows``.

        ``rows`` are valid at ``x`` (``lo <= x <= hi``), and a "good" always decelerates
        (:func:`alex.avt.adapt_delta`), so the rule is applied directly: this runs on every confirmed
        step and is kept to a few array operations.
        """
        if rows.size == 0:
            return
        lo, hi = self.lo[rows], self.hi[rows]
        with np.errstate(invalid="ignore"):
            near_lo = (x - lo) <= (hi - x)  # NaN (False) where the signal is absent
        ranged = np.isfinite(lo)
        for on, d_arr, l_arr in ((ranged & near_lo, self.dlo, self.last_lo), (ranged & ~near_lo, self.dhi, self.last_hi)):
            d = d_arr[rows]
            d_arr[rows] = np.where(on, np.maximum(d / DECREASE, dmin), d)
            last = l_arr[rows]
            last[on] = GOOD
            l_arr[rows] = last
        self.refresh(rows, deltas_only=True)

    def open_to_ranges(self, rows: np.ndarray, x: np.ndarray, half_width: np.ndarray, delta: np.ndarray) -> None:
        """Open cells of ``rows`` whose signal is present in ``x`` get a validity range around it."""
        if rows.size == 0:
            return
        cells = (self.hi[rows] == np.inf) & np.isfinite(x)
        rr, cc = np.nonzero(cells)
        if rr.size == 0:
            return
        rw = rows[rr]
        self.lo[rw, cc] = x[cc] - half_width[cc]
        self.hi[rw, cc] = x[cc] + half_width[cc]
        self.dlo[rw, cc] = self.dhi[rw, cc] = delta[cc]
        self.last_lo[rw, cc] = self.last_hi[rw, cc] = NONE
        self.refresh(np.unique(rw))

    def clamp_deltas(self, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """Keep every ranged bound's step within ``[dmin, dmax]`` of the domains as they are now.

        The reference AVT clamps its step to a fraction of the value's range; as ALEX learns the
        domains online, an agent created while a domain was still narrow would otherwise keep a step
        too small to ever be validable again.
        """
        n = self.n
        if n == 0:
            return
        ranged = np.isfinite(self.lo[:n])
        for d in (self.dlo, self.dhi):
            d[:n] = np.where(ranged, np.clip(d[:n], dmin, dmax), d[:n])
        self.refresh(np.arange(n))

    def inverted(self, rows: np.ndarray) -> np.ndarray:
        """Which of ``rows`` have a range whose bounds crossed."""
        return (self.lo[rows] > self.hi[rows]).any(axis=1)

    # -- views and snapshots ---------------------------------------------------------------------------

    def view(self, r: int, names: list[str], actions: list[Hashable]) -> ContextAgent:
        """The :class:`ContextAgent` of row ``r``."""
        lo, hi, dlo, dhi = self.lo[r], self.hi[r], self.dlo[r], self.dhi[r]
        ranges = {}
        open_signals = []
        for c, name in enumerate(names):
            if np.isfinite(lo[c]):
                ranges[name] = ValidityRange(float(lo[c]), float(hi[c]), float(lo[c] - dlo[c]), float(hi[c] + dhi[c]))
            elif hi[c] == np.inf:
                open_signals.append(name)
        origin = {n: float(self.origin[r, c]) for c, n in enumerate(names) if np.isfinite(self.origin[r, c])}
        return ContextAgent(
            id=int(self.ids[r]), action=actions[int(self.action[r])], confidence=float(self.confidence[r]),
            ranges=ranges, open_signals=tuple(open_signals), selections=int(self.selections[r]),
            created_at=int(self.created_at[r]), origin=origin,
        )

    def row_to_dict(self, r: int, names: list[str]) -> dict[str, Any]:
        """One agent's learned state, JSON-ready (every float exactly representable in JSON)."""
        ranges = {}
        for c, name in enumerate(names):
            lo, hi = self.lo[r, c], self.hi[r, c]
            if np.isfinite(lo):
                ranges[name] = [float(lo), float(hi), float(self.dlo[r, c]), float(self.dhi[r, c]),
                                int(self.last_lo[r, c]), int(self.last_hi[r, c])]
        return {
            "id": int(self.ids[r]), "action": int(self.action[r]), "confidence": float(self.confidence[r]),
            "ranges": ranges,
            "open": [n for c, n in enumerate(names) if self.hi[r, c] == np.inf and not np.isfinite(self.lo[r, c])],
            "selections": int(self.selections[r]), "created_at": int(self.created_at[r]),
            "tiebreak": float(self.tiebreak[r]),
            "origin": {n: float(self.origin[r, c]) for c, n in enumerate(names) if np.isfinite(self.origin[r, c])},
        }

    @classmethod
    def from_rows(cls, rows: list[Mapping[str, Any]], names: list[str]) -> ContextAgentStore:
        """The inverse of :meth:`row_to_dict` over all agents."""
        col = {n: c for c, n in enumerate(names)}
        store = cls(len(names), capacity=max(16, len(rows)))
        for r, d in enumerate(rows):
            for name, (lo, hi, dlo, dhi, llo, lhi) in d["ranges"].items():
                c = col[name]
                store.lo[r, c], store.hi[r, c], store.dlo[r, c], store.dhi[r, c] = lo, hi, dlo, dhi
                store.last_lo[r, c], store.last_hi[r, c] = llo, lhi
            for name in d["open"]:
                store.hi[r, col[name]] = np.inf
            store.confidence[r] = d["confidence"]
            store.action[r] = d["action"]
            store.ids[r] = d["id"]
            store.selections[r] = d["selections"]
            store.created_at[r] = d["created_at"]
            store.tiebreak[r] = d["tiebreak"]
            for name, v in d["origin"].items():
                store.origin[r, col[name]] = v
        store.n = len(rows)
        store.refresh(np.arange(store.n))
        return store
