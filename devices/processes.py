"""Starting, watching and stopping ``alex-device`` processes: a simulation's wheels, a server's device worlds.

A device starts from its snapshot file. :func:`start` first writes the learner it is given there if
the file does not exist yet, so a new device is exactly that learner (its seed and every parameter),
and a device restarted on its file goes on from it. The broker's password never goes on the command
line: the URL carries only the user, and the password goes by ``ALEX_MQTT_PASSWORD``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from alex import Alex

from .device import save_learner
from .topics import Broker


def command(url: str, world: str, effector: str, snapshot: Path, *extra: str) -> list[str]:
    """The ``alex-device`` command line (``extra``: more of its options)."""
    return [sys.executable, "-m", "devices", "--broker", url, "--world", world, "--effector", effector,
            "--snapshot", str(snapshot), "--log-level", "WARNING", *extra]


def start(broker: Broker, world: str, effector: str, snapshot: Path, learner: Alex | None = None, *extra: str,
          **popen: Any) -> subprocess.Popen:
    """One ``alex-device`` for ``effector``, from ``snapshot`` (written from ``learner`` if it is not there)."""
    if learner is not None and not snapshot.exists():
        save_learner(learner, snapshot)
    env = dict(os.environ)
    if broker.password is not None:
        env["ALEX_MQTT_PASSWORD"] = broker.password
    return subprocess.Popen(command(broker.url(), world, effector, snapshot, *extra), env=env,
                            stdin=subprocess.DEVNULL, **popen)


def check_alive(procs: Mapping[str, subprocess.Popen]) -> None:
    """``ConnectionError`` naming a device that has exited (while waiting for it to come online)."""
    for name, p in procs.items():
        if p.poll() is not None:
            raise ConnectionError(f"the alex-device of {name} exited with code {p.returncode}")


def stop(link: Any, procs: Mapping[str, subprocess.Popen], others: tuple[str, ...] = (), wait_s: float = 5.0) -> None:
    """A ``stop`` command to each device (those of ``procs``, and ``others`` running elsewhere), then
    SIGTERM for a process that did not hear it: either way the device saves its snapshot and exits."""
    for name in [*procs, *others]:
        link.command(name, "stop")
    for p in procs.values():
        try:
            p.wait(wait_s)
        except subprocess.TimeoutExpired:
            p.terminate()
            p.wait(wait_s)
