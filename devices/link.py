"""A world's side of the broker: publish each step's readings and cues, gather the effectors' decisions.

A :class:`Link` is what a simulation or the server holds instead of in-process learners. Each call of
:meth:`Link.decide` is one lock-step: the sensors' readings of step ``n`` (tagged with the link's run
and ``n``), then a cue per effector, then a wait of at most ``deadline`` seconds for every effector's
decision of step ``n``. An effector whose decision has not come by then is *late*: the step gives it
``None`` (its wheel keeps its last command; :attr:`Link.late` counts them) and its answer, when it
comes, is dropped. An effector whose device is not online (its will, published by the broker when
the device vanished, or no status yet) is late at once: a world is not held up a deadline per step
by a device it knows is not there. While the broker is away the link publishes nothing: those steps are late for
every effector, and nothing stale is queued for the devices to learn from when it comes back.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import paho.mqtt.client as mqtt

from . import topics
from .client import make_client
from .topics import Broker, PayloadError


#: How long a world waits for its effectors' decisions of a step before those still missing are late
#: (they keep their last command): under the arena's decision period of 0.25 s, so a late device does
#: not make a real-time rover late (a world with a shorter period waits half of it:
#: ``app.ownership.registry``).
DEADLINE_S = 0.2
#: A world stepped by hand (REST, or a simulation in lock-step) has no period to keep: it may wait longer.
STEPPED_DEADLINE_S = 2.0


class Link:
    """The world ``world``'s link to the devices of ``effectors`` (see the module docstring)."""

    def __init__(self, broker: Broker, world: str, effectors: Sequence[str], *, deadline: float = DEADLINE_S,
                 client_id: str | None = None, keep_round_trips: int = 100_000) -> None:
        self.world = topics.check_name("world", world)
        self.effectors = tuple(topics.check_name("effector", e) for e in effectors)
        self.broker, self.deadline = broker, deadline
        self.run = uuid.uuid4().hex[:12]
        self.step = -1
        self.late = {e: 0 for e in self.effectors}
        self.offline_steps = 0
        self.round_trips: list[float] = []  # seconds from the first publish of a step to its last decision
        self.status: dict[str, dict[str, Any]] = {}
        self.agents: dict[str, bytes] = {}  # the latest retained snapshot payload of each effector
        self.ignored = 0
        self._keep = keep_round_trips
        self._answers: dict[str, dict[str, Any]] = {}
        self._waiting: tuple[int, str] | None = None
        self._cond = threading.Condition()
        #: One lock-step at a time: two threads of a world (its clock, a request) never mix their steps.
        self._exchanging = threading.Lock()
        self.connected = threading.Event()
        c = make_client(broker, client_id or f"world-{world}-{self.run}")
        c.on_connect, c.on_message, c.on_disconnect = self._on_connect, self._on_message, self._on_disconnect
        self.client = c
        self.refusal: str | None = None

    # -- connection ------------------------------------------------------------------------------------

    def start(self, timeout: float = 10.0) -> Link:
        """Connect; ``ConnectionError`` saying why if the broker cannot be reached or refuses us."""
        self.client.connect_async(self.broker.host, self.broker.port, keepalive=5)
        self.client.loop_start()
        if not self.connected.wait(timeout) or self.refusal:
            self.close()
            raise ConnectionError(self.refusal or f"no broker at {self.broker.url()} within {timeout} s")
        return self

    def _on_connect(self, client: mqtt.Client, _u: Any, _f: Any, reason: Any, _p: Any) -> None:
        if reason.is_failure:
            self.refusal = f"broker {self.broker.url()} refused the world {self.world}: {reason}"
            client.disconnect()
            self.connected.set()
            return
        client.subscribe([(topics.topic(self.world, k, e), topics.QOS)
                          for k in ("act", "status", "agents") for e in self.effectors])
        self.connected.set()

    def _on_disconnect(self, *_a: Any) -> None:
        if self.refusal is None:
            self.connected.clear()

    def _on_message(self, _c: Any, _u: Any, msg: mqtt.MQTTMessage) -> None:
        try:
            kind, name = topics.split(self.world, msg.topic)
            if kind == "agents":
                self.agents[name] = msg.payload
                return
            message = topics.decode(msg.payload)
        except PayloadError:
            self.ignored += 1
            return
        if kind == "status":
            self.status[name] = message
            with self._cond:  # a device gone offline is no longer waited for
                self._cond.notify_all()
            return
        with self._cond:
            w = self._waiting
            if (w is not None and message.get("run") == self.run and message.get("step") == w[0]
                    and _kind(message) == w[1] and name in self.effectors):
                self._answers[name] = message
                self._cond.notify_all()

    def wait_online(self, timeout: float = 20.0, check: Callable[[], None] | None = None) -> None:
        """Wait until every effector's device says it is online; ``TimeoutError`` naming those that are not.

        ``check`` is called while waiting and may raise (e.g. when a device's process has exited).
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(self.status.get(e, {}).get("online") for e in self.effectors):
                return
            if check is not None:
                check()
            time.sleep(0.02)
        missing = [e for e in self.effectors if not self.status.get(e, {}).get("online")]
        raise TimeoutError(f"no device online for {', '.join(missing)} of world {self.world} "
                           f"on {self.broker.url()} within {timeout} s")

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()

    # -- lock-step -------------------------------------------------------------------------------------

    def decide(self, readings: Mapping[str, Mapping[str, float]], tutor: Mapping[str, Any],
               follow: bool = False) -> dict[str, Any]:
        """One step: each effector's decision message, ``None`` for those late (counted in :attr:`late`).
        ``follow``: the effectors without the tutor's action are told to follow (:class:`topics.Cue`)."""
        with self._exchanging:
            self.step += 1
            cues = {e: {"action": tutor.get(e), **({"follow": True} if follow else {})} for e in self.effectors}
            return self._exchange(readings, cues, "decide")

    def ask(self, readings: Mapping[str, Mapping[str, float]], guess: bool = True) -> dict[str, Any]:
        """What each effector would do at the coming step, learning nothing (``None`` if late); with
        ``guess=False``, what each knows (its ``proposal`` ``None`` where it would guess)."""
        with self._exchanging:
            cues = {e: {"ask": True, **({} if guess else {"guess": False})} for e in self.effectors}
            return self._exchange(readings, cues, "ask" if guess else "known", step=self.step + 1)

    def _exchange(self, readings: Mapping[str, Mapping[str, float]], cues: Mapping[str, dict], kind: str,
                  step: int | None = None) -> dict[str, Any]:
        n, ask = (self.step if step is None else step), kind != "decide"
        with self._cond:
            self._answers = {}
            self._waiting = (n, kind)
        start = time.perf_counter()
        if not self.client.is_connected():
            self.offline_steps += not ask
            out: dict[str, Any] = {e: None for e in self.effectors}
        else:
            for sensor, values in readings.items():
                self._publish("obs", sensor, {"run": self.run, "step": n, "values": dict(values)})
            for e, cue in cues.items():
                self._publish("tutor", e, {"run": self.run, "step": n, **cue})
            # Only devices whose status says they are online are waited for: not one that vanished (its
            # will, or its own goodbye), nor one not heard from yet.
            awaited = [e for e in self.effectors if self.status.get(e, {}).get("online") is True]
            with self._cond:
                self._cond.wait_for(lambda: all(e in self._answers for e in awaited), timeout=self.deadline)
                out = {e: self._answers.get(e) for e in self.effectors}
                self._waiting = None
            if all(v is not None for v in out.values()) and len(self.round_trips) < self._keep:
                self.round_trips.append(time.perf_counter() - start)
        if not ask:
            for e, v in out.items():
                self.late[e] += v is None
        return out

    def _publish(self, kind: str, name: str, message: Mapping[str, Any]) -> None:
        self.client.publish(topics.topic(self.world, kind, name), topics.encode(message), topics.QOS)

    def command(self, effector: str, cmd: str, **fields: Any) -> None:
        """Send a ``ctl`` command (``save``, ``stop``, ``agents``, ``forget``, ``load``) to one device."""
        self._publish("ctl", effector, {"cmd": cmd, **fields})

    def fetch_agents(self, effector: str, timeout: float = 10.0) -> bytes:
        """The device's snapshot, asked for now (``TimeoutError`` if it does not come)."""
        self.agents.pop(effector, None)
        self.command(effector, "agents")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if effector in self.agents:
                return self.agents[effector]
            time.sleep(0.01)
        raise TimeoutError(f"device {self.world}/{effector} sent no agents within {timeout} s")


def _kind(message: Mapping[str, Any]) -> str:
    """Which exchange an effector's message answers: a decision, an ask, or an ask of what it knows."""
    if not message.get("ask", False):
        return "decide"
    return "ask" if message.get("guess", True) is not False else "known"
