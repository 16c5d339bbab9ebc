"""The devices bench's machinery on a tiny budget: both parts run through a real broker, the in-process
contender is given exactly the readings the devices were, and every rover of the fleet drives.

Timings are never asserted here (these machines are shared and noisy): the bench prints them.
"""

from __future__ import annotations

import pytest

from bench import device_fleet as bench
from devices.mosquitto import Mosquitto
from tests.conftest import need_mosquitto


@pytest.mark.slow
def test_the_round_trip_and_the_fleet_run_through_the_broker(tmp_path):
    need_mosquitto()
    with Mosquitto(tmp_path / "broker") as broker:
        rt = bench.round_trip(broker, tmp_path, minutes=0.5)
        fleet = bench.many(broker, rovers=3, hosts=1, drivers=1, seconds=4.0, lead_s=3.0)
    # Half a minute demonstrated and as long alone: 240 lock-steps, each decided on both devices in time
    # (a 1 s deadline on loopback) and replayed in process on the same readings.
    assert rt["steps"] == 240 and rt["late"] == {"left": 0, "right": 0}
    assert rt["broker_ms"]["p50"] is not None and rt["in_process_ms"]["p50"] is not None
    assert fleet["devices"] == 6 and fleet["decisions"] == 2 * fleet["steps"]
    assert fleet["rovers_done"] == 3 and fleet["fewest_steps"] > 0  # every rover drove
    assert 0 <= fleet["late"] <= fleet["decisions"]
