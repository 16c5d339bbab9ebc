"""A world's teaching over time, minute by minute of its own time: what the UI's charts draw.

Each recorded decision adds to its minute (``step / rate / 60``): how many decisions were taken in each
mode, how many a tutor demonstrated or corrected, what the kind's tally gained (boxes) in each mode, and
the learners' agents at the end of it. It is kept in memory for the last :data:`MINUTES` minutes since
the server started (the record itself is in the store); used under its world's lock.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

from ..worlds.step import Step

MINUTES = 120


class History:
    """Per-minute sums of one world's decisions (see the module docstring)."""

    def __init__(self) -> None:
        self.minutes: OrderedDict[int, dict[str, Any]] = OrderedDict()
        self._tally: dict[str, int] | None = None

    def add(self, step: Step, rate: float, agents: dict[str, int]) -> None:
        minute = int(step.step / rate // 60)
        m = self.minutes.get(minute)
        if m is None:
            m = self.minutes[minute] = {"decisions": {}, "demonstrated": 0, "corrected": 0, "gained": {}, "agents": {}}
            while len(self.minutes) > MINUTES:
                self.minutes.popitem(last=False)
        mode = step.mode
        m["decisions"][mode] = m["decisions"].get(mode, 0) + 1
        if step.tutored:
            m["demonstrated" if mode == "demonstration" else "corrected"] += 1
        tally = step.tally
        if self._tally is not None:
            for k, v in tally.items():
                gained = v - self._tally.get(k, v)
                if gained > 0:  # a reset sets the tally back: nothing gained there
                    per_mode = m["gained"].setdefault(k, {})
                    per_mode[mode] = per_mode.get(mode, 0) + gained
        self._tally = dict(tally)
        m["agents"] = dict(agents)

    def reset(self) -> None:
        """The world was reset: its tally starts again (no gain is counted across it)."""
        self._tally = None

    def rows(self) -> list[dict[str, Any]]:
        """Every minute kept, oldest first, with its number."""
        return [{"minute": k, **v} for k, v in self.minutes.items()]
