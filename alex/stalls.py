"""Stalls: guesses that bring the learner back to where it guessed, for ever.

When no Context agent is valid or validable and the tutor is idle, the learner guesses (``autonomy="guess"``:
it does what the tutor did in the nearest demonstrated situation, :func:`alex.proposal.follow`; without a
memory the nearest agents vote, :func:`alex.proposal.guess`): a guess in a situation nobody showed. A reactive policy
whose guess is wrong where the world does not answer sees the same observations again and guesses the
same again, or alternates between two guesses that undo each other: the rover spins left, then right,
then left before a box it does not hold, and would until the batteries die. The tutor would step in;
in autonomy nobody does. So the learner watches its guesses:

A guess is known here by what it followed (a key): the demonstrated situation it did as the tutor did in
(``-(row + 1)`` of the learner's memory, :func:`alex.proposal.follow`), else the agent that guessed.

* a **return** is the agent about to act on a guess having acted one step ago in the same situation
  (every present signal within :attr:`StallMemory.STILL` of its observed domain), or two steps ago in
  nearly the same one (within :attr:`StallMemory.BACK`, a slow drift included) with a decision for
  another action in between: the two undid each other;
* after ``repeats`` returns of the same agent it is **set aside**: for :attr:`StallMemory.HOLD`
  decisions it takes no part in situations within :attr:`StallMemory.NEAR` of the one it was set aside
  in, and the others decide as ever (valid, validable, guess).

Only guesses are watched. A valid agent acts as the tutor showed, and observations can stand still for
good reasons: a box held between the whiskers looks the same while the rover circles in search of the
blue area as a box pinned in a corner does (watching valid decisions too cost the rover 5% of its boxes
over 20 seeds). Nothing is learned from a stall: no range and no confidence changes (growth without a
tutor to confirm made the learnt behaviour drift, pitfall 5). The tutor's action clears the memory: it
shows what to do. With no signal present nothing is judged.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from .actions import is_number


class Seen:
    """A situation the memory keeps: its step, observation vector (``-inf`` = absent), and the agent that
    acted there with its action index (``None`` and -1 for none). The vector is kept, not copied.

    ``cols`` and ``values`` (the present columns and their values, as lists) may be given with it: the
    learner has them, and comparing a handful of values in Python is cheaper than in numpy.
    """

    __slots__ = ("step", "x", "agent", "action", "_key", "_cols", "_values")

    def __init__(self, step: int, x: np.ndarray, agent: int | None = None, action: int = -1,
                 key: bytes | None = None, cols: list[int] | None = None, values: list[float] | None = None) -> None:
        self.step, self.x, self.agent, self.action = step, x, agent, action
        #: Which signals are present (bytes of the boolean mask), if known.
        self._key = key
        self._cols, self._values = cols, values

    @property
    def key(self) -> bytes:
        if self._key is None:
            self._key = np.isfinite(self.x).tobytes()
        return self._key

    @property
    def cols(self) -> list[int]:
        if self._cols is None:
            self._cols = np.flatnonzero(np.isfinite(self.x)).tolist()
        return self._cols

    @property
    def values(self) -> list[float]:
        if self._values is None:
            self._values = self.x[self.cols].tolist()
        return self._values

    def near(self, other: Seen, scale: list[float], tol: float) -> bool:
        """The same present signals as ``other`` (which may have signals added since), each within
        ``tol`` of its domain (``scale``: each column's domain width)."""
        a, b = self, other
        if a.x.size != b.x.size:
            if a.x.size > b.x.size:
                return False
            # Signals are only ever added, at the end: they were absent when ``a`` was seen.
            a = Seen(a.step, np.concatenate((a.x, np.full(b.x.size - a.x.size, -np.inf))))
        if a.key != b.key:
            return False
        cols = a.cols
        theirs = b.values if cols == b.cols else [dict(zip(b.cols, b.values))[c] for c in cols]  # same signals
        for c, p, q in zip(cols, a.values, theirs):
            if abs(p - q) > tol * scale[c]:
                return False
        return True


class StallMemory:
    """The last two tutor-idle decisions and the agents set aside (see the module docstring)."""

    #: Same situation, one step later (fraction of each signal's observed domain): the world did not move.
    STILL = 0.01
    #: Nearly the same situation two steps later, another action in between: the two undid each other.
    #: Wide enough for the drift of a human-like tutor's uneven spins (about 3% of a domain per cycle).
    BACK = 0.08
    #: How far from where it was set aside an agent stays set aside.
    NEAR = 0.15
    #: For how many decisions an agent stays set aside.
    HOLD = 40

    def __init__(self, repeats: int = 2) -> None:
        self.repeats = repeats
        #: The last two tutor-idle decisions.
        self.recent: list[Seen] = []
        #: Agent id -> the situation it was set aside in (and when).
        self.aside: dict[int, Seen] = {}
        #: Agent id -> its returns in a row (agents that acted in the last two steps).
        self.returns: dict[int, int] = {}

    def set_aside(self, step: int, x: np.ndarray | Seen, scale: np.ndarray) -> list[int]:
        """Ids of the agents set aside for the situation ``x`` at ``step`` (changes nothing)."""
        if not self.aside:
            return []
        now = x if isinstance(x, Seen) else Seen(step, x)
        sc = scale.tolist()
        return [k for k, then in self.aside.items() if step - then.step <= self.HOLD and then.near(now, sc, self.NEAR)]

    def oldest(self, ids: np.ndarray) -> int:
        """The position in ``ids`` (all set aside) of the agent set aside longest ago."""
        return int(np.argmin([self.aside[int(k)].step for k in ids]))

    def record(self, step: int, x: np.ndarray | Seen, agent: int | None, action: int, guess: bool,
               scale: np.ndarray, same: Callable[[int, int], bool] = operator.eq) -> bool:
        """Agent ``agent`` (``None``: none) acted at ``step`` in ``x`` with ``action`` (an index of the
        learner's actions, -1 for none), on a ``guess`` or not; True if it is now set aside (from the
        next decision on). ``same`` tells whether two action indices are the same action. A vector is
        copied; a :class:`Seen` is kept (and given ``step``, ``agent`` and ``action``)."""
        if isinstance(x, Seen):
            now = x
            now.step, now.agent, now.action = step, agent, action
        else:
            now = Seen(step, x.copy(), agent, action)
        recent = self.recent
        last = recent[-1] if recent and recent[-1].step == step - 1 else None
        back = False
        if guess and agent is not None and self.repeats and last is not None and b"\x01" in now.key:
            before = recent[-2] if len(recent) == 2 and recent[-2].step == step - 2 else None
            sc = scale.tolist()
            if last.agent == agent and last.near(now, sc, self.STILL):
                back = True
            elif (before is not None and before.agent == agent and last.agent is not None
                  and not same(last.action, action) and before.near(now, sc, self.BACK)):
                back = True
        if self.returns:
            prev = recent[-1].agent if recent else None
            self.returns = {k: n for k, n in self.returns.items() if k == prev or k == agent}
        if agent is not None:
            self.returns[agent] = self.returns.get(agent, 0) + 1 if back else 0
        self.recent = [*recent[-1:], now]
        if self.aside:
            self.aside = {k: v for k, v in self.aside.items() if step - v.step < self.HOLD}
        if agent is not None and self.repeats and self.returns[agent] >= self.repeats:
            self.aside[agent] = now
            self.returns[agent] = 0
            return True
        return False

    def clear(self) -> None:
        """Forget everything (the tutor acted)."""
        self.recent, self.aside, self.returns = [], {}, {}

    def forget(self, ids: tuple[int, ...]) -> None:
        """Agents destroyed: drop them."""
        for k in ids:
            self.aside.pop(k, None)

    # -- snapshots -----------------------------------------------------------------------------------

    @staticmethod
    def _vec(x: np.ndarray) -> list[float | None]:
        return [float(v) if math.isfinite(v) else None for v in x]

    @staticmethod
    def _unvec(v: list[float | None]) -> np.ndarray:
        return np.array([-np.inf if e is None else float(e) for e in v], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {
            "recent": [[e.step, self._vec(e.x), e.agent, e.action] for e in self.recent],
            "aside": [[k, e.step, self._vec(e.x)] for k, e in self.aside.items()],
            "returns": [[k, n] for k, n in self.returns.items()],
        }

    @classmethod
    def from_dict(cls, d: Any, repeats: int) -> StallMemory:
        """Rebuild from :meth:`to_dict`; ``ValueError`` naming what does not fit (see :meth:`check`)."""
        try:
            m = cls(repeats)
            m.recent = [Seen(_int(t), cls._parse(x), None if k is None else _int(k), _int(a)) for t, x, k, a in d["recent"]]
            aside = [(_int(k), _int(t), cls._parse(x)) for k, t, x in d["aside"]]
            m.aside = {k: Seen(t, x) for k, t, x in aside}
            returns = [(_int(k), _int(n)) for k, n in d["returns"]]
            m.returns = dict(returns)
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"stalls: not a stall memory ({type(e).__name__}: {e})") from None
        if len(m.aside) != len(aside) or len(m.returns) != len(returns):
            raise ValueError("stalls: an agent is listed twice")
        return m

    @staticmethod
    def _parse(v: Any) -> np.ndarray:
        if not isinstance(v, list) or not all(e is None or (is_number(e) and math.isfinite(e)) for e in v):
            raise ValueError("an observation vector must be a list of finite numbers or null")
        return StallMemory._unvec(v)

    def check(self, n_signals: int, steps: int, next_id: int, n_actions: int, points: int = 0) -> None:
        """Refuse a memory that does not fit its learner (``ValueError`` naming the first misfit);
        ``points``: how many demonstrated situations its memory keeps (a guess that followed one is known
        here by ``-(row + 1)``)."""
        if len(self.recent) > 2:
            raise ValueError("stalls: at most two recent decisions")
        seen = [*self.recent, *self.aside.values()]
        if any(e.x.size > n_signals for e in seen):
            raise ValueError(f"stalls: an observation vector must have at most {n_signals} entries")
        if any(not 0 <= e.step < steps for e in seen):
            raise ValueError(f"stalls: a step must be in [0, {steps})")
        ids = [e.agent for e in self.recent if e.agent is not None] + list(self.aside) + list(self.returns)
        if any(not -points <= k < next_id for k in ids):
            raise ValueError(f"stalls: an agent id must be in [0, {next_id}) (a demonstrated situation's key in "
                             f"[-{points}, 0))")
        if any(not -max(points, 1) <= e.action < n_actions for e in self.recent):
            raise ValueError(f"stalls: an action index must be in [-1, {n_actions}) (a demonstrated situation's key "
                             f"in [-{points}, 0))")
        if any(n < 0 for n in self.returns.values()):
            raise ValueError("stalls: a count of returns must not be negative")


def _int(v: Any) -> int:
    """A JSON integer (not a bool, not a float), else ``ValueError``."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{v!r} is not an integer")
    return v
