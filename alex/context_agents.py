"""Context agents (paper 3.3): one action, a validity range per signal, a confidence.

The agents of one learner live in an agents x signals array store, so that the decision cycle is a few
numpy operations rather than a Python loop over agents. :class:`ContextAgent` is the read-only object
view of one row, built on demand. The rules that move ranges are :mod:`alex.avrt`'s; the store only
gathers the rows a rule applies to and keeps its comparison rows up to date.

**Presence.** Each cell (agent, signal) is in one of three states, encoded in its bounds:

* *ranged* ``lo <= hi`` finite: the signal must be present and within the range;
* *unranged* ``lo = hi = -inf``: the signal must be **absent**. A signal absent when the agent was
  created is part of the context it describes: in the arena, "the blue area is not in front of me" is
  information, and a learner that let such an agent match whatever the blue area does punished its
  good agents every time the tutor did something else there; so an agent is valid only where the set
  of present signals is the set present at its creation;
* *open* ``lo = -inf, hi = +inf``: a signal that did not exist yet when the agent was created (a new
  sensor). It is accepted present or absent; the first time the agent is judged by the tutor while it
  is present, the agent adds a validity range for it around the current value (paper 3.3.5).

Absent observations are ``-inf`` in the observation vector, so one comparison of the vector with each
agent's bounds decides presence and ranges together.

**Fast tests.** ``valid`` iff ``lo <= x <= hi`` on every column, that is ``(-x, x) <= (-lo, hi)``: the
store keeps ``(-lo, hi)`` and ``(-validable_lo, validable_hi)`` for every agent, so each test is one
comparison and one reduction. They are kept *transposed* (a column per agent, :attr:`tests`): the
reduction over signals is then an element-wise AND of a few long rows, which numpy does many times
faster than a reduction along each short agent row (at 10,000 agents on 4 signals, 0.06x the time).

**Distances** (for a guess, :mod:`alex.nearness`) start from each box's centre and half-width divided
by the domains' widths, kept transposed too and rebuilt only when a domain or a box changes
(:meth:`ContextAgentStore.scaled_boxes`).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import avrt
from . import confidence as confidence_rule
from .avt import NONE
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

    _ROW_ARRAYS = ("lo", "hi", "dlo", "dhi", "last_lo", "last_hi", "confidence", "action", "ids", "selections",
                   "created_at", "tiebreak", "origin", "support")
    #: Below this many agents the validable and valid tests run as one comparison (fewer numpy calls);
    #: above it the valid test only runs on the validable agents (less work).
    SMALL = 256
    #: With more than twice this many signals, the validable test first looks at this many.
    FIRST = 4
    #: The scaled half-width of a cell without a range: it never counts in a distance, and finite, so
    #: that ``t + |t|`` is never ``inf - inf`` (:mod:`alex.nearness`).
    FAR = 1e300
    #: Up to this many agent-signal cells :meth:`boxes_over` keeps every agent's boxes as Python floats.
    KEPT_CELLS = 4096

    def __init__(self, n_signals: int = 0, capacity: int = 16, models: bool = False) -> None:
        self.n = 0
        self.s = n_signals
        #: Whether each agent carries a local model of a continuous action (:mod:`alex.local_models`).
        self.models = models
        self._row_arrays = self._ROW_ARRAYS + (("gram", "moment", "span") if models else ())
        #: Agent id -> row.
        self.row_of: dict[int, int] = {}
        #: Counts changes of which cells are ranged, unranged or open (creation, destruction, new
        #: signals, new ranges): what :meth:`eligible` caches on.
        self.version = 0
        #: Counts changes of any confidence (and of the agents): what :meth:`guessers` caches on.
        self.judged = 0
        self._eligible: dict[bytes, tuple[int, np.ndarray]] = {}
        self._guessers: dict[tuple[bytes, float], tuple[int, int, np.ndarray]] = {}
        #: Counts changes of any bound: what :meth:`scaled_boxes` caches on.
        self.moved = 0
        self._boxes: tuple[int, np.ndarray, tuple[np.ndarray, np.ndarray, float]] | None = None
        self._boxes_over: tuple[tuple[int, int], dict[bytes, list[list[tuple[float, float]]]]] = ((-1, -1), {})
        self._work: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))
        self._open = (-1, False)
        self._alloc(capacity, n_signals)

    def _alloc(self, cap: int, s: int) -> None:
        self.cap = cap
        self.lo = np.full((cap, s), -np.inf)
        self.hi = np.full((cap, s), -np.inf)
        self.dlo = np.zeros((cap, s))
        self.dhi = np.zeros((cap, s))
        self.last_lo = np.full((cap, s), NONE, dtype=np.int8)
        self.last_hi = np.full((cap, s), NONE, dtype=np.int8)
        #: ``tests[0]``: each agent's ``(-(lo - dlo), hi + dhi)`` (validable), ``tests[1]``: ``(-lo, hi)``
        #: (valid); a column per agent.
        self.tests = np.empty((2, 2 * s, cap))
        self.confidence = np.zeros(cap)
        self.action = np.zeros(cap, dtype=np.intp)
        self.ids = np.zeros(cap, dtype=np.int64)
        self.selections = np.zeros(cap, dtype=np.int64)
        self.created_at = np.zeros(cap, dtype=np.int64)
        self.tiebreak = np.zeros(cap)
        self.origin = np.full((cap, s), -np.inf)
        #: How many of the tutor's actions each agent was created or confirmed on (a continuous action is
        #: their running mean).
        self.support = np.zeros(cap, dtype=np.int64)
        if self.models:
            #: Each agent's local model statistics: ``sum d d^T`` and ``sum d a`` over its labelled
            #: points, ``d = [1, x - origin]`` (:mod:`alex.local_models`).
            self.gram = np.zeros((cap, s + 1, s + 1))
            self.moment = np.zeros((cap, s + 1))
            #: The least and the greatest tutor action each agent was created or confirmed on: an agent
            #: only ever shown one value proposes exactly that value.
            self.span = np.zeros((cap, 2))

    def _grow(self, cap: int, s: int) -> None:
        old = {k: getattr(self, k) for k in self._row_arrays}
        old_s, n = self.s, self.n
        self._alloc(cap, s)
        for k, a in old.items():
            new = getattr(self, k)
            new[(slice(0, n), *(slice(0, d) for d in a.shape[1:]))] = a[:n]
        if s > old_s:  # columns of new signals are open for the agents that existed before them
            self.lo[:n, old_s:] = -np.inf
            self.hi[:n, old_s:] = np.inf
            self.version += 1
        self.s = s
        self.refresh(slice(0, n))
        self._boxes = None

    def add_signals(self, count: int) -> None:
        """Add ``count`` columns; existing agents accept the new signals present or absent (open)."""
        if count:
            self._grow(self.cap, self.s + count)

    def refresh(self, rows: np.ndarray | slice, deltas_only: bool = False) -> None:
        """Recompute the comparison columns of ``rows`` after their bounds (or only their steps) changed."""
        s = self.s
        lo, hi = self.lo[rows], self.hi[rows]
        validable, valid = self.tests
        if not deltas_only:
            valid[:s, rows] = -lo.T
            valid[s:, rows] = hi.T
            self.moved += 1
        # Steps are finite, so an infinite bound stays infinite: no NaN here.
        validable[:s, rows] = (self.dlo[rows] - lo).T
        validable[s:, rows] = (hi + self.dhi[rows]).T

    # -- creation and destruction ------------------------------------------------------------------

    def create(self, x: np.ndarray, half_width: np.ndarray, delta: np.ndarray, action: int, agent_id: int,
               step: int, tiebreak: float, confidence: float) -> int:
        """A new agent around ``x`` (``-inf`` = absent: unranged there); returns its row."""
        if self.n == self.cap:
            self._grow(2 * self.cap, self.s)
        r = self.n
        present = np.isfinite(x)
        lo, hi = _around(x, half_width)
        self.lo[r] = np.where(present, lo, -np.inf)
        self.hi[r] = np.where(present, hi, -np.inf)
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
        self.support[r] = 1
        if self.models:
            self.gram[r] = 0.0
            self.moment[r] = 0.0
            self.span[r] = (np.inf, -np.inf)
        self.n += 1
        self.row_of[agent_id] = r
        self.version += 1
        self.judged += 1
        self.refresh(slice(r, r + 1))
        return r

    def remove(self, rows: np.ndarray) -> None:
        """Destroy the agents of ``rows`` (the order of the others is kept)."""
        if rows.size == 0:
            return
        keep = np.ones(self.n, dtype=bool)
        keep[rows] = False
        m = int(keep.sum())
        for k in self._row_arrays:
            a = getattr(self, k)
            a[:m] = a[: self.n][keep]
        self.tests[:, :, :m] = self.tests[:, :, : self.n][:, :, keep]
        self.n = m
        self.moved += 1
        self.row_of = {int(i): r for r, i in enumerate(self.ids[:m].tolist())}
        self.version += 1
        self.judged += 1

    # -- the decision cycle ---------------------------------------------------------------------------

    def candidates(self, y: np.ndarray, validable: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Rows validable for ``y = (-x, x)``, and which of them are valid.

        ``validable`` replaces the store's validable test columns (for a proposal made as a step would
        make it, see :meth:`validable_with`).
        """
        n = self.n
        yc = y[:, None]
        if validable is None and n <= self.SMALL:
            ok = _all(yc <= self.tests[:, :, :n], axis=1)
            rows = ok[0].nonzero()[0]
            return rows, (ok[1, rows] if rows.size else _NO_MASK)
        bounds = self.tests[0, :, :n] if validable is None else validable
        s, k = self.s, self.FIRST
        if s > 2 * k:  # many signals: the first few rule most agents out, the rest are tested on the others
            ok = _all(yc[:k] <= bounds[:k], axis=0)
            ok &= _all(yc[s:s + k] <= bounds[s:s + k], axis=0)
            rows = ok.nonzero()[0]
            if rows.size:
                rows = rows[_all(yc <= bounds[:, rows], axis=0)]
        else:
            rows = _all(yc <= bounds, axis=0).nonzero()[0]
        if rows.size == 0:
            return rows, _NO_MASK
        return rows, _all(yc <= self.tests[1][:, rows], axis=0)

    def eligible(self, present: np.ndarray, key: bytes | None = None) -> np.ndarray:
        """Which rows have the presence pattern of ``present`` (ranges aside); a cached boolean mask.

        A present signal needs a ranged or open cell, an absent one an unranged or open cell. ``key``:
        ``present.tobytes()`` if known.
        """
        key = present.tobytes() if key is None else key
        hit = self._eligible.get(key)
        if hit is not None and hit[0] == self.version:
            return hit[1]
        n = self.n
        ok = np.where(present, self.hi[:n] > -np.inf, self.lo[:n] == -np.inf).all(axis=1)
        if len(self._eligible) > 64:
            self._eligible.clear()
        self._eligible[key] = (self.version, ok)
        return ok

    def guessers(self, present: np.ndarray, trust: float, key: bytes | None = None) -> np.ndarray:
        """Rows that may guess for a situation with the signals of ``present``: those with its presence
        pattern, and among them, if there are any, those with a confidence of at least ``trust``.
        ``key``: ``present.tobytes()`` if known."""
        key = (present.tobytes() if key is None else key, trust)
        hit = self._guessers.get(key)
        if hit is not None and hit[0] == self.version and hit[1] == self.judged:
            return hit[2]
        pool = self.eligible(present, key[0])
        trusted = pool & (self.confidence[: self.n] >= trust)
        rows = (trusted if trusted.any() else pool).nonzero()[0]
        if len(self._guessers) > 64:
            self._guessers.clear()
        self._guessers[key] = (self.version, self.judged, rows)
        return rows

    def judge(self, rows: np.ndarray | int, feedback: float, alpha: float) -> None:
        """Feedback ``F`` to the confidence of ``rows`` (paper 3.3.4, :func:`alex.confidence.update`)."""
        self.confidence[rows] = confidence_rule.update(self.confidence[rows], feedback, alpha)
        self.judged += 1

    def scaled_boxes(self, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Each agent's box divided by the domains' widths ``scale``: centres and half-widths (a column
        per agent; cells without a range: centre 0, half-width ``FAR``), and the largest ``|centre| +
        |half-width|`` over ranged cells. Kept until a box or ``scale`` (the array itself) changes."""
        cached = self._boxes
        if cached is not None and cached[0] == self.moved and cached[1] is scale:
            return cached[2]
        n = self.n
        lo, hi = self.lo[:n].T, self.hi[:n].T
        ranged = np.isfinite(lo)
        sc = scale[:, None]
        with np.errstate(invalid="ignore", over="ignore"):
            centre = np.where(ranged, (lo + hi) * 0.5 / sc, 0.0)
            half = np.where(ranged, (hi - lo) * 0.5 / sc, self.FAR)
            spread = np.abs(centre) + np.where(ranged, half, 0.0)
        magnitude = float(spread.max(initial=0.0))
        boxes = (np.ascontiguousarray(centre), np.ascontiguousarray(half),
                 magnitude if math.isfinite(magnitude) else math.inf)
        self._boxes = (self.moved, scale, boxes)
        return boxes

    def boxes_over(self, rows: list[int], columns: np.ndarray, key: bytes) -> list[list[tuple[float, float]]]:
        """For each of ``rows``, the ``(lo, hi)`` of each of ``columns`` as Python floats (``key``: the
        columns' presence mask, as bytes). For the few-agent distances of :mod:`alex.nearness`, which a
        dozen numpy calls would dwarf. With a small store they are kept for every agent, for the last
        few masks, until a bound moves (in autonomy, for good); a large one gathers ``rows`` alone,
        never all its agents."""
        n = self.n
        if n * columns.size > self.KEPT_CELLS:
            return [list(zip(lo, hi)) for lo, hi in zip(self.lo[rows][:, columns].tolist(),
                                                        self.hi[rows][:, columns].tolist())]
        if self._boxes_over[0] != (self.moved, n):
            self._boxes_over = ((self.moved, n), {})
        kept = self._boxes_over[1]
        every = kept.get(key)
        if every is None:
            if len(kept) > 8:
                kept.clear()
            every = kept[key] = [list(zip(lo, hi)) for lo, hi in zip(self.lo[:n][:, columns].tolist(),
                                                                      self.hi[:n][:, columns].tolist())]
        return [every[r] for r in rows]

    def work(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Two scratch arrays of ``shape``, kept: fresh large arrays at every decision cost page faults."""
        if self._work[0].shape != shape:
            self._work = (np.empty(shape), np.empty(shape))
        return self._work

    def validable_with(self, dmin: np.ndarray, dmax: np.ndarray) -> np.ndarray:
        """The validable test columns as they would be with every ranged step clamped to ``[dmin, dmax]``
        (what :meth:`clamp_deltas` would make them), without changing anything."""
        n, s = self.n, self.s
        lo, hi = self.lo[:n], self.hi[:n]
        ranged = np.isfinite(lo)
        out = np.empty((2 * s, n))
        with np.errstate(invalid="ignore"):
            out[:s] = (_clamped(self.dlo[:n], ranged, dmin, dmax) - lo).T
            out[s:] = (hi + _clamped(self.dhi[:n], ranged, dmin, dmax)).T
        return out

    # -- self-adaptation (the rules are alex.avrt's) -------------------------------------------------

    def bounds(self, rows: np.ndarray) -> avrt.Bounds:
        """Copies of the ranges of ``rows``."""
        return avrt.Bounds(self.lo[rows], self.hi[rows], self.dlo[rows], self.dhi[rows], self.last_lo[rows],
                           self.last_hi[rows])

    def set_bounds(self, rows: np.ndarray, b: avrt.Bounds, deltas_only: bool = False) -> None:
        """Write the ranges of ``rows`` back and refresh their comparison rows."""
        if not deltas_only:
            self.lo[rows], self.hi[rows] = b.lo, b.hi
        self.dlo[rows], self.dhi[rows] = b.dlo, b.dhi
        self.last_lo[rows], self.last_hi[rows] = b.last_lo, b.last_hi
        self.refresh(rows, deltas_only)

    def include(self, r: int, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """Grow agent ``r`` so that ``x`` is valid (:func:`alex.avrt.include`)."""
        rows = np.array([r])
        self.set_bounds(rows, avrt.include(self.bounds(rows), x, dmin, dmax))

    def narrow(self, r: int, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """Shrink agent ``r``'s validable margin towards ``x`` (:func:`alex.avrt.narrow`)."""
        rows = np.array([r])
        self.set_bounds(rows, avrt.narrow(self.bounds(rows), x, dmin, dmax), deltas_only=True)

    def exclude(self, rows: np.ndarray, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> np.ndarray:
        """Make each agent of ``rows`` invalid at ``x`` by cutting one bound (:func:`alex.avrt.exclude`);
        return the rows that cannot (they have no range at all)."""
        if rows.size == 0 or self.s == 0:
            return rows
        b, helpless = avrt.exclude(self.bounds(rows), x, dmin, dmax)
        self.set_bounds(rows, b)
        return rows[helpless]

    def confirm(self, rows: np.ndarray, x: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> None:
        """A "good" to the trackers of the bound nearest ``x`` on each ranged signal of ``rows``."""
        if rows.size:
            self.set_bounds(rows, avrt.confirm(self.bounds(rows), x, dmin, dmax), deltas_only=True)

    def open_to_ranges(self, rows: np.ndarray, x: np.ndarray, half_width: np.ndarray, delta: np.ndarray) -> None:
        """Open cells of ``rows`` whose signal is present in ``x`` get a validity range around it."""
        if rows.size == 0 or not self.any_open():
            return
        cells = (self.hi[rows] == np.inf) & np.isfinite(x)
        rr, cc = np.nonzero(cells)
        if rr.size == 0:
            return
        rw = rows[rr]
        self.lo[rw, cc], self.hi[rw, cc] = _around(x[cc], half_width[cc])
        self.dlo[rw, cc] = self.dhi[rw, cc] = delta[cc]
        self.last_lo[rw, cc] = self.last_hi[rw, cc] = NONE
        self.version += 1
        self.refresh(np.unique(rw))

    def any_open(self) -> bool:
        """Whether any agent has an open cell (cached until cells change state)."""
        if self._open[0] != self.version:
            self._open = (self.version, bool((self.hi[: self.n] == np.inf).any()))
        return self._open[1]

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
            d[:n] = _clamped(d[:n], ranged, dmin, dmax)
        self.refresh(slice(0, n), deltas_only=True)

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
        return ContextAgent(
            id=int(self.ids[r]), action=actions[int(self.action[r])], confidence=float(self.confidence[r]),
            ranges=ranges, open_signals=tuple(open_signals), selections=int(self.selections[r]),
            created_at=int(self.created_at[r]), origin=self._origin(r, names),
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
            "origin": self._origin(r, names),
            "support": int(self.support[r]),
            **({"model": [self.gram[r].ravel().tolist(), self.moment[r].tolist(), self.span[r].tolist()]}
               if self.models else {}),
        }

    def _origin(self, r: int, names: list[str]) -> dict[str, float]:
        """The observations at agent ``r``'s creation, by signal name (absent ones left out)."""
        return {n: float(v) for n, v in zip(names, self.origin[r].tolist()) if math.isfinite(v)}

    @classmethod
    def from_rows(cls, rows: list[Mapping[str, Any]], names: list[str], models: bool = False) -> ContextAgentStore:
        """The inverse of :meth:`row_to_dict` over all agents."""
        col = {n: c for c, n in enumerate(names)}
        store = cls(len(names), capacity=max(16, len(rows)), models=models)
        k = len(names) + 1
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
            store.support[r] = d["support"]
            if models:
                gram, moment, span = d["model"]
                store.gram[r] = np.array(gram, dtype=float).reshape(k, k)
                store.moment[r] = np.array(moment, dtype=float).reshape(k)
                store.span[r] = np.array(span, dtype=float).reshape(2)
            for name, v in d["origin"].items():
                store.origin[r, col[name]] = v
        store.n = len(rows)
        store.row_of = {int(i): r for r, i in enumerate(store.ids[: store.n].tolist())}
        store.refresh(slice(0, store.n))
        return store


_all = np.logical_and.reduce
_NO_MASK = np.zeros(0, dtype=bool)
_NO_MASK.flags.writeable = False


def _clamped(delta: np.ndarray, ranged: np.ndarray, dmin: np.ndarray, dmax: np.ndarray) -> np.ndarray:
    """Tracker steps kept within ``[dmin, dmax]`` on the ranged cells (the others' steps unused)."""
    return np.where(ranged, np.clip(delta, dmin, dmax), delta)


def _around(x: np.ndarray, half_width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x -+ half_width``, finite (an infinite bound means "no range")."""
    with np.errstate(over="ignore", invalid="ignore"):
        return (np.maximum(x - half_width, -avrt.FAR_BOUND), np.minimum(x + half_width, avrt.FAR_BOUND))
