"""The MQTT client every device and world link uses: MQTT v5, credentials, back-off, no Nagle delay."""

from __future__ import annotations

import socket
from typing import Any

import paho.mqtt.client as mqtt

from .topics import Broker


def _no_delay(_client: mqtt.Client, _userdata: Any, sock: Any) -> None:
    # A decision is a few small packets each way: Nagle's algorithm with delayed ACKs held each of them
    # some 40 ms on loopback (a round trip of about 90 ms instead of a few).
    if isinstance(sock, socket.socket) and sock.family in (socket.AF_INET, socket.AF_INET6):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


def make_client(broker: Broker, client_id: str) -> mqtt.Client:
    """A paho client for ``broker``: MQTT v5 (reason codes say why a broker refuses), the broker's
    credentials, reconnection after 0.1 s doubling up to 2 s, ``TCP_NODELAY``."""
    c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=client_id, protocol=mqtt.MQTTv5)
    if broker.username is not None:
        c.username_pw_set(broker.username, broker.password)
    c.reconnect_delay_set(min_delay=0.1, max_delay=2)  # type: ignore[arg-type]
    c.on_socket_open = _no_delay
    return c
