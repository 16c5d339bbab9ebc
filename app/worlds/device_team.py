"""A world whose learners are devices on an MQTT broker (``alex-device`` processes), run by the server.

The world's owner is still the only one that drives it; what changes is where its learners decide.
At each decision the world publishes its observations as one sensor's reading and a cue per learner
through a :class:`devices.link.Link`, and takes the devices' decisions (a learner whose decision is
later than :data:`DEADLINE_S` keeps its last command for that step; :meth:`DeviceTeam.status` counts
it). Everything the server reads from a learner (its agents for the panel and the policy map, what it
would propose, its snapshot) comes from a :class:`DeviceLearner`: a copy of the device's own snapshot,
which the device publishes (retained) at most once a second while it learns, so what the UI shows is
at most about a second old. What the server changes in a learner (forget, replay, discard, a snapshot
PUT) is built here and sent whole to the device (``load``); the device saves it in its own file.

By default the server starts the devices itself, one process per learner with its snapshot file in
``<database>-devices/<world>/`` (a device still online from a server that was killed is taken back
rather than started twice); with ``spawn=False`` they are the user's (``alex-device --world ID
--effector NAME``, on any machine that reaches the broker) and the world waits for them.
"""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import time
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from alex import Alex
from devices import processes
from devices.device import decision_from
from devices.link import DEADLINE_S, Link
from devices.topics import Broker

from .learners import Asked, Team

log = logging.getLogger(__name__)

#: How long a world waits for devices it started to say they are online.
ONLINE_TIMEOUT_S = 30.0


class DeviceLearner:
    """One learner of a device world, as the server reads it (a :class:`app.worlds.learners.Learner`): the
    device's latest snapshot for what it holds, the device's latest decision for what it just did.

    It does not step: its world's :class:`DeviceTeam` does, through the broker.
    """

    def __init__(self, team: DeviceTeam, name: str, mirror: Alex) -> None:
        self._team, self._name, self._mirror = team, name, mirror
        self._payload: bytes | None = None
        #: The agents after the device's last decision, and its learner's steps then: a snapshot that
        #: comes later may have been published before that decision.
        self._count: int | None = None
        self._decided = 0
        self.last_decision: Any = None

    @property
    def mirror(self) -> Alex:
        """The device's learner as it last published it (rebuilt when a new snapshot came)."""
        payload = self._team.link.agents.get(self._name)
        if payload is not None and payload is not self._payload:
            self._payload = payload
            try:
                snap = json.loads(payload)
                self._mirror = Alex.from_dict(snap)
                if snap.get("steps", 0) >= self._decided:  # as new as the last decision: its count holds
                    self._count = None
            except (ValueError, KeyError, TypeError) as e:
                log.warning("device %s/%s sent a snapshot that does not load: %s", self._team.world, self._name, e)
        return self._mirror

    def adopt(self, learner: Alex) -> None:
        """The server has just sent ``learner`` to the device: show it until the device's own comes."""
        self._mirror, self._count, self._decided, self.last_decision = learner, None, 0, None
        self._payload = self._team.link.agents.get(self._name)

    def decided(self, message: Mapping[str, Any] | None) -> None:
        """The device's decision message of the last step (``None``: it was late)."""
        if message is None:
            self.last_decision = None
            return
        self._count = int(message.get("agents", 0))
        fields = message.get("decision")
        try:
            self.last_decision = decision_from(fields) if fields else None
        except (KeyError, ValueError, TypeError):
            self.last_decision = None
        if self.last_decision is not None:
            self._decided = self.last_decision.step + 1

    @property
    def agent_count(self) -> int:
        """After a decision, the device's own count (no snapshot to rebuild); else the copy's."""
        if self._count is not None:
            return self._count
        return self.mirror.agent_count

    # What the copy answers (the Learner protocol).
    @property
    def action_space(self) -> Any:
        return self.mirror.action_space

    @property
    def signals(self) -> tuple[str, ...]:
        return self.mirror.signals

    @property
    def agents(self) -> Sequence[Any]:
        return self.mirror.agents

    @property
    def learn_in_autonomy(self) -> bool:
        return self.mirror.learn_in_autonomy

    def domain(self, signal: str) -> tuple[float, float]:
        return self.mirror.domain(signal)

    def propose(self, x: Mapping[str, float], guess: bool = True) -> Hashable | None:
        return self.mirror.propose(x, guess=guess)

    def to_dict(self) -> dict[str, Any]:
        return self.mirror.to_dict()

    def clone(self) -> Alex:
        """A fresh learner with the same parameters (in this process: what a forget or a replay builds)."""
        return self.mirror.clone()

    def clone_state(self) -> Alex:
        return self.mirror.clone_state()

    def __repr__(self) -> str:
        return f"DeviceLearner({self._team.world}/{self._name}, {self.agent_count} agents)"


class _Exchange(Asked):
    """A decision of a device world: published and waited for in :meth:`wait`, outside the world's lock."""

    waits = True

    def __init__(self, team: DeviceTeam, judge: Callable[[Mapping[str, Hashable | None]], bool] | None,
                 *args: Any) -> None:
        super().__init__(*args)
        self._team, self._judge = team, judge
        self._answers: dict[str, Any] | None = None

    def wait(self) -> None:
        if self._judge is not None and all(self.tutor.get(n) is None for n in self._team.learners):
            # As in-process learners are (LocalTeam.ask): what each device knows to do first, then the
            # decision, told to follow if one knows nothing here (or is late) or the pair was never shown.
            known = self._team.known(self.observations)
            self.followed = any(a is None for a in known.values()) or not self._judge(known)
        self._answers = self._team.exchange(self.observations, self.tutor, self.followed)

    def applied(self) -> dict[str, Hashable | None]:
        if self._answers is None:  # every caller waits first (World.decide, the owner's tick): never under the lock
            raise RuntimeError("a device decision's answers are read before they were waited for")
        out: dict[str, Hashable | None] = {}
        for name, learner in self._team.learners.items():
            m = self._answers[name]
            learner.decided(m)
            out[name] = self.last.get(name) if m is None else m.get("action")
        return out


def online(status: Mapping[str, Mapping[str, Any]], learners: Iterable[str], connected: bool) -> dict[str, bool]:
    """Per learner, whether its device is online as far as the server knows: its last status said so and
    the server is connected to the broker now (away from it, the last status it heard is not news, and
    its decisions are late: a device is not online for a server that cannot reach it)."""
    return {n: connected and status.get(n, {}).get("online") is True for n in learners}


class DeviceTeam(Team):
    """A world's learners on devices: its link to them, and the device processes it started (see the module)."""

    remote = True

    def __init__(self, broker: Broker, world: str, learners: Mapping[str, Alex], folder: Path | None,
                 spawn: bool = True, sensor: str = "sensors", deadline: float = DEADLINE_S) -> None:
        self.broker, self.world, self.sensor = broker, world, sensor
        self.folder = folder
        self.spawn = spawn
        self.link = Link(broker, world, list(learners), deadline=deadline, client_id=f"alex-server-{world}")
        self._learners = {n: DeviceLearner(self, n, a) for n, a in learners.items()}
        self.procs: dict[str, subprocess.Popen] = {}
        #: Devices found online when it started (left by a server that was killed), stopped with the others.
        self.adopted: set[str] = set()
        self._templates = dict(learners)

    @property
    def learners(self) -> dict[str, DeviceLearner]:
        return self._learners

    def start(self) -> DeviceTeam:
        """Connect, start the devices (``spawn``), and wait until they are online (``ConnectionError`` /
        ``TimeoutError`` saying what is missing; nothing is left running then)."""
        self.link.start()
        try:
            if self.spawn:
                assert self.folder is not None
                self.folder.mkdir(parents=True, exist_ok=True)
                running = self._running()
                for name, learner in self._templates.items():
                    if name in running:
                        continue  # still there from a server that was killed: it is ours again
                    # A new learner: the device starts from the world's own, exactly.
                    self.procs[name] = processes.start(self.broker, self.world, name, self.folder / f"{name}.json",
                                                       learner, "--sensor", self.sensor, "--agents-every", "1")
                self.adopted = running
                self.link.wait_online(ONLINE_TIMEOUT_S, check=lambda: processes.check_alive(self.procs))
        except BaseException:
            self.close()
            raise
        return self

    def _running(self, wait_s: float = 0.5) -> set[str]:
        """The learners whose device is online already (the broker's retained status says so)."""
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and len(self.link.status) < len(self.learners):
            time.sleep(0.02)
        return {n for n in self.learners if self.link.status.get(n, {}).get("online") is True}

    def ask(self, observations: Mapping[str, float], tutor: Mapping[str, Hashable | None],
            last: Mapping[str, Hashable | None],
            judge: Callable[[Mapping[str, Hashable | None]], bool] | None = None) -> Asked:
        # Judged outside the world's lock, in the exchange: one more round trip, where a joint command is judged.
        return _Exchange(self, judge, observations, tutor, last)

    def known(self, obs: Mapping[str, float]) -> dict[str, Hashable | None]:
        """What each device knows to do (``guess=False``), learning nothing; ``None`` for a late one."""
        out = self.link.ask({self.sensor: obs}, guess=False)
        return {n: None if m is None else m.get("proposal") for n, m in out.items()}

    def exchange(self, obs: Mapping[str, float], tutor: Mapping[str, Hashable | None],
                 follow: bool = False) -> dict[str, Any]:
        """One lock-step through the broker: each device's decision message, ``None`` for a late one."""
        return self.link.decide({self.sensor: obs}, {n: tutor.get(n) for n in self.learners}, follow=follow)

    def put(self, name: str, learner: Alex) -> None:
        """Send ``learner`` whole to its device (it replaces the device's and is saved there)."""
        self.link.command(name, "load", snapshot=learner.to_dict())
        self.learners[name].adopt(learner)

    def status(self) -> dict[str, Any]:
        """What the world's state says of its devices."""
        connected = self.link.client.is_connected()
        return {"broker": self.broker.url(), "world": self.world, "deadline_s": self.link.deadline,
                "late": dict(self.link.late), "offline_steps": self.link.offline_steps,
                "online": online(self.link.status, self.learners, connected), "connected": connected}

    def close(self, remove: bool = False) -> None:
        """Stop the devices it started (each saves its snapshot), disconnect; ``remove`` deletes their files."""
        processes.stop(self.link, self.procs, tuple(self.adopted))
        self.procs.clear()
        self.link.close()
        if remove and self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)
