"""Adaptive Value Tracker (AVT): find a value from feedbacks "greater", "lower" and "good".

Lemouzy, Camps & Glize (2011). The tracker keeps a value and a step ``delta``. Feedback says in which
direction the value should move; the step adapts so that the tracker accelerates while the feedback
keeps pointing the same way and slows down when it overshoots:

* two feedbacks in the same direction in a row: ``delta`` is multiplied by ``increase`` (2);
* a reversal of direction, or a "good": ``delta`` is divided by ``decrease`` (3);
* the first feedback, and a direction right after a "good", move the value with ``delta`` unchanged;
* ``delta`` stays within ``[delta_min, delta_max]`` (the reference library's clamps);
* with hard bounds, feedback towards a bound the value already sits on counts as "good".

These are the defaults of the reference library ``fr.irit.smac.util.avt``. The learner keeps many
trackers in numpy arrays, so the rule is written once, element-wise, in :func:`adapt_delta`; the
scalar :class:`AdaptiveValueTracker` is the readable view of one tracker and uses the same function.

>>> t = AdaptiveValueTracker(value=0.0, delta=1.0, delta_min=0.1, delta_max=10.0)
>>> t.feedback(GREATER), t.feedback(GREATER), t.feedback(LOWER)
(1.0, 3.0, 2.3333333333333335)
>>> round(t.delta, 4)
0.6667
"""

from __future__ import annotations

import numpy as np

#: Feedback directions. ``NONE`` is the memory of a tracker that has had no feedback yet.
LOWER = -1
GOOD = 0
GREATER = 1
NONE = 2

INCREASE = 2.0
DECREASE = 3.0


def adapt_delta(
    delta: np.ndarray | float,
    last: np.ndarray | int,
    direction: np.ndarray | int,
    delta_min: np.ndarray | float,
    delta_max: np.ndarray | float,
    increase: float = INCREASE,
    decrease: float = DECREASE,
) -> np.ndarray:
    """The next step of trackers whose previous feedback was ``last`` and which now get ``direction``.

    Element-wise over arrays (or scalars), so a learner adapts all its bounds in one call.
    """
    delta = np.asarray(delta, dtype=float)
    last = np.asarray(last)
    direction = np.asarray(direction)
    same = (direction != GOOD) & (last == direction)
    slow = (direction == GOOD) | ((direction != GOOD) & (last == -direction))
    new = np.where(same, delta * increase, np.where(slow, delta / decrease, delta))
    return np.clip(new, delta_min, delta_max)


def settle(delta: np.ndarray | float, delta_min: np.ndarray | float, delta_max: np.ndarray | float,
           decrease: float = DECREASE) -> np.ndarray:
    """:func:`adapt_delta` for a "good", whatever came before: the step decelerates. (The learner gives
    a "good" on every confirmed step, so this case has its own short path.)"""
    return np.clip(np.asarray(delta, dtype=float) / decrease, delta_min, delta_max)


class AdaptiveValueTracker:
    """One tracked value with its adaptive step; see the module docstring for the rule."""

    def __init__(
        self,
        value: float,
        delta: float,
        delta_min: float,
        delta_max: float,
        *,
        lower_bound: float = -np.inf,
        upper_bound: float = np.inf,
        increase: float = INCREASE,
        decrease: float = DECREASE,
    ) -> None:
        if not delta_min <= delta_max:
            raise ValueError(f"delta_min {delta_min} must not exceed delta_max {delta_max}")
        self.value = float(value)
        self.delta = float(np.clip(delta, delta_min, delta_max))
        self.delta_min = float(delta_min)
        self.delta_max = float(delta_max)
        self.lower_bound = float(lower_bound)
        self.upper_bound = float(upper_bound)
        self.increase = float(increase)
        self.decrease = float(decrease)
        self.last = NONE

    def feedback(self, direction: int) -> float:
        """Apply ``GREATER``, ``LOWER`` or ``GOOD`` and return the new value."""
        if direction not in (LOWER, GOOD, GREATER):
            raise ValueError(f"direction must be LOWER, GOOD or GREATER, not {direction!r}")
        if (direction == GREATER and self.value >= self.upper_bound) or (
            direction == LOWER and self.value <= self.lower_bound
        ):
            direction = GOOD
        self.delta = float(
            adapt_delta(
                self.delta, self.last, direction, self.delta_min, self.delta_max, self.increase, self.decrease
            )
        )
        self.value = float(np.clip(self.value + direction * self.delta, self.lower_bound, self.upper_bound))
        self.last = direction
        return self.value
