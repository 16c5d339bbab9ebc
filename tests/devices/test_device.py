"""An ``AlexDevice`` on a real broker: it decides as the in-process learner, takes in sensors that come
and go, and no bad message stops it or changes what it learned."""

from __future__ import annotations

import json
import time

import pytest

from alex import Alex, Interval
from devices import topics
from devices.client import make_client
from devices.device import AlexDevice
from devices.link import Link
from devices.sensor import Sensor
from tests.net import until

PARAMS = {"seed": 3, "action_space": Interval(-100.0, 100.0), "action_tolerance": 20.0}


class Time:
    """A clock the test moves (the device's staleness of free-running readings is read from it)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


@pytest.fixture
def rig(broker, tmp_path):
    """One device (effector ``left`` of world ``w``) on a clock the test moves (``device.clock``), its
    world's link, and a raw client for mischief."""
    device = AlexDevice(broker.broker(), "w", "left", params=PARAMS, snapshot=tmp_path / "left.json",
                        stale_after=0.3, clock=Time()).start()
    link = Link(broker.broker(), "w", ["left"], deadline=2.0).start()
    link.wait_online()
    raw = make_client(broker.broker(), "mischief")
    raw.connect("127.0.0.1", broker.port)
    raw.loop_start()
    yield device, link, raw
    raw.disconnect()
    raw.loop_stop()
    link.close()
    device.close()


def course(n):
    """Readings and tutor actions of a demonstration, then idle steps."""
    for i in range(n):
        x = (i % 40) / 40
        obs = {"green_distance": x, "green_angle": 0.3 - x} if i % 7 else {"blue_angle": x}
        yield obs, (80.0 if x < 0.5 else -40.0) if i < n // 2 else None


def test_the_device_decides_exactly_as_the_learner_in_process(rig):
    _device, link, _raw = rig
    here = Alex(**PARAMS)
    for obs, tutor in course(300):
        expected = here.step(obs, tutor)
        got = link.decide({"camera": obs}, {"left": tutor})["left"]
        assert got is not None, "a decision was late on loopback"
        assert got["action"] == expected
        assert got["signals"] == sorted(obs)
        assert got["agents"] == len(here.agents)
    asked = link.ask({"camera": {"green_distance": 0.2, "green_angle": 0.1}})["left"]
    assert asked["proposal"] == here.propose({"green_distance": 0.2, "green_angle": 0.1})
    assert json.loads(link.fetch_agents("left")) == json.loads(json.dumps(here.to_dict()))


def test_a_sensor_that_starts_publishing_is_a_new_signal_and_one_that_stops_is_absent(rig):
    device, link, raw = rig
    for obs, tutor in course(40):
        link.decide({"camera": obs}, {"left": tutor})
    assert "front_distance" not in device.learner.signals
    # A distance sensor, its own device on its own clock (no step), appears mid-run.
    distance = Sensor(link.broker, "w", "distance").start()
    distance.publish({"front_distance": 0.7})
    distance.close()
    until(lambda: "distance" in device._readings, what="the distance sensor's reading taken in")
    got = link.decide({"camera": {"green_distance": 0.1}}, {"left": 50.0})["left"]
    assert got["signals"] == ["front_distance", "green_distance"]
    assert "front_distance" in device.learner.signals
    device.clock.advance(0.4)  # longer than stale_after: the sensor has stopped
    got = link.decide({"camera": {"green_distance": 0.1}}, {"left": None})["left"]
    assert got["signals"] == ["green_distance"]


GARBAGE = [b"", b"\x00\xff", b"not json", b"[1,2,3]", b'{"values": {"a": NaN}}', b"x" * (topics.MAX_PAYLOAD + 10),
           b'{"values": {"green_distance": 1e999}}', b'{"values": {"a": "high"}}', b'{"run": "r", "step": -4}',
           b'{"run": "r", "step": 1, "action": 1e400}', b'{"run": "r", "step": 1, "action": 5000}',
           b'{"run": "r", "step": 1, "action": [1]}', b'{"cmd": "format-disk"}', b'{"cmd": "load"}',
           b'{"cmd": "load", "snapshot": {"agents": "all of them"}}', b'{"values": {"a/b": 1}}']


def test_bad_messages_on_every_topic_are_logged_and_ignored_and_change_nothing(rig, caplog):
    device, link, raw = rig
    for obs, tutor in course(60):
        link.decide({"camera": obs}, {"left": tutor})
    before = json.dumps(device.learner.to_dict(), sort_keys=True)
    sent = 0
    for kind in ("obs/camera", "obs/other", "tutor/left", "ctl/left"):
        for payload in GARBAGE:
            raw.publish(f"alex/w/{kind}", payload, 1).wait_for_publish()
            sent += 1
    until(lambda: device.ignored >= sent, what="the device refusing every bad message")
    assert device.ignored == sent
    assert json.dumps(device.learner.to_dict(), sort_keys=True) == before
    assert "ignored a message on alex/w/" in caplog.text
    # ... and it goes on deciding.
    got = link.decide({"camera": {"green_distance": 0.2, "green_angle": 0.1}}, {"left": 80.0})["left"]
    assert got is not None and got["action"] == 80.0


def test_an_action_outside_the_action_space_is_refused_and_learns_nothing(rig):
    device, link, _raw = rig
    link.decide({"camera": {"green_distance": 0.2}}, {"left": 50.0})
    agents = device.learner.agent_count
    assert link.decide({"camera": {"green_distance": 0.4}}, {"left": 500.0})["left"] is None  # no answer: refused
    assert device.learner.agent_count == agents and device.ignored == 1


def test_a_duplicate_cue_is_decided_once(rig):
    device, link, raw = rig
    link.decide({"camera": {"green_distance": 0.2}}, {"left": 50.0})
    steps = device.decisions
    raw.publish("alex/w/tutor/left", topics.encode({"run": link.run, "step": link.step, "action": 50.0}), 1)
    link.decide({"camera": {"green_distance": 0.3}}, {"left": 50.0})
    link.decide({"camera": {"green_distance": 0.4}}, {"left": 50.0})  # a round trip after the duplicate's
    assert device.decisions == steps + 2


def test_forget_load_and_save_commands(rig, tmp_path):
    device, link, _raw = rig
    for obs, tutor in course(40):
        link.decide({"camera": obs}, {"left": tutor})
    snap = device.learner.to_dict()
    link.command("left", "forget")
    until(lambda: device.learner.agent_count == 0, what="forget")
    link.command("left", "load", snapshot=snap)
    until(lambda: device.learner.agent_count == len(snap["agents"]), what="load")
    # ... and the file follows (written whole, so it is the old one or the new one, never half of each).
    until(lambda: json.loads((tmp_path / "left.json").read_text()) == json.loads(json.dumps(snap)),
          what="the loaded snapshot saved")


def test_status_is_retained_and_the_will_says_offline(broker, tmp_path):
    device = AlexDevice(broker.broker(), "w", "right", params=PARAMS).start()
    seen = {}
    watcher = make_client(broker.broker(), "watcher")
    watcher.on_message = lambda _c, _u, m: seen.__setitem__(m.topic, json.loads(m.payload))
    watcher.connect("127.0.0.1", broker.port)
    watcher.subscribe("alex/w/status/+", 1)
    watcher.loop_start()
    until(lambda: seen.get("alex/w/status/right", {}).get("online") is True, what="online status")
    device.close()
    until(lambda: seen["alex/w/status/right"]["online"] is False, what="offline status")
    assert seen["alex/w/status/right"]["reason"] == "stopped"
    watcher.disconnect()
    watcher.loop_stop()


def test_a_device_refuses_a_broken_snapshot_file_with_its_name(broker, tmp_path):
    bad = tmp_path / "left.json"
    bad.write_text('{"agents": 3}')
    with pytest.raises(ValueError, match="left.json cannot be loaded"):
        AlexDevice(broker.broker(), "w", "left", snapshot=bad)
    assert bad.read_text() == '{"agents": 3}'  # the file is left as it was


def test_a_flood_of_new_sensor_names_is_bounded(rig):
    device, link, raw = rig
    for i in range(topics.MAX_SENSORS + 10):
        raw.publish(f"alex/w/obs/s{i}", topics.encode({"values": {"x": 1.0}}), 1)
    until(lambda: device.ignored >= 10, what="the sensors past the bound refused")
    assert len(device._readings) == topics.MAX_SENSORS
    device.clock.advance(0.4)  # once they are stale, a new sensor finds room again
    link.decide({"camera": {"green_distance": 0.2}}, {"left": 50.0})
    assert "camera" in device._readings


def test_a_snapshot_that_cannot_be_written_is_logged_and_the_device_goes_on(broker, tmp_path, caplog):
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("a file where the snapshot's folder should be")
    device = AlexDevice(broker.broker(), "w", "left", params=PARAMS, snapshot=blocked / "left.json").start()
    link = Link(broker.broker(), "w", ["left"], deadline=2.0).start()
    try:
        link.wait_online()
        link.command("left", "save")
        assert link.decide({"camera": {"green_distance": 0.2}}, {"left": 50.0})["left"]["action"] == 50.0
        until(lambda: "cannot save the snapshot" in caplog.text, what="the failed save logged")
        assert link.decide({"camera": {"green_distance": 0.3}}, {"left": None})["left"] is not None
    finally:
        link.close()
        device.close()


def test_a_second_device_for_the_same_effector_takes_over_and_the_first_stops(broker, tmp_path):
    first = AlexDevice(broker.broker(), "w", "left", params=PARAMS).start()
    try:
        until(lambda: first.connected.is_set(), what="the first device online")
        second = AlexDevice(broker.broker(), "w", "left", params=PARAMS).start()
        try:
            until(lambda: first.exit_code is not None, what="the first device giving way")
            assert first.exit_code == 4 and "another device (pid" in first.refusal
            # sleep: a tug of war would be paho reconnecting the first device in its own thread (back-off
            # 0.1 s doubling to 2 s) and taking the effector back: only real time shows that it does not.
            time.sleep(1.0)
            assert second.connected.is_set() and second.exit_code is None
        finally:
            second.close()
    finally:
        first.close()
