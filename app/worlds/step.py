"""One decision of a world, as a typed record: made once where the step happens, read everywhere.

:meth:`app.worlds.World.decided` makes a :class:`Step` (its owner gives it its episode and records it) and
:meth:`app.worlds.World.finish` completes it with what the simulation gave (its reward, whether it ended)
when the period is over (the owner's record is completed then); the batching
(:mod:`app.ownership.batching`) and the history (:mod:`app.ownership.history`) read it; the store writes
it as JSON (:meth:`Step.to_json`) and reads it back (:meth:`Step.from_json`) for a replay, the episodes,
the API's demonstration pages and the datasets exported from it (:mod:`app.datasets`). The tutor's input
was checked once, at the edge (``World.check_tutor``), before it got here.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: How a tutor's action counts: a demonstration, or (the learners acting) a correction.
MODES = ("demonstration", "autonomy")


@dataclass(frozen=True)
class Step:
    """What happened at one decision of a world."""

    #: The world's step number (its decisions since it was created).
    step: int
    #: ``demonstration`` or ``autonomy``: how a tutor's action counted.
    mode: str
    #: What the learners observed.
    observations: dict[str, float]
    #: Per learner, the tutor's action (``None``: idle).
    tutor: dict[str, Hashable | None]
    #: Per learner, the action that drove the simulation.
    applied: dict[str, Hashable | None]
    #: Per learner, its decision's feedback (:class:`alex.Feedback`'s name, lower case; ``"none"``: it did
    #: not decide).
    feedback: dict[str, str] = field(default_factory=dict)
    #: What the kind counts as done so far (the arena's boxes).
    tally: dict[str, int] = field(default_factory=dict)
    #: The episode it belongs to (a reset or a pause ends one).
    episode: int = 0
    #: What the simulation gave for the applied actions over the decision's period (Gymnasium's reward,
    #: summed over the period's parts; the arena's boxes collected), and whether it ended the
    #: simulation's episode: by a terminal state (``terminated``: the car at its goal, the pole fallen) or
    #: by its time limit (``truncated``). Known when its period is over: until then (a real-time
    #: period under way) they are the defaults.
    reward: float = 0.0
    terminated: bool = False
    truncated: bool = False
    #: A live tutor's command is learnt with the frame it answered (:mod:`app.ownership.reaction`): that
    #: frame's step and the observations the learners learnt it with (``None``: this decision's own).
    answered: int | None = None
    learned: dict[str, float] | None = None
    #: The learners that created a Context agent at this decision (where the paper's Figure 8 marks one).
    created: tuple[str, ...] = ()
    #: The learners were told their joint proposal was no command the tutor gave and followed the nearest
    #: demonstrated situation (:meth:`app.worlds.World.judge`; a replay tells them again).
    followed: bool = False

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"a step's mode is one of {list(MODES)}, not {self.mode!r}")

    @property
    def tutored(self) -> bool:
        """Whether a tutor acted for any learner: a demonstration, or in autonomy a correction."""
        return any(a is not None for a in self.tutor.values())

    @property
    def corrected(self) -> bool:
        return self.tutored and self.mode == "autonomy"

    @property
    def taught_with(self) -> dict[str, float]:
        """The observations the learners decided and learnt on: those of the frame a live command answered,
        else this decision's (what a replay of the record gives them again)."""
        return self.observations if self.learned is None else self.learned

    def to_json(self) -> dict[str, Any]:
        """The record as the store keeps it and the API shows it."""
        return {"step": self.step, "mode": self.mode, "observations": dict(self.observations),
                "tutor": dict(self.tutor), "applied": dict(self.applied), "feedback": dict(self.feedback),
                "tally": dict(self.tally), "episode": self.episode, "reward": self.reward,
                "terminated": self.terminated, "truncated": self.truncated, "answered": self.answered,
                "learned": None if self.learned is None else dict(self.learned), "created": list(self.created),
                "followed": self.followed}

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Step:
        """A record the store kept (one from before modes, tallies, episodes, rewards or answered frames were
        kept: their defaults)."""
        return cls(step=int(d["step"]), mode=d.get("mode") or "demonstration", observations=dict(d["observations"]),
                   tutor=dict(d["tutor"]), applied=dict(d.get("applied") or {}), feedback=dict(d.get("feedback") or {}),
                   tally=dict(d.get("tally") or {}), episode=int(d.get("episode", 0)),
                   reward=float(d.get("reward") or 0.0), terminated=bool(d.get("terminated", False)),
                   truncated=bool(d.get("truncated", False)),
                   answered=None if d.get("answered") is None else int(d["answered"]),
                   learned=None if d.get("learned") is None else dict(d["learned"]),
                   created=tuple(d.get("created") or ()), followed=bool(d.get("followed", False)))
