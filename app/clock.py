"""A real-time world's loop: its thread calls ``tick`` at the world's pace.

The period is read at every tick (the speed may change while it runs). A loop that falls more than a
period behind (a long request held the world) starts again from now instead of rushing to catch up:
a world never runs faster than its rate to make up for time it lost.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class RealTimeLoop:
    """``tick()`` every ``period()`` seconds in a thread of its own, from :meth:`start` to :meth:`stop`."""

    def __init__(self, name: str, tick: Callable[[], None], period: Callable[[], float]) -> None:
        self.name = name
        self._tick = tick
        self._period = period
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop, and wait for the tick under way to end."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _run(self) -> None:
        next_at = time.monotonic()
        while not self._stop.is_set():
            period = self._period()
            next_at += period
            self._tick()
            delay = next_at - time.monotonic()
            if delay < -period:
                next_at = time.monotonic()
            elif delay > 0:
                self._stop.wait(delay)
