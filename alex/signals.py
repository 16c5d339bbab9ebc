"""Signals: reading an observations dict, and learning each signal's domain online.

ALEX knows nothing of its signals in advance (paper 4: "no semantic on signals"): names are discovered
as they appear and each signal's *domain* is the interval of values observed so far. The learner keeps
one column per signal ever seen; an observation vector holds the present values and ``-inf`` for the
absent ones (observations themselves must be finite, so ``-inf`` is unambiguous and lets a single
comparison test presence and range together, see :mod:`alex.context_agents`).

Widths that are relative to a domain (a new agent's ranges, the trackers' steps, distances) use
:meth:`Signals.scale`: the observed width, floored at ``MIN_SCALE`` times the magnitude of the values
seen, so that a signal seen only once (width 0) still gets a usable, tiny scale.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Real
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
        self._cols_cache: dict[tuple[str, ...], np.ndarray] = {}
        self._scale: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.names)

    def read(self, observations: Mapping[str, Any]) -> tuple[tuple[str, ...], np.ndarray]:
        """Validate ``observations`` and return its names and values. Changes nothing.

        Raises ``ValueError`` naming the culprit for a non-mapping, a non-string name, or a value that
        is not a finite real number.
        """
        if not isinstance(observations, Mapping):
            raise ValueError(f"observations must be a mapping of signal name to number, not {type(observations).__name__}")
        names = tuple(observations)
        values = observations.values()
        for name, v in zip(names, values):
            t = type(name)
            if t is not str:
                raise ValueError(f"signal name {name!r} is not a string")
            t = type(v)
            if t is not float and t is not int:
                if not isinstance(v, (Real, np.number)) or isinstance(v, complex):
                    raise ValueError(f"signal {name!r} has a non-numeric value {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"signal {name!r} has a non-finite value {v!r}")
        return names, np.fromiter(values, dtype=float, count=len(names))

    def columns(self, names: tuple[str, ...]) -> np.ndarray | None:
        """The columns of ``names``, or ``None`` if one of them is new."""
        cols = self._cols_cache.get(names)
        if cols is None:
            try:
                cols = np.fromiter((self.column[n] for n in names), dtype=np.intp, count=len(names))
            except KeyError:
                return None
            self._cols_cache[names] = cols
        return cols

    def add(self, names: tuple[str, ...]) -> list[str]:
        """Add the names not seen before; return them in order."""
        new = [n for n in dict.fromkeys(names) if n not in self.column]
        for n in new:
            self.column[n] = len(self.names)
            self.names.append(n)
        if new:
            self.low = np.concatenate([self.low, np.full(len(new), np.inf)])
            self.high = np.concatenate([self.high, np.full(len(new), -np.inf)])
            self._scale = None
        return new

    def observe(self, cols: np.ndarray, values: np.ndarray) -> bool:
        """Widen the observed domains to include ``values``; return whether one of them grew."""
        lo, hi = self.low[cols], self.high[cols]
        if (values < lo).any() or (values > hi).any():
            self.low[cols] = np.minimum(lo, values)
            self.high[cols] = np.maximum(hi, values)
            self._scale = None
            return True
        return False

    def scale(self, cols: np.ndarray | None = None, values: np.ndarray | None = None) -> np.ndarray:
        """The width of each domain (of ``cols``, or all), as if ``values`` had been observed too."""
        if cols is None and values is None:
            if self._scale is None:
                self._scale = self._width(self.low, self.high)
            return self._scale.copy()
        lo = self.low if cols is None else self.low[cols]
        hi = self.high if cols is None else self.high[cols]
        if values is not None:
            lo, hi = np.minimum(lo, values), np.maximum(hi, values)
        return self._width(lo, hi)

    @staticmethod
    def _width(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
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
        s._scale = None
        return s

    def domain(self, name: str) -> tuple[float, float]:
        """The observed ``(min, max)`` of a signal."""
        c = self.column[name]
        return float(self.low[c]), float(self.high[c])
