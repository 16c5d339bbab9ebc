"""The payloads of the topic scheme: what is refused, and that the message says why."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from devices import topics
from devices.topics import Broker, PayloadError


def test_broker_urls():
    assert Broker.parse("mqtt://127.0.0.1:1884") == Broker("127.0.0.1", 1884)
    assert Broker.parse("mqtt://localhost") == Broker("localhost", 1883)
    b = Broker.parse("mqtt://rover-a:p%40ss@host:1")
    assert (b.username, b.password) == ("rover-a", "p@ss")
    assert b.url() == "mqtt://rover-a@host:1"  # the password is never in a log line


@pytest.mark.parametrize("url, says", [
    ("http://host:1883", "mqtt://"), ("mqtt://:1883", "no host"), ("mqtt://host:99999", "bad port"),
    ("mqtt://host:1883/topic", "only mqtt://"), ("host:1883", "mqtt://"),
])
def test_bad_broker_urls_say_what_is_wrong(url, says):
    with pytest.raises(ValueError, match=says):
        Broker.parse(url)


@pytest.mark.parametrize("payload, says", [
    (b"x" * (topics.MAX_PAYLOAD + 1), "over the limit"),
    (b"{not json", "not JSON"),
    (b"\xff\xfe", "not JSON"),
    (b"[1, 2]", "JSON object"),
    (b'{"values": {"a": NaN}}', "not a finite number"),
    (b'{"values": {"a": Infinity}}', "not a finite number"),
    (b"[" * 50_000, "not JSON"),  # nested too deep for the parser
])
def test_undecodable_payloads(payload, says):
    with pytest.raises(PayloadError, match=says):
        topics.decode(payload)


@pytest.mark.parametrize("message, says", [
    ({}, "values must be an object"),
    ({"values": [1]}, "values must be an object"),
    ({"values": {"a": "1"}}, "signal a must be a number"),
    ({"values": {"a": True}}, "signal a must be a number"),
    ({"values": {"a": 1e999}}, "signal a must be finite"),
    ({"values": {"a/b": 1}}, "not a valid name"),
    ({"values": {"#": 1}}, "not a valid name"),
    ({"values": {f"s{i}": 1 for i in range(topics.MAX_SIGNALS + 1)}}, "over the limit"),
    ({"values": {}, "run": "r", "step": -1}, "step must be a whole number"),
    ({"values": {}, "run": "r", "step": 1.5}, "step must be a whole number"),
    ({"values": {}, "step": 3}, "run must be a string"),
])
def test_bad_readings(message, says):
    with pytest.raises(PayloadError, match=says):
        topics.reading(message)


def test_a_reading_is_free_running_or_of_one_step():
    assert topics.reading({"values": {"front": 0.5}}).step is None
    r = topics.reading({"values": {"green_angle": -0.25}, "run": "r1", "step": 7})
    assert (r.values, r.run, r.step) == ({"green_angle": -0.25}, "r1", 7)


@pytest.mark.parametrize("message, says", [
    ({"step": 1}, "run must be a string"),
    ({"run": "r"}, "step must be"),
    ({"run": "r", "step": True}, "step must be"),
    ({"run": "r", "step": 1, "action": True}, "action must be a number"),
    ({"run": "r", "step": 1, "action": 1e999}, "action must be finite"),
    ({"run": "r", "step": 1, "action": [1]}, "action must be a number, a short string or null"),
    ({"run": "r", "step": 1, "ask": "yes"}, "ask must be true or false"),
])
def test_bad_cues(message, says):
    with pytest.raises(PayloadError, match=says):
        topics.cue(message)


def test_cues_keep_the_tutors_action_as_sent():
    assert topics.cue({"run": "r", "step": 0, "action": -1}).action == -1
    assert topics.cue({"run": "r", "step": 0, "action": 12.5}).action == 12.5
    assert topics.cue({"run": "r", "step": 0, "action": None}).action is None
    assert topics.cue({"run": "r", "step": 0, "ask": True}).ask


def test_commands():
    assert topics.command({"cmd": "save"}) == ("save", None)
    with pytest.raises(PayloadError, match="cmd must be one of"):
        topics.command({"cmd": "reboot"})
    with pytest.raises(PayloadError, match="load needs a snapshot"):
        topics.command({"cmd": "load"})


def test_names_cannot_hold_mqtt_wildcards_or_separators():
    for bad in ("a/b", "+", "#", "", "-x", "x" * 65, "a b"):
        with pytest.raises(ValueError, match="name must be"):
            topics.check_name("world", bad)
    assert topics.topic("rover-a", "act", "left") == "alex/rover-a/act/left"
    assert topics.split("rover-a", "alex/rover-a/obs/camera") == ("obs", "camera")
    with pytest.raises(PayloadError):
        topics.split("rover-a", "alex/rover-b/obs/camera")


def test_readings_go_through_json_unchanged():
    values = {"green_distance": 0.1 + 0.2, "green_angle": -1 / 3}
    back = topics.reading(topics.decode(topics.encode({"values": values})))
    assert back.values == values  # bit for bit: what makes a device decide as the in-process learner


@given(st.binary(max_size=300))
def test_any_bytes_decode_to_an_object_or_a_payload_error(data):
    try:
        out = topics.decode(data)
    except PayloadError:
        return
    assert isinstance(out, dict)
    assert json.loads(data.decode()) == out
