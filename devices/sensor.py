"""A sensor as its own device: it publishes its readings on ``alex/<world>/obs/<sensor>`` and nothing else.

A sensor on its own clock (a distance sensor, a thermometer) publishes *free-running* readings, without
a step: every effector of the world that listens to it takes the latest one in for ``stale_after``
seconds (:mod:`devices.topics`). It publishes only what it senses; when it stops, its signals become
absent for the learners, and a new sensor is a new signal, with nothing to configure on the effectors.

>>> reading = Sensor.message({"front_distance": 0.42})
>>> reading
{'values': {'front_distance': 0.42}}
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from . import topics
from .client import make_client
from .topics import Broker


class Sensor:
    """One sensor of ``world`` named ``name``, connected to ``broker`` (``start``, ``publish``, ``close``)."""

    def __init__(self, broker: Broker, world: str, name: str) -> None:
        self.world = topics.check_name("world", world)
        self.name = topics.check_name("sensor", name)
        self.broker = broker
        self.client = make_client(broker, f"sensor-{world}-{name}")

    @staticmethod
    def message(values: Mapping[str, float], run: str | None = None, step: int | None = None) -> dict[str, Any]:
        """The ``obs`` payload of ``values`` (checked as a device will check it: ``PayloadError`` if not)."""
        out: dict[str, Any] = {"values": dict(values)}
        if run is not None or step is not None:
            out.update(run=run, step=step)
        topics.reading(out)
        return out

    def start(self) -> Sensor:
        self.client.connect(self.broker.host, self.broker.port, keepalive=5)
        self.client.loop_start()
        return self

    def publish(self, values: Mapping[str, float], run: str | None = None, step: int | None = None) -> None:
        """Publish one reading (and wait until the broker has it)."""
        payload = topics.encode(self.message(values, run, step))
        info = self.client.publish(topics.topic(self.world, "obs", self.name), payload, topics.QOS)
        info.wait_for_publish(timeout=5)

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()
