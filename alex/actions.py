"""Actions: the allowed action space, and the table of distinct actions the agents carry.

An ALEX instance controls one effector. Its actions are hashable values (ints, strings, floats); two
numeric actions are the same action when they differ by at most ``action_tolerance``. An action
space, when given, is either a finite set of allowed actions (any iterable, including a tuple: a tuple
``(-1, 0, 1)`` means those three actions) or an :class:`Interval` of numbers.

>>> space = Interval(-100, 100)
>>> check_action(42, space)
42
>>> check_action(120, space)
Traceback (most recent call last):
...
ValueError: tutor action 120 is outside the action space Interval(low=-100.0, high=100.0)
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable
from dataclasses import dataclass
from numbers import Real
from typing import Any, Union

import numpy as np


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[low, high]`` of numeric actions."""

    low: float
    high: float

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(v):
                raise ValueError(f"Interval {name} must be a finite number, not {v!r}")
            object.__setattr__(self, name, float(v))
        if self.low > self.high:
            raise ValueError(f"Interval low {self.low} exceeds high {self.high}")

    def __contains__(self, a: object) -> bool:
        return is_number(a) and self.low <= a <= self.high  # type: ignore[operator]


ActionSpace = Union[Interval, frozenset]


def is_number(a: object) -> bool:
    """Real numbers, numpy's included, but not bools (a bool action is a label)."""
    return isinstance(a, (Real, np.number)) and not isinstance(a, (bool, np.bool_))


def make_action_space(space: Any) -> ActionSpace | None:
    """Normalise the ``action_space`` argument: ``None``, an :class:`Interval`, or a set of actions."""
    if space is None or isinstance(space, Interval):
        return space
    if isinstance(space, (str, bytes)) or not isinstance(space, Iterable):
        raise ValueError(f"action_space must be an Interval or an iterable of actions, not {space!r}")
    actions = list(space)
    if not actions:
        raise ValueError("action_space must not be empty")
    for a in actions:
        _check_hashable(a, "action_space entry")
    return frozenset(actions)


def _check_hashable(a: Any, what: str) -> None:
    try:
        hash(a)
    except TypeError:
        raise ValueError(f"{what} {a!r} is not hashable") from None
    try:
        finite = not is_number(a) or math.isfinite(a)
    except OverflowError:  # an integer beyond floats
        finite = False
    if not finite:
        raise ValueError(f"{what} {a!r} is not a finite number")


def check_action(a: Hashable, space: ActionSpace | None, tolerance: float = 0.0) -> Hashable:
    """Return ``a`` if it is an allowed action, else raise ``ValueError`` naming it."""
    _check_hashable(a, "tutor action")
    if space is None:
        return a
    if isinstance(space, Interval):
        if a in space:
            return a
    elif a in space or (
        tolerance > 0 and is_number(a) and any(is_number(b) and abs(a - b) <= tolerance for b in space)
    ):
        return a
    raise ValueError(f"tutor action {a!r} is outside the action space {space_repr(space)}")


def space_repr(space: ActionSpace) -> str:
    """A readable, deterministic rendering of an action space."""
    if isinstance(space, Interval):
        return repr(space)
    return "{" + ", ".join(sorted(map(repr, space))) + "}"


def space_to_json(space: ActionSpace | None) -> Any:
    """The action space as JSON-ready data (see :func:`space_from_json`)."""
    if space is None:
        return None
    if isinstance(space, Interval):
        return {"interval": [space.low, space.high]}
    return {"set": sorted(space, key=repr)}


def space_from_json(data: Any) -> ActionSpace | None:
    """The inverse of :func:`space_to_json`."""
    if data is None:
        return None
    if "interval" in data:
        return Interval(*data["interval"])
    return make_action_space(data["set"])


class ActionTable:
    """The distinct actions the Context agents carry; an agent stores an index into this table.

    Keeping a table lets the learner compare the tutor's action with every candidate agent's action in
    one vectorised step: :meth:`same_as` returns, for each table entry, whether it is the same action.
    """

    def __init__(self, tolerance: float = 0.0) -> None:
        self.tolerance = float(tolerance)
        self.values: list[Hashable] = []
        self._index: dict[tuple[type, Hashable], int] = {}
        #: The numeric value of each entry, NaN for non-numeric actions.
        self.numeric = np.empty(0)
        self._cache: dict[tuple[type, Hashable], np.ndarray] = {}

    @staticmethod
    def _key(a: Hashable) -> tuple[type, Hashable]:
        # 1 and 1.0 and True hash alike; an action keeps its own type.
        return (type(a), a)

    def index(self, a: Hashable) -> int:
        """The index of action ``a``, adding it if new."""
        key = self._key(a)
        i = self._index.get(key)
        if i is None:
            i = len(self.values)
            self.values.append(a)
            self._index[key] = i
            self.numeric = np.append(self.numeric, float(a) if is_number(a) else np.nan)
            self._cache.clear()
        return i

    def add(self, a: float) -> int:
        """A new entry for a continuous agent's own action (never shared: it follows its running mean)."""
        i = len(self.values)
        self.values.append(a)
        self.numeric = np.append(self.numeric, float(a))
        self._cache.clear()
        return i

    def set(self, i: int, a: float) -> None:
        """Move entry ``i`` (an agent's own continuous action) to ``a``."""
        self.values[i] = a
        self.numeric[i] = float(a)
        self._cache.clear()

    def same(self, a: Hashable, b: Hashable) -> bool:
        """Whether ``a`` and ``b`` are the same action (numbers within the tolerance)."""
        if is_number(a) and is_number(b):
            return abs(a - b) <= self.tolerance  # type: ignore[operator]
        return type(a) is type(b) and a == b

    def same_as(self, a: Hashable) -> np.ndarray:
        """A boolean array over the table: which entries are the same action as ``a``."""
        key = self._key(a)
        hit = self._cache.get(key)
        if hit is None:
            if is_number(a):
                hit = np.abs(self.numeric - float(a)) <= self.tolerance
            else:
                hit = np.array([type(a) is type(b) and a == b for b in self.values], dtype=bool)
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[key] = hit
        return hit
