"""A world whose learners are devices on an MQTT broker (``alex-device`` processes), run by the server.

The world's owner is still the only one that drives it; what changes is where its learners decide.
At each decision the world publishes its observations as one sensor's reading and a cue per learner
through a :class:`devices.link.Link`, and takes the devices' decisions (a learner whose decision is
later than :data:`DEADLINE_S` keeps its last command for that step; :meth:`DeviceWiring.status` counts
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
from collections.abc import Hashable, Iterable, Mapping
from pathlib import Path
from typing import Any

from alex import Alex
from devices import processes
from devices.device import decision_from
from devices.link import Link
from devices.topics import Broker

log = logging.getLogger(__name__)

#: A decision later than this keeps the last command; a real-time world waits at most half its
#: decision period (the arena decides every 0.25 s, the Mountain Car every 0.05 s).
DEADLINE_S = 0.2
#: A world stepped by hand (REST) has no period to keep: it waits longer for a decision.
STEPPED_DEADLINE_S = 2.0
#: How long a world waits for devices it started to say they are online.
ONLINE_TIMEOUT_S = 30.0


class DeviceLearner:
    """One learner of a device world, as the server sees it: the device's latest snapshot for reading.

    Attribute reads that :class:`alex.Alex` answers (``agents``, ``propose``, ``to_dict``, ``signals``,
    ``domain``, the parameters...) go to that copy; :attr:`last_decision` and :attr:`agent_count` come
    from the device's latest decision. It does not step: the world's :class:`DeviceWiring` does.
    """

    def __init__(self, wiring: DeviceWiring, name: str, mirror: Alex) -> None:
        self._wiring, self._name, self._mirror = wiring, name, mirror
        self._payload: bytes | None = None
        #: The agents after the device's last decision, and its learner's steps then: a snapshot that
        #: comes later may have been published before that decision.
        self._count: int | None = None
        self._decided = 0
        self.last_decision = None
        self.tutor_needed = False

    @property
    def mirror(self) -> Alex:
        """The device's learner as it last published it (rebuilt when a new snapshot came)."""
        payload = self._wiring.link.agents.get(self._name)
        if payload is not None and payload is not self._payload:
            self._payload = payload
            try:
                snap = json.loads(payload)
                self._mirror = Alex.from_dict(snap)
                if snap.get("steps", 0) >= self._decided:  # as new as the last decision: its count holds
                    self._count = None
            except (ValueError, KeyError, TypeError) as e:
                log.warning("device %s/%s sent a snapshot that does not load: %s", self._wiring.world, self._name, e)
        return self._mirror

    def adopt(self, learner: Alex) -> None:
        """The server has just sent ``learner`` to the device: show it until the device's own comes."""
        self._mirror, self._count, self._decided, self.last_decision = learner, None, 0, None
        self._payload = self._wiring.link.agents.get(self._name)

    def decided(self, message: Mapping[str, Any]) -> None:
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

    def step(self, observations: Mapping[str, float], tutor_action: Hashable | None = None) -> Hashable | None:
        raise TypeError(f"learner {self._name} decides on its device: its world steps it through the broker")

    def clone(self) -> Alex:
        """A fresh learner with the same parameters (in this process: what a forget or a replay builds)."""
        return self.mirror.clone()

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("_"):
            raise AttributeError(attr)
        return getattr(self.mirror, attr)

    def __repr__(self) -> str:
        return f"DeviceLearner({self._wiring.world}/{self._name}, {self.agent_count} agents)"


def online(status: Mapping[str, Mapping[str, Any]], learners: Iterable[str], connected: bool) -> dict[str, bool]:
    """Per learner, whether its device is online as far as the server knows: its last status said so and
    the server is connected to the broker now (away from it, the last status it heard is not news, and
    its decisions are late: a device is not online for a server that cannot reach it)."""
    return {n: connected and status.get(n, {}).get("online") is True for n in learners}


class DeviceWiring:
    """A world's link to its learners' devices, and the device processes it started (see the module)."""

    def __init__(self, broker: Broker, world: str, learners: Mapping[str, Alex], folder: Path | None,
                 spawn: bool = True, sensor: str = "sensors", deadline: float = DEADLINE_S) -> None:
        self.broker, self.world, self.sensor = broker, world, sensor
        self.folder = folder
        self.spawn = spawn
        self.link = Link(broker, world, list(learners), deadline=deadline, client_id=f"alex-server-{world}")
        self.learners = {n: DeviceLearner(self, n, a) for n, a in learners.items()}
        self.procs: dict[str, subprocess.Popen] = {}
        #: Devices found online when it started (left by a server that was killed), stopped with the others.
        self.adopted: set[str] = set()
        self._templates = dict(learners)

    def start(self) -> DeviceWiring:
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

    def decide(self, obs: Mapping[str, float], tutor: Mapping[str, Hashable | None],
               last: Mapping[str, Hashable | None]) -> dict[str, Hashable | None]:
        """One lock-step decision of every device; a late one keeps ``last``'s command."""
        out = self.link.decide({self.sensor: obs}, {n: tutor.get(n) for n in self.learners})
        applied: dict[str, Hashable | None] = {}
        for name, learner in self.learners.items():
            m = out[name]
            if m is None:
                applied[name] = last.get(name)
                learner.last_decision = None
            else:
                applied[name] = m.get("action")
                learner.decided(m)
        return applied

    def load(self, name: str, learner: Alex) -> None:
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
