"""Stalls (NOTES.md, pitfall 6): guesses that bring the learner back to where it guessed, for ever.

When no Context agent is valid or validable and the tutor is idle, the nearest agent acts
(:mod:`alex.learner`, ``autonomy="nearest"``): a guess in a situation nobody showed. A reactive policy
whose guess is wrong where the world does not answer sees the same observations again and guesses the
same again, or alternates between two guesses that undo each other: the rover spins left, then right,
then left before a box it does not hold, and would until the batteries die. The tutor would step in;
in autonomy nobody does. So the learner watches its guesses:

* a **return** is the agent about to act on a guess having acted one step ago in the same situation
  (every present signal within :attr:`StallMemory.STILL` of its observed domain), or two steps ago in
  nearly the same one (within :attr:`StallMemory.BACK`, a slow drift included) with a decision for
  another action in between: the two undid each other;
* after ``repeats`` returns of the same agent it is **set aside**: for :attr:`StallMemory.HOLD`
  decisions it takes no part in situations within :attr:`StallMemory.NEAR` of the one it was set aside
  in, and the others decide as ever (valid, validable, nearest).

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
        #: ``(step, observation vector, acting agent id or None)`` of the last two tutor-idle steps.
        self.recent: list[tuple[int, np.ndarray, int | None]] = []
        #: Agent id -> (step it was set aside, the situation then).
        self.aside: dict[int, tuple[int, np.ndarray]] = {}
        #: Agent id -> its returns in a row (agents that acted in the last two steps).
        self.returns: dict[int, int] = {}

    def set_aside(self, step: int, x: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Ids of the agents set aside for the situation ``x`` at ``step`` (changes nothing)."""
        if not self.aside:
            return np.zeros(0, dtype=np.int64)
        ids = [k for k, (t, x0) in self.aside.items() if step - t <= self.HOLD and self._near(x0, x, scale, self.NEAR)]
        return np.array(ids, dtype=np.int64)

    def oldest(self, ids: np.ndarray) -> int:
        """The position in ``ids`` (all set aside) of the agent set aside longest ago."""
        return int(np.argmin([self.aside[int(k)][0] for k in ids]))

    def record(self, step: int, x: np.ndarray, agent: int | None, action: int, guess: bool,
               scale: np.ndarray, same: Callable[[int, int], bool] = operator.eq) -> bool:
        """Agent ``agent`` (``None``: none) acted at ``step`` in ``x`` with ``action`` (an index of the
        learner's actions, -1 for none), on a ``guess`` or not; True if it is now set aside (from the
        next decision on). ``same`` tells whether two action indices are the same action."""
        back = False
        if agent is not None and self.repeats and np.isfinite(x).any():
            last = self.recent[-1] if self.recent and self.recent[-1][0] == step - 1 else None
            before = self.recent[-2] if len(self.recent) == 2 and self.recent[-2][0] == step - 2 else None
            if guess and last is not None and last[2] == agent and self._near(last[1], x, scale, self.STILL):
                back = True
            elif (before is not None and last is not None and guess and before[2] == agent
                  and last[2] is not None and not same(last[3], action) and self._near(before[1], x, scale, self.BACK)):
                back = True
        recent = {e[2] for e in self.recent[-1:]} | {agent}
        self.returns = {k: n for k, n in self.returns.items() if k in recent}
        if agent is not None:
            self.returns[agent] = self.returns.get(agent, 0) + 1 if back else 0
        self.recent = [*self.recent[-1:], (step, x.copy(), agent, action)]
        self.aside = {k: v for k, v in self.aside.items() if step - v[0] < self.HOLD}
        if agent is not None and self.repeats and self.returns[agent] >= self.repeats:
            self.aside[agent] = (step, x.copy())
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

    @staticmethod
    def _near(a: np.ndarray, b: np.ndarray, scale: np.ndarray, tol: float) -> bool:
        """Same present signals, each within ``tol`` of its domain (``a`` may predate new signals)."""
        if a.size < b.size:  # signals are only ever added, at the end: absent when ``a`` was seen
            a = np.concatenate((a, np.full(b.size - a.size, -np.inf)))
        elif a.size > b.size:
            return False
        present = np.isfinite(b)
        if not np.array_equal(np.isfinite(a), present):
            return False
        return bool((np.abs(a[present] - b[present]) <= tol * scale[present]).all())

    # -- snapshots -----------------------------------------------------------------------------------

    @staticmethod
    def _vec(x: np.ndarray) -> list[float | None]:
        return [float(v) if math.isfinite(v) else None for v in x]

    @staticmethod
    def _unvec(v: list[float | None]) -> np.ndarray:
        return np.array([-np.inf if e is None else float(e) for e in v], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {
            "recent": [[t, self._vec(x), k, a] for t, x, k, a in self.recent],
            "aside": [[k, t, self._vec(x)] for k, (t, x) in self.aside.items()],
            "returns": [[k, n] for k, n in self.returns.items()],
        }

    @classmethod
    def from_dict(cls, d: Any, repeats: int) -> StallMemory:
        """Rebuild from :meth:`to_dict`; ``ValueError`` naming what does not fit (see :meth:`check`)."""
        try:
            m = cls(repeats)
            m.recent = [(_int(t), cls._parse(x), None if k is None else _int(k), _int(a)) for t, x, k, a in d["recent"]]
            aside = [(_int(k), _int(t), cls._parse(x)) for k, t, x in d["aside"]]
            m.aside = {k: (t, x) for k, t, x in aside}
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

    def check(self, n_signals: int, steps: int, next_id: int, n_actions: int) -> None:
        """Refuse a memory that does not fit its learner (``ValueError`` naming the first misfit)."""
        if len(self.recent) > 2:
            raise ValueError("stalls: at most two recent decisions")
        vectors = [x for _, x, _, _ in self.recent] + [x for _, x in self.aside.values()]
        if any(x.size > n_signals for x in vectors):
            raise ValueError(f"stalls: an observation vector must have at most {n_signals} entries")
        if any(not 0 <= t < steps for t, _, _, _ in self.recent) or any(not 0 <= t < steps for t, _ in self.aside.values()):
            raise ValueError(f"stalls: a step must be in [0, {steps})")
        ids = [k for _, _, k, _ in self.recent if k is not None] + list(self.aside) + list(self.returns)
        if any(not 0 <= k < next_id for k in ids):
            raise ValueError(f"stalls: an agent id must be in [0, {next_id})")
        if any(not -1 <= a < n_actions for _, _, _, a in self.recent):
            raise ValueError(f"stalls: an action index must be in [-1, {n_actions})")
        if any(n < 0 for n in self.returns.values()):
            raise ValueError("stalls: a count of returns must not be negative")


def _int(v: Any) -> int:
    """A JSON integer (not a bool, not a float), else ``ValueError``."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{v!r} is not an integer")
    return v
