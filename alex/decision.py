"""The record of one decision cycle, for inspection: what was applied, where it came from, what changed.

A learner keeps the last one (:attr:`alex.Alex.last_decision`); the teaching UI marks the agents valid,
validable or set aside from it, the experiments find the agents created. It is built at every step, so
the id lists are kept as arrays and turned into tuples only when read.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from .feedback import Feedback

#: Where the applied action came from.
SOURCES = ("tutor", "doubted", "valid", "validable", "guess", "maintain", "none")


class Decision:
    """What happened in one decision cycle (ids are Context agent ids). Read-only.

    ``source`` is one of :data:`SOURCES`: the tutor's action (``doubted``: applied, but taken for a
    slip of the tutor and learnt from only by the memory, see ``Alex``'s ``doubt``), a valid or a
    validable agent's proposal, a guess (no agent valid or validable, the tutor idle: what the tutor did in
    the nearest demonstrated situation, acted out by the nearest agent of that action if there is one), the
    last action kept (``maintain``), or nothing at all yet (``none``). ``selected`` is the proposing (or
    guessing) agent, ``valid`` and ``validable`` the agents valid or only validable for the
    situation, ``created`` the agent created, ``extended`` the previous step's agent grown to include the
    situation instead, ``destroyed`` the agents that destroyed themselves (or merged into a grown
    neighbour), ``set_aside`` the agents that could not guess here because their guesses kept leading
    back (:mod:`alex.stalls`; they still act where valid or validable).
    """

    __slots__ = ("_step", "_action", "_tutor_action", "_feedback", "_source", "_selected", "_created",
                 "_extended", "_destroyed", "_set_aside", "_ids", "_mask", "_valid", "_validable")

    FIELDS = ("step", "action", "tutor_action", "feedback", "source", "selected", "valid", "validable", "created",
              "extended", "destroyed", "set_aside")

    def __init__(self, step: int, action: Hashable | None, tutor_action: Hashable | None, feedback: Feedback,
                 source: str, selected: int | None = None, valid: tuple[int, ...] | None = None,
                 validable: tuple[int, ...] | None = None, created: int | None = None, extended: int | None = None,
                 destroyed: tuple[int, ...] = (), set_aside: tuple[int, ...] | list[int] = (), *,
                 candidates: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """``candidates``: the ids of the validable agents and which of them are valid, read lazily in
        place of ``valid`` and ``validable``."""
        self._step, self._action, self._tutor_action, self._feedback = step, action, tutor_action, feedback
        self._source, self._selected, self._created, self._extended = source, selected, created, extended
        self._destroyed, self._set_aside = tuple(destroyed), tuple(set_aside)
        self._ids, self._mask = candidates if candidates is not None else (None, None)
        self._valid = tuple(valid) if valid is not None else (None if candidates is not None else ())
        self._validable = tuple(validable) if validable is not None else (None if candidates is not None else ())

    step = property(lambda self: self._step)
    action = property(lambda self: self._action)
    tutor_action = property(lambda self: self._tutor_action)
    feedback = property(lambda self: self._feedback)
    source = property(lambda self: self._source)
    selected = property(lambda self: self._selected)
    created = property(lambda self: self._created)
    extended = property(lambda self: self._extended)
    destroyed = property(lambda self: self._destroyed)
    set_aside = property(lambda self: self._set_aside)

    @property
    def valid(self) -> tuple[int, ...]:
        if self._valid is None:
            self._valid = tuple(self._ids[self._mask].tolist())
        return self._valid

    @property
    def validable(self) -> tuple[int, ...]:
        """The agents only validable (not valid)."""
        if self._validable is None:
            self._validable = tuple(self._ids[~self._mask].tolist())
        return self._validable

    def _astuple(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f) for f in self.FIELDS)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Decision):
            return NotImplemented
        return self._astuple() == other._astuple()

    def __hash__(self) -> int:
        return hash(self._astuple())

    def __repr__(self) -> str:
        return "Decision(" + ", ".join(f"{f}={getattr(self, f)!r}" for f in self.FIELDS) + ")"
