"""Adaptive Value Range Tracker (AVRT): a validity range whose two bounds are Adaptive Value Trackers.

Paper 3.3.2 and 3.3.6. Each bound has its own tracker; its step ``delta`` is both the bound's next
increment and the margin of the *validable* range ``[lo - delta_lo, hi + delta_hi]``. Only the bound
nearest the current value moves:

* **include** (a validable agent selected with the tutor's approval): the bound the value lies beyond
  moves outward by its tracker's step, and at least far enough to include the value;
* **exclude** (a valid agent whose action contradicts the tutor): the bound whose cut loses the least of
  the range (the nearest one) is cut just past the value, the smallest change that excludes it, and its
  tracker is told the direction so that its step (and so the validable margin on that side) adapts;
* **confirm** ("good"): the nearest bound's tracker decelerates.

A range whose bounds cross (``lo > hi``) is incoherent and its agent destroys itself (paper 3.3.5).

Each rule is written once, here, as a function over arrays: a Context agent's ranges are one row of
arrays (a column per signal) and the learner applies a rule to many agents at once
(:class:`alex.context_agents.ContextAgentStore`). :class:`AdaptiveValueRangeTracker` is the readable
view of one range; it runs the same functions on arrays of one element, so what its tests show is what
the learner does.

Cells that are not ranged (``lo = -inf``: a signal the agent requires absent, or one it has no range for
yet, see :mod:`alex.context_agents`) never move.

>>> r = AdaptiveValueRangeTracker(0.0, 1.0, delta=0.25, delta_min=0.01, delta_max=1.0)
>>> r.is_valid(1.2), r.is_validable(1.2)
(False, True)
>>> r.include(1.2); (r.lo, r.hi)
(0.0, 1.25)
>>> r.exclude(0.1); r.lo > 0.1, r.hi
(True, 1.25)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .avt import GOOD, GREATER, LOWER, NONE, adapt_delta, settle
from .validity import ValidityRange


class Bounds(NamedTuple):
    """The state of ranges: bounds, their trackers' steps and their trackers' last feedback.

    Arrays of one shape; one row per agent and a column per signal in the learner.
    """

    lo: np.ndarray
    hi: np.ndarray
    dlo: np.ndarray
    dhi: np.ndarray
    last_lo: np.ndarray
    last_hi: np.ndarray


# -- one bound --------------------------------------------------------------------------------------------


#: The widest a bound goes: a bound stays a finite number (an infinite one means "no range", see
#: :mod:`alex.context_agents`), however far it grows.
FAR_BOUND = float(np.finfo(float).max)


def grow(bound, delta, last, x, side, delta_min, delta_max, overshoot=True):
    """Move bounds outward to include ``x``; ``side`` is ``LOWER`` for lower bounds, ``GREATER`` for upper.

    With ``overshoot`` the bound moves by its tracker's step (at least to ``x``), the paper's rule;
    without, exactly to ``x`` (the smallest generalisation) while the step adapts all the same, so the
    validable margin still learns how fast the range is growing. Returns ``(bound, delta, last)``.
    Element-wise over arrays.
    """
    delta = adapt_delta(delta, last, side, delta_min, delta_max)
    if overshoot:
        with np.errstate(over="ignore"):
            moved = np.clip(bound + side * delta, -FAR_BOUND, FAR_BOUND)
        bound = np.where(side == LOWER, np.minimum(moved, x), np.maximum(moved, x))
    else:
        bound = np.where(side == LOWER, np.minimum(bound, x), np.maximum(bound, x))
    return bound, delta, np.broadcast_to(side, np.shape(bound)).astype(np.int8)


def cut(bound, delta, last, x, side, delta_min, delta_max):
    """Move bounds inward to just past ``x`` so that ``x`` is excluded.

    ``side`` is the bound's own side (``LOWER`` for a lower bound, which moves up). Returns
    ``(bound, delta, last)``. Element-wise over arrays.
    """
    direction = -np.asarray(side)
    delta = adapt_delta(delta, last, direction, delta_min, delta_max)
    bound = np.where(side == LOWER, np.nextafter(x, np.inf), np.nextafter(x, -np.inf))
    return bound, delta, direction.astype(np.int8)


# -- ranges -----------------------------------------------------------------------------------------------


def include(b: Bounds, x: np.ndarray, delta_min: np.ndarray, delta_max: np.ndarray, overshoot: bool = True) -> Bounds:
    """The ranges grown so that ``x`` is valid: on each ranged cell, the bound ``x`` lies beyond moves out
    (by its tracker's step with ``overshoot``, else exactly to ``x``: :func:`grow`).

    ``b`` holds one agent (1-D) or several (2-D); ``x`` and the step clamps have one entry per signal.
    """
    lo, hi = b.lo, b.hi
    below = np.isfinite(lo) & (x < lo)
    above = np.isfinite(hi) & (x > hi)
    out = list(b)
    for mask, side, k in ((below, LOWER, 0), (above, GREATER, 1)):
        if not mask.any():
            continue
        xs, dmin, dmax = (np.broadcast_to(v, lo.shape)[mask] for v in (x, delta_min, delta_max))
        v, d, last = grow(b[k][mask], b[k + 2][mask], b[k + 4][mask], xs, side, dmin, dmax, overshoot)
        for j, new in ((k, v), (k + 2, d), (k + 4, last)):
            out[j] = out[j].copy()
            out[j][mask] = new
    return Bounds(*out)


def nearest_is_lo(lo: np.ndarray, hi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Whether the lower bound is the nearer one to ``x`` (ties: the lower); False where not ranged."""
    with np.errstate(invalid="ignore"):
        return (x - lo) <= (hi - x)


def confirm(b: Bounds, x: np.ndarray, delta_min: np.ndarray, delta_max: np.ndarray) -> Bounds:
    """A "good": on each ranged cell, the tracker of the bound nearest ``x`` decelerates."""
    ranged = np.isfinite(b.lo)
    near_lo = nearest_is_lo(b.lo, b.hi, x)
    on_lo, on_hi = ranged & near_lo, ranged & ~near_lo
    dlo = np.where(on_lo, settle(b.dlo, delta_min, delta_max), b.dlo)
    dhi = np.where(on_hi, settle(b.dhi, delta_min, delta_max), b.dhi)
    last_lo, last_hi = b.last_lo.copy(), b.last_hi.copy()
    last_lo[on_lo] = GOOD
    last_hi[on_hi] = GOOD
    return Bounds(b.lo, b.hi, dlo, dhi, last_lo, last_hi)


def narrow(b: Bounds, x: np.ndarray, delta_min: np.ndarray, delta_max: np.ndarray) -> Bounds:
    """A validable range wrong at ``x`` (beyond a bound, within its step): the step of each bound ``x``
    lies beyond decelerates, so the validable margin on that side shrinks; the range itself is kept."""
    lo, hi = b.lo, b.hi
    below = np.isfinite(lo) & (x < lo)
    above = np.isfinite(hi) & (x > hi)
    dlo = np.where(below, settle(b.dlo, delta_min, delta_max), b.dlo)
    dhi = np.where(above, settle(b.dhi, delta_min, delta_max), b.dhi)
    return Bounds(lo, hi, dlo, dhi, np.where(below, GOOD, b.last_lo).astype(np.int8),
                  np.where(above, GOOD, b.last_hi).astype(np.int8))


def exclude(b: Bounds, x: np.ndarray, delta_min: np.ndarray, delta_max: np.ndarray) -> tuple[Bounds, np.ndarray]:
    """Each agent (a row of 2-D ``b``) cuts **one** bound just past ``x``; returns the ranges and the rows
    that cannot exclude anything (no range at all: created while no signal was present).

    The bound cut is the one whose cut loses the smallest fraction of its range: within one range the
    nearer bound, across an agent's ranges the signal where ``x`` sits nearest an edge. Cutting every
    range of a wrong agent at once would leave it tiny in signals that do not matter (AMOEBA shrinks
    the one dimension whose change loses the least volume). A zero-width range loses everything, so it
    is cut last, and cutting it inverts the range: its agent then destroys itself.
    """
    lo, hi = b.lo, b.hi
    ranged = np.isfinite(lo) & np.isfinite(hi)
    with np.errstate(invalid="ignore", divide="ignore"):
        width = hi - lo
        lose_lo = np.where(ranged, np.where(width > 0, (x - lo) / width, 1.0), np.inf)
        lose_hi = np.where(ranged, np.where(width > 0, (hi - x) / width, 1.0), np.inf)
    s = lo.shape[1]
    pick = np.concatenate([lose_lo, lose_hi], axis=1).argmin(axis=1)
    helpless = ~ranged.any(axis=1)
    out = [a.copy() for a in b]
    for side, k, chosen in ((LOWER, 0, pick < s), (GREATER, 1, pick >= s)):
        rows = np.flatnonzero(chosen & ~helpless)
        if rows.size:
            c = pick[rows] % s
            v, d, last = cut(b[k][rows, c], b[k + 2][rows, c], b[k + 4][rows, c], x[c], side, delta_min[c],
                             delta_max[c])
            out[k][rows, c], out[k + 2][rows, c], out[k + 4][rows, c] = v, d, last
    return Bounds(*out), helpless


# -- the readable view of one range -----------------------------------------------------------------------


class AdaptiveValueRangeTracker:
    """One validity range ``[lo, hi]`` with a tracker per bound, run by the learner's own rules."""

    def __init__(self, lo: float, hi: float, delta: float, delta_min: float, delta_max: float) -> None:
        if not lo <= hi:
            raise ValueError(f"lo {lo} must not exceed hi {hi}")
        d = float(np.clip(delta, delta_min, delta_max))
        self._b = Bounds(np.array([[float(lo)]]), np.array([[float(hi)]]), np.array([[d]]), np.array([[d]]),
                         np.array([[NONE]], dtype=np.int8), np.array([[NONE]], dtype=np.int8))
        self.delta_min, self.delta_max = float(delta_min), float(delta_max)
        self._dmin, self._dmax = np.array([self.delta_min]), np.array([self.delta_max])

    lo = property(lambda self: float(self._b.lo[0, 0]), doc="The lower bound.")
    hi = property(lambda self: float(self._b.hi[0, 0]), doc="The upper bound.")
    delta_lo = property(lambda self: float(self._b.dlo[0, 0]), doc="The lower bound's step (validable margin).")
    delta_hi = property(lambda self: float(self._b.dhi[0, 0]), doc="The upper bound's step (validable margin).")
    last_lo = property(lambda self: int(self._b.last_lo[0, 0]), doc="The lower tracker's last feedback.")
    last_hi = property(lambda self: int(self._b.last_hi[0, 0]), doc="The upper tracker's last feedback.")

    @property
    def validity_range(self) -> ValidityRange:
        """The read-only view of the range and its validable extension."""
        return ValidityRange(self.lo, self.hi, self.lo - self.delta_lo, self.hi + self.delta_hi)

    @property
    def inverted(self) -> bool:
        """True once the bounds have crossed: the agent owning this range must destroy itself."""
        return self.lo > self.hi

    def is_valid(self, o: float) -> bool:
        """``lo <= o <= hi``."""
        return self.lo <= o <= self.hi

    def is_validable(self, o: float) -> bool:
        """``lo - delta_lo <= o <= hi + delta_hi``."""
        return self.lo - self.delta_lo <= o <= self.hi + self.delta_hi

    def include(self, o: float) -> None:
        """Grow the bound that ``o`` lies beyond so that ``o`` is valid (nothing if it already is)."""
        self._b = include(self._b, np.array([float(o)]), self._dmin, self._dmax)

    def exclude(self, o: float) -> None:
        """Cut the bound nearest ``o`` just past it, so that ``o`` is no longer valid."""
        self._b, _ = exclude(self._b, np.array([float(o)]), self._dmin, self._dmax)

    def confirm(self, o: float) -> None:
        """A "good" to the tracker of the bound nearest ``o``."""
        self._b = confirm(self._b, np.array([float(o)]), self._dmin, self._dmax)
