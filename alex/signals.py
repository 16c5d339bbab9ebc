"""Signals: the names seen so far, their columns, and each signal's domain learned online.

ALEX knows nothing of its signals in advance (paper 4: "no semantic on signals"): names are discovered
as they appear and each signal's *domain* is the interval of values observed so far. The learner keeps
one column per signal ever seen, in the order they first appeared.

Widths that are relative to a domain (a new agent's ranges, the trackers' steps, distances) use
:meth:`Signals.scale`: the observed width, floored at ``MIN_SCALE`` times the magnitude of the values
seen, so that a signal seen only once (width 0) still gets a usable, tiny scale.

Reading observations into the vector the agents are tested against is :mod:`alex.perception`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

#: Floor of a domain's scale, relative to the magnitude of the values seen (and absolute below 1).
MIN_SCALE = 1e-6


class Signals:
    """The signals seen so far: names, columns and observed domains."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.column: dict[str, int] = {}
        self.low = np.empty(0)
        self.high = np.empty(0)
        # The domains as Python lists too: a decision checks a handful of values against them, which is
        # cheaper in Python than in numpy.
        self._low: list[float] = []
        self._high: list[float] = []
        self._scale: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.names)

    def add(self, names: tuple[str, ...]) -> list[str]:
        """Add the names not seen before; return them in order."""
        new = [n for n in dict.fromkeys(names) if n not in self.column]
        for n in new:
            self.column[n] = len(self.names)
            self.names.append(n)
        if new:
            self.low = np.concatenate([self.low, np.full(len(new), np.inf)])
            self.high = np.concatenate([self.high, np.full(len(new), -np.inf)])
            self._low += [math.inf] * len(new)
            self._high += [-math.inf] * len(new)
            self._changed()
        return new

    def widens(self, cols: list[int], values: list[float]) -> bool:
        """Whether observing ``values`` in columns ``cols`` would widen a domain."""
        low, high = self._low, self._high
        for c, v in zip(cols, values):
            if v < low[c] or v > high[c]:
                return True
        return False

    def check_widths(self, cols: list[int], values: list[float]) -> None:
        """``ValueError`` naming the signal if observing ``values`` in ``cols`` would make its domain wider
        than a double holds (``-1e308`` after ``1e308``): every width, distance and map is relative to a
        domain's width, and an infinite one makes them infinite or NaN."""
        low, high = self._low, self._high
        for c, v in zip(cols, values):
            lo, hi = min(low[c], v), max(high[c], v)
            if lo < hi and not math.isfinite(hi - lo):
                raise ValueError(f"signal {self.names[c]!r}: {v!r} would make its observed domain [{lo!r}, {hi!r}] "
                                 "wider than a double holds")

    def observe(self, cols: list[int], values: list[float]) -> bool:
        """Widen the observed domains to include ``values``; return whether one of them grew."""
        if not self.widens(cols, values):
            return False
        low, high = self._low, self._high
        for c, v in zip(cols, values):
            if v < low[c]:
                low[c] = v
            if v > high[c]:
                high[c] = v
        self.low = np.array(low, dtype=float)
        self.high = np.array(high, dtype=float)
        self._changed()
        return True

    def _changed(self) -> None:
        self._scale = None

    def scale(self) -> np.ndarray:
        """The width of each domain (read-only: shared until a domain changes)."""
        if self._scale is None:
            self._scale = self._width(self.low, self.high)
            self._scale.flags.writeable = False
        return self._scale

    def scale_with(self, cols: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The width of each domain as if ``values`` had been observed in ``cols`` (a new array)."""
        lo, hi = self.low.copy(), self.high.copy()
        lo[cols] = np.minimum(lo[cols], values)
        hi[cols] = np.maximum(hi[cols], values)
        return self._width(lo, hi)

    @staticmethod
    def _width(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", over="ignore"):  # a width beyond floats is floored below
            width = hi - lo
            magnitude = np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1.0)
        width = np.where(np.isfinite(width), width, 0.0)
        magnitude = np.where(np.isfinite(magnitude), magnitude, 1.0)
        return np.maximum(width, MIN_SCALE * magnitude)

    def to_dict(self) -> dict[str, Any]:
        """The names and domains, JSON-ready (a signal never observed has no domain yet)."""
        return {
            "names": list(self.names),
            "low": [float(v) if math.isfinite(v) else None for v in self.low],
            "high": [float(v) if math.isfinite(v) else None for v in self.high],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Signals:
        """The inverse of :meth:`to_dict`."""
        s = cls()
        s.add(tuple(d["names"]))
        s.low = np.array([np.inf if v is None else v for v in d["low"]], dtype=float)
        s.high = np.array([-np.inf if v is None else v for v in d["high"]], dtype=float)
        s._low, s._high = s.low.tolist(), s.high.tolist()
        s._changed()
        return s

    def domain(self, name: str) -> tuple[float, float]:
        """The observed ``(min, max)`` of a signal."""
        c = self.column[name]
        return float(self.low[c]), float(self.high[c])
