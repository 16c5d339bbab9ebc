"""Perception: from an observations mapping to the situation the Context agents are tested against.

One path serves both :meth:`alex.Alex.step` and :meth:`alex.Alex.propose`: :meth:`Perception.perceive`
checks the observations and lays them out over the learner's signals without changing anything; a step
then takes the situation in (:meth:`Perception.take_in`: new signals get a column, domains widen), a
proposal does not. Whatever
a proposal computes it computes on the situation a step would see (the same vector, the same
domains); a signal never seen yet, which a step adds and every agent accepts, changes nothing a
proposal depends on.

The vector is ``y = (-x, x)`` over the learner's columns, ``x`` holding each present value and
``-inf`` for an absent signal (observations must be finite, so ``-inf`` is unambiguous): one comparison
of ``y`` with an agent's ``(-lo, hi)`` row tests presence and ranges together
(:mod:`alex.context_agents`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Real
from typing import Any

import numpy as np

from .signals import Signals


def read(observations: Any) -> tuple[tuple[str, ...], list[float]]:
    """The names and values of ``observations``, checked; ``ValueError`` naming the culprit.

    Refused: a non-mapping, a non-string name, a value that is not a finite real number.
    """
    if type(observations) is not dict and not isinstance(observations, Mapping):
        raise ValueError(f"observations must be a mapping of signal name to number, not {type(observations).__name__}")
    names = tuple(observations)
    for n in names:
        if type(n) is not str:
            raise ValueError(f"signal name {n!r} is not a string")
    values = list(observations.values())
    isfinite = math.isfinite
    for i, v in enumerate(values):
        if type(v) is not float:
            if type(v) is not int:
                if not isinstance(v, (Real, np.number)) or isinstance(v, (complex, np.complexfloating)):
                    raise ValueError(f"signal {names[i]!r} has a non-numeric value {v!r}")
            try:
                v = values[i] = float(v)
            except OverflowError:  # an integer beyond floats
                raise ValueError(f"signal {names[i]!r} has a non-finite value {v!r}") from None
        if not isfinite(v):
            raise ValueError(f"signal {names[i]!r} has a non-finite value {v!r}")
    return names, values


class Layout:
    """Where a set of present signal names sits among the learner's columns (cached per name tuple)."""

    __slots__ = ("cols", "colist", "cols2", "present", "key", "s", "columns", "order")

    def __init__(self, colist: list[int], s: int) -> None:
        self.colist = colist
        self.cols = np.array(colist, dtype=np.intp)
        self.cols2 = np.concatenate((self.cols, self.cols + s))
        self.present = np.zeros(s, dtype=bool)
        self.present[self.cols] = True
        self.key = self.present.tobytes()
        self.s = s
        #: The present columns in ascending order (what sums over signals go through).
        self.columns = np.flatnonzero(self.present)
        #: Positions in ``colist`` (and in a situation's ``values``) in that ascending order.
        self.order = sorted(range(len(colist)), key=colist.__getitem__)


class Situation:
    """The observations of one decision cycle over the learner's columns (see the module docstring)."""

    __slots__ = ("names", "values", "layout", "y", "new", "widens", "scale", "metric", "_xs")

    def __init__(self, names: tuple[str, ...], values: list[float], layout: Layout, template: np.ndarray,
                 new: tuple[str, ...], widens: bool, scale: np.ndarray) -> None:
        self.names = names
        #: Present values of known signals, in the order of ``layout.colist``.
        self.values = values
        self.layout = layout
        self.y = template.copy()
        self.y[layout.cols2] = [-v for v in values] + values
        #: Names never seen before (their values are left out of ``y``).
        self.new = new
        #: Whether taking the situation in widens a domain.
        self.widens = widens
        #: Each column's domain width as it is once the situation is taken in.
        self.scale = scale
        #: What each column's gap is divided by in a distance (:meth:`alex.percepts.Percepts.metric`; the
        #: domain widths until the learner sets it).
        self.metric = scale
        self._xs: np.ndarray | None = None

    @property
    def x(self) -> np.ndarray:
        """The observation vector: present values, ``-inf`` for absent signals (a view into ``y``)."""
        return self.y[self.layout.s:]

    @property
    def cols(self) -> np.ndarray:
        """The columns of the present signals."""
        return self.layout.cols

    @property
    def present(self) -> np.ndarray:
        """Which columns are present."""
        return self.layout.present

    @property
    def any_present(self) -> bool:
        return bool(self.values)

    def measure(self, metric: np.ndarray) -> None:
        """Distances from here on divide each gap by ``metric``."""
        if metric is not self.metric:
            self.metric = metric
            self._xs = None

    @property
    def xs(self) -> np.ndarray:
        """The observation vector divided by :attr:`metric`, zeros for the absent signals."""
        if self._xs is None:
            sc = self.metric.tolist()
            self._xs = np.zeros(self.layout.s)
            self._xs[self.layout.cols] = [v / sc[c] for c, v in zip(self.layout.colist, self.values)]
        return self._xs


class Perception:
    """The learner's signals and the cached layouts of the name sets it has seen."""

    def __init__(self, signals: Signals) -> None:
        self.signals = signals
        self._layouts: dict[tuple[str, ...], Layout] = {}
        self._template = np.empty(0)

    def _fresh(self) -> None:
        s = len(self.signals)
        self._layouts.clear()
        self._template = np.concatenate((np.full(s, np.inf), np.full(s, -np.inf)))

    def perceive(self, observations: Any) -> Situation:
        """The situation of ``observations``; ``ValueError`` for bad ones. Changes nothing."""
        names, values = read(observations)
        sig = self.signals
        if self._template.size != 2 * len(sig.names):
            self._fresh()
        layout = self._layouts.get(names)
        new: tuple[str, ...] = ()
        if layout is None:
            column = sig.column
            known = [i for i, n in enumerate(names) if n in column]
            if len(known) < len(names):  # a signal never seen: left out until the situation is taken in
                new = tuple(dict.fromkeys(names[i] for i in range(len(names)) if names[i] not in column))
                values = [values[i] for i in known]
                layout = Layout([column[names[i]] for i in known], len(sig))
            else:
                layout = Layout([column[n] for n in names], len(sig))
                if len(self._layouts) > 256:
                    self._layouts.clear()
                self._layouts[names] = layout
        widens = sig.widens(layout.colist, values)
        if widens:
            sig.check_widths(layout.colist, values)
        scale = sig.scale_with(layout.cols, np.array(values)) if widens else sig.scale()
        return Situation(names, values, layout, self._template, new, widens, scale)

    def take_in(self, situation: Situation, observations: Mapping[str, Any]) -> tuple[Situation, int]:
        """Learn from the situation: new signals get columns, domains widen. Returns the situation over
        the columns as they are now, and how many columns were added."""
        sig = self.signals
        added = 0
        if situation.new:
            added = len(sig.add(situation.names))
            situation = self.perceive(observations)
        if situation.widens:
            sig.observe(situation.layout.colist, situation.values)
            situation.scale = sig.scale()
        return situation, added
