"""A real-time world's live tutor: the latest input of a WebSocket or the UI, and what it means in each mode.

The input is kept as it came (checked by the world first) under a lock of its own, so a WebSocket never
waits for a long operation on the world. It counts as idle once it is :data:`IDLE_AFTER_S` old: a
dropped connection never means "full speed for ever". In ``demonstration`` mode the input, even with the
controls at rest, is the tutor's action; in ``autonomy`` the controls at rest are an idle tutor (the
learners act) and any touch is a correction, given for every control.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Hashable, Mapping

IDLE_AFTER_S = 0.5


class LiveTutor:
    """The latest live input of one world."""

    def __init__(self, rest: Mapping[str, Hashable]) -> None:
        self.rest = dict(rest)
        self._lock = threading.Lock()
        self._input: dict[str, Hashable | None] | None = None
        self._at = -1e9

    def give(self, checked: dict[str, Hashable | None] | None) -> None:
        """The tutor's controls now (already checked by the world; ``None``: hands off)."""
        with self._lock:
            self._input = checked
            self._at = time.monotonic()

    def latest(self) -> dict[str, Hashable | None] | None:
        """The input if it is fresh (``None``: none, or older than :data:`IDLE_AFTER_S`)."""
        with self._lock:
            live, at = self._input, self._at
        if live is None or time.monotonic() - at > IDLE_AFTER_S:
            return None
        return live

    def action(self, mode: str) -> dict[str, Hashable | None] | None:
        """The tutor's action for a decision in ``mode`` (``None``: idle)."""
        live = self.latest()
        if live is None:
            return None
        at_rest = all(v is None or v == self.rest[n] for n, v in live.items())
        if mode == "autonomy" and at_rest:
            return None
        # Demonstration: the input is the tutor's action even at rest; a correction gives every control.
        return {n: self.rest[n] if v is None else v for n, v in live.items()}
