"""The one interface through which a world reaches its learners, in this process or on devices.

A world holds a :class:`Team`: its learners by name, read through the :class:`Learner` protocol (what the
server reads of a learner: its agents, its last decision, what it would propose, its snapshot), and
stepped together, one decision of every learner per step, in two phases:

1. :meth:`Team.ask` starts the decision on the observations and the tutor's actions, under the world's
   lock (the world must not change while they are read);
2. :meth:`Asked.wait` waits for the answers, *outside* the world's lock: a learner on a device on a
   broker answers a round trip later, and meanwhile the world can be read, drawn and commanded;
3. :meth:`Asked.applied`, under the lock again, gives the actions that the step applies.

:class:`LocalTeam` (in-process :class:`alex.Alex` instances) decides at once in ``ask``; its ``wait``
has nothing to wait for. :class:`app.worlds.device_team.DeviceTeam` publishes in ``wait`` and waits for the
devices there, within its deadline.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

from alex import Alex


@runtime_checkable
class Learner(Protocol):
    """What the server reads of a learner (an :class:`alex.Alex` is one; so is a device's copy)."""

    @property
    def action_space(self) -> Any: ...

    @property
    def signals(self) -> Sequence[str]: ...

    @property
    def agents(self) -> Sequence[Any]: ...

    @property
    def agent_count(self) -> int: ...

    @property
    def last_decision(self) -> Any: ...

    @property
    def learn_in_autonomy(self) -> bool: ...

    def domain(self, signal: str) -> tuple[float, float]: ...

    def propose(self, x: Mapping[str, float], guess: bool = True) -> Hashable | None: ...

    def to_dict(self) -> dict[str, Any]: ...

    def clone(self) -> Alex: ...

    def clone_state(self) -> Alex: ...


class Asked(abc.ABC):
    """A decision under way: the observations and the tutor's actions it was asked on."""

    def __init__(self, observations: Mapping[str, float], tutor: Mapping[str, Hashable | None],
                 last: Mapping[str, Hashable | None]) -> None:
        self.observations = dict(observations)
        self.tutor = dict(tutor)
        #: The actions applied at the step before (a learner that does not answer keeps its own); the
        #: world's own mapping, which it replaces at each step rather than changes.
        self.last = last

    #: Whether :meth:`wait` may block (the world's owner then lets go of its lock meanwhile).
    waits: bool = False
    #: Whether the learners were told their joint proposal was no command the tutor gave, and followed the
    #: nearest demonstrated situation instead (a replay must tell them again).
    followed: bool = False

    def wait(self) -> None:  # noqa: B027 (a decision taken at once has nothing to wait for)
        """Wait for the answers (outside the world's lock)."""

    @abc.abstractmethod
    def applied(self) -> dict[str, Hashable | None]:
        """The actions of the step, per learner (under the world's lock)."""


class Team(abc.ABC):
    """A world's learners (see the module docstring)."""

    #: ``True`` for learners that decide elsewhere (devices): their status is part of the world's state.
    remote: bool = False

    @property
    @abc.abstractmethod
    def learners(self) -> Mapping[str, Learner]:
        """The learners by name, to read."""

    @abc.abstractmethod
    def ask(self, observations: Mapping[str, float], tutor: Mapping[str, Hashable | None],
            last: Mapping[str, Hashable | None],
            judge: Callable[[Mapping[str, Hashable | None]], bool] | None = None) -> Asked:
        """Start one decision of every learner (under the world's lock). ``judge``: with the tutor idle, whether
        the learners' joint proposal is a command the tutor gave; if it is not, or a learner knows nothing of
        the situation (it would guess), each is told so and follows the nearest demonstrated situation
        (:meth:`alex.Alex.step`'s ``follow``)."""

    @abc.abstractmethod
    def put(self, name: str, learner: Alex) -> None:
        """``learner`` in place of the learner ``name``."""

    def status(self) -> dict[str, Any] | None:
        """What the world's state says of where its learners are (``None``: in this process)."""
        return None

    def close(self) -> None:  # noqa: B027 (learners in this process have nothing to close)
        """The world is gone or the server stops."""


class _Decided(Asked):
    def __init__(self, applied: dict[str, Hashable | None], *args: Any) -> None:
        super().__init__(*args)
        self._applied = applied

    def applied(self) -> dict[str, Hashable | None]:
        return self._applied


class LocalTeam(Team):
    """In-process learners: each :class:`alex.Alex` takes its decision cycle in :meth:`ask`."""

    def __init__(self, learners: Mapping[str, Alex]) -> None:
        self._learners = dict(learners)

    @property
    def learners(self) -> dict[str, Alex]:
        return self._learners

    def ask(self, observations: Mapping[str, float], tutor: Mapping[str, Hashable | None],
            last: Mapping[str, Hashable | None],
            judge: Callable[[Mapping[str, Hashable | None]], bool] | None = None) -> Asked:
        follow = False
        if judge is not None and all(tutor.get(n) is None for n in self._learners):
            # What each would do where it knows (a valid or validable agent): if one does not know, or the
            # pair is no command the tutor gave, all are told to follow the nearest demonstrated situation.
            known = {name: learner.propose(observations, guess=False) for name, learner in self._learners.items()}
            follow = any(a is None for a in known.values()) or not judge(known)
        applied = {name: learner.step(observations, tutor.get(name), follow=follow)
                   for name, learner in self._learners.items()}
        decided = _Decided(applied, observations, tutor, last)
        decided.followed = follow
        return decided

    def put(self, name: str, learner: Alex) -> None:
        self._learners[name] = learner
