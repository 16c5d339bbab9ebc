"""The box-collecting experiment with each wheel its own ``alex-device`` process on an MQTT broker.

``python -m sim rover --broker mqtt://HOST:PORT`` runs exactly the phases of :mod:`sim.experiments.rover`
(the same arena, tutor and seed), but the two learners are not in this process: each wheel is an
``alex-device`` (started here, or already running with ``--external-devices``), and the simulation
talks to them through a :class:`devices.link.Link` in lock-step. The arena's camera is a sensor on the
broker (``alex/<world>/obs/camera``), publishing the ``green_*`` and ``blue_*`` signals it sees and no
others.

A wheel whose decision has not arrived within the deadline (default ``devices.link.DEADLINE_S``, 0.2 s,
under one decision period) keeps its last command for that step, and the result's ``devices.late`` says
how often. With no step late, the devices take exactly the decisions the in-process learners take: readings go through JSON
unchanged, the learners have the same seeds and parameters, so the figures are the same.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from alex import Alex
from devices.link import DEADLINE_S

from ..arena import WHEELS
from . import rover
from .rover import Session, Trace, make_learners

CAMERA = "camera"
#: Round trips slower than this (median) get a hint: a broker's delayed TCP acknowledgements cost ~40 ms each.
SLOW_ROUND_TRIP_MS = 20.0


class DeviceSession(Session):
    """A :class:`Session` whose wheels decide on their devices, through ``link``."""

    def __init__(self, seed: int, tutor: str, link: Any) -> None:
        super().__init__(seed, tutor, learners={w: None for w in WHEELS})
        self.link = link
        self.held = {w: 0.0 for w in WHEELS}  # each wheel's last command, kept when its decision is late

    def _step(self, command: tuple[float, float] | None, trace: Trace | None) -> tuple[float, float]:
        mistaken = command is not None and getattr(self.tutor, "mistaken", False)
        tutor = {w: None if command is None else command[i] for i, w in enumerate(WHEELS)}
        out = self.link.decide({CAMERA: self.obs}, tutor, follow=command is None and self.follows())
        for i, w in enumerate(WHEELS):
            m = out[w]
            if m is None:
                continue  # late: the wheel keeps its last command
            self.held[w] = 0.0 if m["action"] is None else float(m["action"])
            if m.get("created") is not None and mistaken and self.wheel_mistaken(command, i):
                self.mistake_born[w].add(m["created"])
        return self._move((self.held["left"], self.held["right"]), command, trace)

    def propose(self) -> list[float | None]:
        out = self.link.ask({CAMERA: self.obs})
        return [None if out[w] is None else out[w]["proposal"] for w in WHEELS]

    def judged(self) -> bool:
        return True  # the devices are ALEX

    def known(self) -> list[float | None]:
        """Each device's answer to an ask of what it knows (a late one: ``None``, it is told to follow)."""
        out = self.link.ask({CAMERA: self.obs}, guess=False)
        return [None if out[w] is None else out[w]["proposal"] for w in WHEELS]

    def final_learners(self) -> Mapping[str, Alex]:
        """Each device's learner, from the snapshot it sends when asked."""
        return {w: Alex.from_dict(json.loads(self.link.fetch_agents(w))) for w in WHEELS}


def spawn(broker: Any, world: str, seed: int, folder: Path) -> dict[str, subprocess.Popen]:
    """One ``alex-device`` per wheel, starting from the in-process experiment's learners (same seeds and
    parameters: :func:`sim.experiments.rover.make_learners`)."""
    from devices import processes

    learners = make_learners(seed)
    return {w: processes.start(broker, world, w, folder / f"{w}.json", learners[w], "--agents-every", "0")
            for w in WHEELS}


def percentiles_ms(seconds: list[float]) -> dict[str, float | None]:
    if not seconds:
        return {"p50": None, "p99": None}
    p50, p99 = np.percentile(np.asarray(seconds) * 1000, [50, 99])
    return {"p50": round(float(p50), 3), "p99": round(float(p99), 3)}


def run(seed: int, tutor: str, supervise: float, windows: int, broker_url: str, *, world: str | None = None,
        deadline: float = DEADLINE_S, external: bool = False, reference: bool = False,
        progress: Callable[[int, int], None] | None = None) -> tuple[rover.Result, dict[str, Any]]:
    """The experiment with device wheels; the result, and what the broker run adds (late decisions...)."""
    from devices import processes
    from devices.link import Link
    from devices.topics import Broker, check_name

    broker = Broker.parse(broker_url)
    world = check_name("world", world or f"rover-{seed}-{uuid.uuid4().hex[:6]}")
    link = Link(broker, world, WHEELS, deadline=deadline).start()
    procs: dict[str, subprocess.Popen] = {}
    with tempfile.TemporaryDirectory(prefix="alex-rover-devices-") as folder:
        try:
            if not external:
                procs = spawn(broker, world, seed, Path(folder))
            link.wait_online(timeout=30, check=lambda: processes.check_alive(procs))
            started = time.perf_counter()
            result = rover.run(seed, tutor, supervise, windows, progress=progress, reference=reference,
                               session=DeviceSession(seed, tutor, link))
            seconds = time.perf_counter() - started
        finally:
            processes.stop(link, procs)
            link.close()
    info = {"broker": broker.url(), "world": world, "deadline_s": deadline, "steps": link.step + 1,
            "late": link.late, "offline_steps": link.offline_steps,
            "round_trip_ms": percentiles_ms(link.round_trips), "seconds": round(seconds, 1)}
    p50 = info["round_trip_ms"]["p50"]
    if p50 is not None and p50 > SLOW_ROUND_TRIP_MS:
        print(f"python -m sim rover: decisions took {p50:.0f} ms a round trip through {broker.url()} (1-2 ms on "
              "loopback): if it is Mosquitto, set 'set_tcp_nodelay true' in its configuration", file=sys.stderr)
    return result, info
