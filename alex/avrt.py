"""Adaptive Value Range Tracker (AVRT): a validity range whose two bounds are Adaptive Value Trackers.

Paper 3.3.2 and 3.3.6. Each bound has its own tracker; its step ``delta`` is both the bound's next
increment and the margin of the *validable* range ``[lo - delta_lo, hi + delta_hi]``. Only the bound
nearest the current value moves:

* **include** (a validable agent selected with the tutor's approval): the bound the value lies beyond
  moves outward by its tracker's step, and at least far enough to include the value;
* **exclude** (a valid agent whose action contradicts the tutor): the nearest bound is cut just past the
  value, the smallest change that excludes it, and its tracker is told the direction so that its step
  (and so the validable margin on that side) adapts;
* **confirm** ("good"): the nearest bound's tracker decelerates.

A range whose bounds cross (``lo > hi``) is incoherent and its agent destroys itself (paper 3.3.5).

The learner applies these rules to many bounds at once, so they are element-wise functions over
arrays; :class:`AdaptiveValueRangeTracker` is the readable one-range view built on them.

>>> r = AdaptiveValueRangeTracker(0.0, 1.0, delta=0.25, delta_min=0.01, delta_max=1.0)
>>> r.is_valid(1.2), r.is_validable(1.2)
(False, True)
>>> r.include(1.2); (r.lo, r.hi)
(0.0, 1.25)
>>> r.exclude(0.1); r.lo > 0.1, r.hi
(True, 1.25)
"""

from __future__ import annotations

import numpy as np

from .avt import GOOD, GREATER, LOWER, NONE, adapt_delta
from .validity import ValidityRange


def grow(bound, delta, last, x, side, delta_min, delta_max):
    """Move bounds outward to include ``x``; ``side`` is ``LOWER`` for lower bounds, ``GREATER`` for upper.

    Returns ``(bound, delta, last)``. Element-wise over arrays.
    """
    delta = adapt_delta(delta, last, side, delta_min, delta_max)
    moved = bound + side * delta
    bound = np.where(side == LOWER, np.minimum(moved, x), np.maximum(moved, x))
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


def confirm(delta, last, delta_min, delta_max):
    """A "good" feedback to bound trackers: their step decelerates. Returns ``(delta, last)``."""
    delta = adapt_delta(delta, last, GOOD, delta_min, delta_max)
    return delta, np.zeros(np.shape(delta), dtype=np.int8)


class AdaptiveValueRangeTracker:
    """One validity range ``[lo, hi]`` with a tracker per bound."""

    def __init__(self, lo: float, hi: float, delta: float, delta_min: float, delta_max: float) -> None:
        if not lo <= hi:
            raise ValueError(f"lo {lo} must not exceed hi {hi}")
        self.lo, self.hi = float(lo), float(hi)
        d = float(np.clip(delta, delta_min, delta_max))
        self.delta_lo = self.delta_hi = d
        self.last_lo = self.last_hi = NONE
        self.delta_min, self.delta_max = float(delta_min), float(delta_max)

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

    def _nearest_is_lo(self, o: float) -> bool:
        return abs(o - self.lo) <= abs(self.hi - o)

    def include(self, o: float) -> None:
        """Grow the bound that ``o`` lies beyond so that ``o`` is valid (nothing if it already is)."""
        lo_args = (self.delta_min, self.delta_max)
        if o < self.lo:
            b, d, last = grow(self.lo, self.delta_lo, self.last_lo, o, LOWER, *lo_args)
            self.lo, self.delta_lo, self.last_lo = float(b), float(d), int(last)
        elif o > self.hi:
            b, d, last = grow(self.hi, self.delta_hi, self.last_hi, o, GREATER, *lo_args)
            self.hi, self.delta_hi, self.last_hi = float(b), float(d), int(last)

    def exclude(self, o: float) -> None:
        """Cut the bound nearest ``o`` just past it, so that ``o`` is no longer valid."""
        args = (self.delta_min, self.delta_max)
        if self._nearest_is_lo(o):
            b, d, last = cut(self.lo, self.delta_lo, self.last_lo, o, LOWER, *args)
            self.lo, self.delta_lo, self.last_lo = float(b), float(d), int(last)
        else:
            b, d, last = cut(self.hi, self.delta_hi, self.last_hi, o, GREATER, *args)
            self.hi, self.delta_hi, self.last_hi = float(b), float(d), int(last)

    def confirm(self, o: float) -> None:
        """A "good" to the tracker of the bound nearest ``o``."""
        if self._nearest_is_lo(o):
            d, last = confirm(self.delta_lo, self.last_lo, self.delta_min, self.delta_max)
            self.delta_lo, self.last_lo = float(d), int(last)
        else:
            d, last = confirm(self.delta_hi, self.last_hi, self.delta_min, self.delta_max)
            self.delta_hi, self.last_hi = float(d), int(last)
