"""Real faults on a real broker: a wheel's device killed with ``kill -9`` and restarted, the broker
restarted, credentials and ACLs refused; and the experiment over the broker gives the in-process figures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from devices.link import Link
from sim.arena import WHEELS
from devices import processes
from sim.experiments.rover import make_learners
from sim.experiments.rover_devices import DeviceSession
from tests.net import until


def start_device(broker, world, wheel, snapshot, *extra, user=None):
    """A wheel's ``alex-device`` from the seed-0 experiment's learner (or from its file, once it has one)."""
    return processes.start(broker.broker(user), world, wheel, snapshot, make_learners(0)[wheel], *extra,
                           stderr=subprocess.PIPE, text=True)


def stop(procs):
    for p in procs:
        if p.poll() is None:
            p.terminate()
            p.wait(10)


@pytest.mark.slow
def test_kill_9_of_a_wheel_holds_its_command_the_other_goes_on_and_the_restart_resumes_from_the_save(broker, tmp_path):
    snaps = {w: tmp_path / f"{w}.json" for w in WHEELS}
    procs = {w: start_device(broker, "w", w, snaps[w], "--save-every", "3600") for w in WHEELS}
    link = Link(broker.broker(), "w", WHEELS, deadline=2.0).start()
    try:
        link.wait_online()
        session = DeviceSession(0, "collector", link)
        session.demonstrate(200)
        link.command("left", "save")
        until(lambda: link.status["left"].get("saved_decisions") == 200, what="the save")
        saved = json.loads(snaps["left"].read_text())
        session.demonstrate(100)  # learnt after the last save: lost with the process
        assert link.late == {"left": 0, "right": 0}

        os.kill(procs["left"].pid, signal.SIGKILL)
        procs["left"].wait(10)
        until(lambda: link.status["left"].get("online") is False, what="the broker's will")
        assert link.status["left"]["reason"] == "connection lost"
        held = session.held["left"]
        commands = []
        for _ in range(20):
            commands.append(session._step(None, None))
        assert link.late == {"left": 20, "right": 0}  # the right wheel goes on deciding
        assert {c[0] for c in commands} == {held}  # the left wheel holds its last command
        assert len({c[1] for c in commands}) > 1 or commands[0][1] != 0.0

        procs["left"] = start_device(broker, "w", "left", snaps["left"], "--save-every", "3600")
        until(lambda: link.status["left"].get("online") is True, what="the restarted device")
        assert json.loads(link.fetch_agents("left")) == saved  # everything up to the last save, nothing else
        session.autonomy(20)
        assert link.late == {"left": 20, "right": 0}  # deciding again
    finally:
        link.close()
        stop(procs.values())


@pytest.mark.slow
@pytest.mark.parametrize("how", ["stop", "kill"])
def test_the_broker_restarted_mid_run_the_devices_reconnect_and_the_run_goes_on(broker, tmp_path, how):
    procs = [start_device(broker, "w", w, tmp_path / f"{w}.json") for w in WHEELS]
    link = Link(broker.broker(), "w", WHEELS, deadline=2.0).start()
    try:
        link.wait_online()
        session = DeviceSession(0, "collector", link)
        session.demonstrate(100)
        if how == "stop":
            broker.stop()
        else:
            broker.kill()  # kill -9: no goodbye to anyone
        until(lambda: not link.client.is_connected(), what="the link noticing the broker gone")
        session.autonomy(10)  # the broker is away: nothing is published, every wheel keeps its command
        assert link.offline_steps == 10 and link.late == {"left": 10, "right": 10}
        link.status.clear()
        broker.start()
        until(lambda: link.client.is_connected(), timeout=15, what="the link reconnecting")
        link.wait_online(timeout=15)  # each device republishes its status when it is back
        session.demonstrate(100)
        session.autonomy(100)
        assert link.late == {"left": 10, "right": 10}
        assert all(p.poll() is None for p in procs)
    finally:
        link.close()
        stop(procs)


def test_a_device_without_the_brokers_credentials_is_refused(secured, tmp_path):
    # No credentials, then a wrong password: refused at the connection, exit code 2.
    anonymous = subprocess.run(processes.command(secured.url(), "rover-a", "left", tmp_path / "a.json"),
                               capture_output=True, text=True, timeout=30)
    assert anonymous.returncode == 2 and "refused the credentials" in anonymous.stderr
    wrong = processes.command(f"mqtt://rover-a:guess@127.0.0.1:{secured.port}", "rover-a", "left", tmp_path / "b.json")
    wrong = subprocess.run(wrong, capture_output=True, text=True, timeout=30)
    assert wrong.returncode == 2 and "refused the credentials" in wrong.stderr
    # Right credentials, another world's topics: the ACL refuses them, exit code 3.
    other = subprocess.run(processes.command(secured.url("rover-a"), "rover-b", "left", tmp_path / "c.json"),
                           capture_output=True, text=True, timeout=30)
    assert other.returncode == 3 and "refused the topics of world rover-b" in other.stderr
    with pytest.raises(ConnectionError, match="refused"):
        Link(secured.broker(), "rover-a", WHEELS).start()
    assert not (tmp_path / "a.json").exists()


def test_a_device_with_its_worlds_credentials_works(secured, tmp_path):
    proc = start_device(secured, "rover-a", "left", tmp_path / "left.json", user="rover-a")
    link = Link(secured.broker("rover-a"), "rover-a", ["left"], deadline=2.0).start()
    try:
        link.wait_online()
        assert link.decide({"camera": {"green_angle": 0.2}}, {"left": 60.0})["left"]["action"] == 60.0
        link.command("left", "stop")
        assert proc.wait(10) == 0
        assert (tmp_path / "left.json").exists()
    finally:
        link.close()
        stop([proc])


@pytest.mark.slow
def test_the_rover_experiment_over_the_broker_gives_the_in_process_figures(broker):
    cmd = [sys.executable, "-m", "sim", "rover", "--seed", "1", "--supervise", "1", "--windows", "1", "--json"]
    here = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=120).stdout)
    # A generous deadline: this compares the figures, not the speed (a late decision would change them).
    there = json.loads(subprocess.run(cmd + ["--broker", broker.url(), "--deadline", "10"], check=True,
                                      capture_output=True, text=True, timeout=300).stdout)
    devices = there.pop("devices")
    assert devices["late"] == {"left": 0, "right": 0} and devices["steps"] == 2640
    assert there == here
    assert here["alex_boxes"][0] > 0
