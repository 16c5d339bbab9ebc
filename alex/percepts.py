"""Percepts: what each signal is worth to the Context agents, learned online (the paper's future work).

The paper closes on percept agents that would learn the utility of each signal for the Context agents.
Here one :class:`Percepts` per learner keeps, for every signal:

* its **spread** over the situations the tutor labelled: a running mean and variance (Welford). A
  distance divides each signal's gap by its standard deviation, not by the width of its domain: one
  rare extreme (a cart pole falling, a lander tumbling) stretches a domain and would make every
  ordinary gap on that signal look negligible;
* its **relevance** ``w``, learned from the agents' own mistakes. When the learner's decision is not the
  tutor's action, the agent that decided (wrongly) and the nearest agent with the tutor's action are
  compared signal by signal: a signal on which the wrong agent is farther from the situation than the
  right one separated them and gains weight, one on which the right agent is farther misled the
  decision and loses it (the relevance update of generalised learning vector quantisation, GRLVQ,
  Hammer & Villmann 2002). Weights stay positive and average 1, so a signal that never matters drifts
  towards the floor and pure-noise signals stop deciding guesses.

Marginal statistics (a signal's variance, its correlation with the action) would mislead: a cart
pole's angle varies little and decides everything. Learning from contradictions is the paper's way:
the agents' failures say which signal should have told them apart.

The metric is ``std / sqrt(w)`` per signal: a squared gap over it is ``w * (gap / std)^2``. Until a
signal has two labelled values its spread is unknown and its domain width stands in.

>>> p = Percepts(rate=0.1)
>>> p.add_signals(2)
>>> for v in (0.0, 1.0, 2.0):
...     p.observe(np.array([v, 10 * v]), np.array([True, True]))
>>> p.std().round(3).tolist()
[1.0, 10.0]
>>> p.reinforce(np.array([0.0, 3.0]), np.array([1.0, 0.0]))  # signal 1 separated: it gains
>>> bool(p.weight[1] > 1.0 > p.weight[0])
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: The least relevance a signal keeps (weights average 1): a signal is never switched off for good, so
#: that a task whose tutor starts to use it can still bring it back.
FLOOR = 0.01
#: A spread is never taken below this fraction of the signal's domain width (a signal constant over the
#: labelled situations so far would otherwise make any gap on it infinite).
MIN_SPREAD = 1e-3


def normalised(w: np.ndarray) -> np.ndarray:
    """``w`` with every entry at least :data:`FLOOR` and a mean of 1: the entries at the floor stay
    there, the others share what is left in proportion."""
    s = w.size
    w = np.maximum(w, FLOOR)
    low = np.zeros(s, dtype=bool)
    for _ in range(s):
        free = w[~low]
        w = np.where(low, FLOOR, w * ((s - FLOOR * low.sum()) / free.sum()))
        now = w < FLOOR
        if not (now & ~low).any():
            break
        low |= now
    return np.where(low, FLOOR, w)


class Percepts:
    """Per-signal spread and relevance (see the module docstring); ``rate`` 0 keeps every weight at 1."""

    def __init__(self, rate: float = 0.05) -> None:
        self.rate = float(rate)
        self.count = np.zeros(0)
        self.mean = np.zeros(0)
        self.m2 = np.zeros(0)
        self.weight = np.zeros(0)
        #: Counts changes of the spreads or weights: the metric is rebuilt only after one.
        self.changed = 0
        self._metric: tuple[int, np.ndarray | None, tuple[np.ndarray, np.ndarray]] = (-1, None, (np.empty(0),) * 2)

    @property
    def s(self) -> int:
        return self.weight.size

    def add_signals(self, count: int) -> None:
        """New columns: unknown spread, relevance 1."""
        if count:
            z = np.zeros(count)
            self.count, self.mean, self.m2 = (np.concatenate((a, z)) for a in (self.count, self.mean, self.m2))
            self.weight = np.concatenate((self.weight, np.ones(count)))
            self.changed += 1

    def observe(self, x: np.ndarray, present: np.ndarray) -> None:
        """One labelled situation into the running means and variances (present signals only)."""
        c = np.flatnonzero(present)
        if c.size == 0:
            return
        v = x[c]
        self.count[c] += 1.0
        d = v - self.mean[c]
        self.mean[c] += d / self.count[c]
        self.m2[c] += d * (v - self.mean[c])
        self.changed += 1

    def std(self) -> np.ndarray:
        """Each signal's standard deviation over the labelled situations (NaN below two of them)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.count >= 2, np.sqrt(self.m2 / np.maximum(self.count - 1.0, 1.0)), np.nan)

    def metric(self, scale: np.ndarray) -> np.ndarray:
        """Per signal, what a gap is divided by in a distance: ``spread / sqrt(relevance)``, where the spread
        is the standard deviation (the domain width ``scale`` while it is unknown, and at least
        :data:`MIN_SPREAD` of it). The same array object until the percepts or ``scale`` change (the
        store caches scaled boxes on it)."""
        return self._measures(scale)[1]

    def spread(self, scale: np.ndarray) -> np.ndarray:
        """Per signal, the spread :meth:`metric` divides by the relevance (read-only, cached alike)."""
        return self._measures(scale)[0]

    def _measures(self, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        version, ref, cached = self._metric
        if version == self.changed and ref is scale and cached[0].size == scale.size:
            return cached
        spread = self.std()
        spread = np.where(np.isfinite(spread), np.maximum(spread, MIN_SPREAD * scale), scale)
        m = spread / np.sqrt(self.weight)
        spread.flags.writeable = False
        m.flags.writeable = False
        self._metric = (self.changed, scale, (spread, m))
        return spread, m

    def reinforce(self, wrong_gap: np.ndarray, right_gap: np.ndarray) -> None:
        """A wrong decision: ``wrong_gap`` and ``right_gap`` are, per signal, the gaps (over the spreads)
        between the situation and the agent that decided and the nearest agent with the tutor's action
        (0 where a signal is absent or inside the box). The step moves ``rate`` of the total weight."""
        if self.rate <= 0 or self.s == 0:
            return
        diff = wrong_gap * wrong_gap - right_gap * right_gap
        total = float(np.abs(diff).sum())
        if not np.isfinite(total) or total <= 0.0:
            return
        self.weight = normalised(self.weight + self.rate * self.s * diff / total)
        self.changed += 1

    def credit(self, columns: np.ndarray) -> None:
        """Contradictions: each entry of ``columns`` is a signal whose range was cut to exclude a situation
        the tutor showed with another action; the signal told the two actions apart and gains weight
        (one step of ``rate`` of the total weight per cut, shared out of the others)."""
        if self.rate <= 0 or self.s < 2 or columns.size == 0:
            return
        diff = np.bincount(columns, minlength=self.s).astype(float)
        diff = diff / diff.sum() - 1.0 / self.s
        self.weight = normalised(self.weight + self.rate * self.s * diff)
        self.changed += 1

    # -- snapshots -------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        return {"count": self.count.tolist(), "mean": self.mean.tolist(), "m2": self.m2.tolist(),
                "weight": self.weight.tolist()}

    @classmethod
    def from_dict(cls, d: Any, rate: float, s: int) -> Percepts:
        """The inverse of :meth:`to_dict`; ``ValueError`` naming what does not fit ``s`` signals."""
        p = cls(rate)
        arrays = {}
        for name in ("count", "mean", "m2", "weight"):
            a = np.array(d[name], dtype=float)
            if a.shape != (s,) or not np.isfinite(a).all():
                raise ValueError(f"percepts: {name} must be {s} finite numbers, one per signal")
            arrays[name] = a
        if (arrays["count"] < 0).any() or (arrays["m2"] < 0).any() or (arrays["weight"] <= 0).any():
            raise ValueError("percepts: counts and variances must be non-negative, weights positive")
        p.count, p.mean, p.m2, p.weight = arrays["count"], arrays["mean"], arrays["m2"], arrays["weight"]
        return p
