"""A real-time world's live tutor: who holds the controls, what they hold, and what it means.

**Intent, not presence.** A page sends what its person *holds*: a pad pressed, a key down, a stick out of
its deadzone, a button. A held control at rest (a *stop* key, the car's *neutral*, a pad pressed at its
centre) is an action like any other; nothing held (``None``) is an idle tutor. So in ``autonomy`` a held
*stop* is a correction, and hands off lets the learners act; in ``demonstration`` hands off makes the
world wait (:meth:`WorldOwner.tick`): nobody at the controls teaches nothing, neither "stop" nor what
ALEX would have done.

**One tutor per world.** The first connection that holds a control becomes the world's tutor. Another
connection's input is not used (:meth:`LiveTutor.give` says so) until the tutor lets go for
:data:`RELEASE_AFTER_S`, disconnects (:meth:`LiveTutor.leave`), or the other asks to take over
(:meth:`LiveTutor.take`). The world's state says who tutors (:meth:`LiveTutor.who`), so every page can
show it.

An input counts as idle once it is :data:`IDLE_AFTER_S` old: a page keeps sending while a control is
held, and a dropped connection never means "full speed for ever". The input is kept as it came (checked
by the world first) under a lock of its own, so a WebSocket never waits for a long operation on the world.

**What the input answered.** With each input the page says which state it had drawn last and how long
ago (``seen``, ``seen_ms``), and, if its person set one, their reaction time (``reaction_ms``): the world
learns the command with the frame it answered (:mod:`app.ownership.reaction`), and :meth:`LiveTutor.who`
says the reaction time it uses for the tutor.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any

IDLE_AFTER_S = 0.5
#: How long a tutor's hands may be off before another page may take the controls without asking.
RELEASE_AFTER_S = 3.0


@dataclass(frozen=True)
class Seen:
    """What a live input answered, as its page said: the step of the last state it drew and how long it had
    been on its screen (``None``: not said, a script's input), and the reaction time its person set
    (``None``: estimated from their commands)."""

    step: int | None = None
    ms: float | None = None
    reaction_ms: float | None = None


class LiveTutor:
    """The controls of one world: the tutor holding them, and the latest input."""

    def __init__(self, rest: Mapping[str, Hashable | None], now: Callable[[], float] = time.monotonic) -> None:
        """``now``: the time it reads (its world's clock's, :meth:`app.ownership.clock.Clock.now`)."""
        self.rest = dict(rest)
        self._now = now
        self._lock = threading.Lock()
        self._input: dict[str, Hashable | None] | None = None
        self._at = -1e9
        #: The connection tutoring (``None``: nobody), what it drives with, and when it last held a control.
        self._holder: str | None = None
        self._source: str | None = None
        self._held_at = -1e9
        self._seen = Seen()
        #: The reaction time the world uses for the tutor now (ms), and whether its person set it.
        self.reaction_ms: float | None = None
        self.reaction_set = False

    def _free(self, now: float) -> bool:
        # A held input refreshes ``_held_at``: a holder silent or hands off that long holds nothing.
        return self._holder is None or now - self._held_at > RELEASE_AFTER_S

    def give(self, checked: dict[str, Hashable | None] | None, who: str = "api", source: str | None = None,
             seen: Seen | None = None) -> bool:
        """``who``'s controls now (already checked by the world; ``None``: hands off), and what its page had
        drawn (``seen``). ``True`` if it is the world's tutor and the input is used; ``False`` (nothing
        changes) if another connection holds the controls."""
        if checked is not None and all(v is None for v in checked.values()):
            checked = None  # no control held is hands off
        now = self._now()
        with self._lock:
            if self._holder != who:
                if checked is None:
                    return self._holder is None
                if not self._free(now):
                    return False
                self._holder = who
            self._input = checked
            self._at = now
            self._seen = seen or Seen()
            if checked is not None:
                self._held_at = now
                self._source = source or self._source
            return True

    def take(self, who: str) -> None:
        """``who`` takes the controls over (the other tutor's input stops counting at once)."""
        with self._lock:
            if self._holder != who:
                self._holder, self._input, self._source = who, None, None
                self._held_at = self._now()
                self.reaction_ms, self.reaction_set = None, False

    def leave(self, who: str) -> None:
        """``who`` is gone (its connection closed): if it tutored, nobody does now."""
        with self._lock:
            if self._holder == who:
                self._holder, self._input, self._source = None, None, None
                self.reaction_ms, self.reaction_set = None, False

    def who(self) -> dict[str, Any] | None:
        """Who tutors now: ``{"by": connection, "source": what it drives with, "holding": bool,
        "reaction_ms": the reaction time its commands are learnt with (``None``: none yet), "reaction_set":
        whether its person set it}``, or ``None`` once the controls are free (nobody, or hands off past
        :data:`RELEASE_AFTER_S`)."""
        now = self._now()
        with self._lock:
            if self._free(now):
                return None
            holding = self._input is not None and now - self._at <= IDLE_AFTER_S
            return {"by": self._holder, "source": self._source, "holding": holding,
                    "reaction_ms": None if self.reaction_ms is None else round(self.reaction_ms),
                    "reaction_set": self.reaction_set}

    def seen(self) -> tuple[str | None, Seen]:
        """Who holds the controls, and what its latest input answered."""
        with self._lock:
            return self._holder, self._seen

    def latest(self) -> dict[str, Hashable | None] | None:
        """The held input if it is fresh (``None``: hands off, or older than :data:`IDLE_AFTER_S`)."""
        with self._lock:
            live, at = self._input, self._at
        if live is None or self._now() - at > IDLE_AFTER_S:
            return None
        return live

    def action(self) -> dict[str, Hashable | None] | None:
        """The tutor's action for a decision (``None``: idle). Whatever is held is the action, at rest
        too; a control not held is at rest in it (a correction gives every control)."""
        live = self.latest()
        if live is None:
            return None
        return {n: self.rest[n] if live.get(n) is None else live[n] for n in self.rest}
