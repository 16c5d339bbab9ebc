"""One effector as its own device: an ALEX, its snapshot file and an MQTT client (the paper's XS Robotic).

An :class:`AlexDevice` knows nothing of the world it acts in. It hears the readings of the sensors it
is told about on ``alex/<world>/obs/<sensor>``, and on ``alex/<world>/tutor/<effector>`` its tutor's
command, which is also its cue to decide (:mod:`devices.topics` gives the scheme). It answers on
``act``, publishes its agents (retained) for inspection and its liveness on ``status`` (retained, with
the broker's will saying ``online: false`` if the device vanishes).

**Nothing learned is lost beyond the last save.** The snapshot file is written whole (a temporary file
renamed over it) at most every ``save_every_s`` seconds while the learner changes, on a ``save``
command and when the device stops. A device restarted on the same file goes on from it.

**Bad input never stops it.** A message that does not fit its topic, a reading the learner refuses or
an action outside its action space is logged (at most once a second per topic, with a count) and
ignored: the learner is unchanged and the device goes on deciding.

**Reconnects.** paho reconnects with a back-off of 0.1 s doubling up to 2 s; on each connection the
device subscribes again and republishes its status. A broker that refuses its credentials, or whose ACL refuses
it the world's topics (a subscription or a publish "not authorized"), ends the device with a message
that says so: retrying cannot help.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import paho.mqtt.client as mqtt

from alex import Alex, Decision, Feedback

from . import topics
from .client import make_client
from .topics import Broker, Cue, PayloadError, Reading

log = logging.getLogger(__name__)

#: Exit codes of :meth:`AlexDevice.serve` (and of ``alex-device``).
STOPPED, REFUSED_CREDENTIALS, REFUSED_TOPICS, TAKEN_OVER = 0, 2, 3, 4
#: CONNACK reason codes that mean "these credentials will never do".
_CREDENTIALS = {"Bad user name or password", "Not authorized", "Bad username or password"}


def load_learner(path: Path) -> Alex:
    """The learner saved in ``path``; ``ValueError`` naming the file and what is wrong with it."""
    try:
        return Alex.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError, KeyError) as e:
        raise ValueError(f"snapshot {path} cannot be loaded: {e}") from None


def save_learner(learner: Alex, path: Path) -> None:
    """Write the snapshot whole: a reader (or a restart after ``kill -9``) sees the old file or the new."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(learner.to_dict(), f, separators=(",", ":"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _plain(value: Any) -> Any:
    """A JSON value for an action (numpy scalars to Python ones)."""
    return value.item() if isinstance(value, np.generic) else value


def decision_fields(d: Decision) -> dict[str, Any]:
    """The learner's last decision cycle as JSON (what a viewer marks: valid, validable, set aside...)."""
    out = {f: getattr(d, f) for f in Decision.FIELDS}
    out["feedback"] = d.feedback.value
    for f in ("action", "tutor_action"):
        out[f] = _plain(out[f])
    for f in ("valid", "validable", "destroyed", "set_aside"):
        out[f] = [int(i) for i in out[f]]
    return out


def decision_from(fields: Mapping[str, Any]) -> Decision:
    """The :class:`alex.Decision` of :func:`decision_fields` (``ValueError``/``KeyError`` if it does not fit)."""
    return Decision(int(fields["step"]), fields["action"], fields["tutor_action"], Feedback(fields["feedback"]),
                    str(fields["source"]), fields["selected"], tuple(fields["valid"]), tuple(fields["validable"]),
                    fields["created"], fields["extended"], tuple(fields["destroyed"]), tuple(fields["set_aside"]))


class _Throttled:
    """Log a kind of refusal at most once per ``every`` seconds, saying how many were not logged."""

    def __init__(self, every: float = 1.0) -> None:
        self.every, self._last, self._quiet = every, {}, {}

    def warn(self, kind: str, message: str) -> None:
        now = time.monotonic()
        if now - self._last.get(kind, -1e9) >= self.every:
            quiet = self._quiet.pop(kind, 0)
            log.warning("%s%s", message, f" (and {quiet} more since the last)" if quiet else "")
            self._last[kind] = now
        else:
            self._quiet[kind] = self._quiet.get(kind, 0) + 1


class AlexDevice:
    """One ALEX controlling one effector of ``world``, over the broker (see the module docstring).

    ``learner`` is used as given; otherwise the one in ``snapshot`` if the file exists, else
    ``Alex(**params)``. ``sensors`` limits the readings taken in (default: every sensor of the world).
    Free-running readings (without a step) are used for ``stale_after`` seconds of ``clock`` (the
    monotonic time; a test gives one it advances by hand).
    """

    def __init__(self, broker: Broker, world: str, effector: str, *, learner: Alex | None = None,
                 snapshot: str | Path | None = None, params: Mapping[str, Any] | None = None,
                 sensors: Sequence[str] | None = None, stale_after: float = 1.0, save_every_s: float = 5.0,
                 agents_every_s: float = 1.0, status_every_s: float = 5.0, client_id: str | None = None,
                 keepalive: int = 5, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.world = topics.check_name("world", world)
        self.effector = topics.check_name("effector", effector)
        self.sensors = tuple(topics.check_name("sensor", s) for s in sensors) if sensors else None
        self.broker = broker
        self.snapshot = Path(snapshot) if snapshot is not None else None
        if learner is None:
            if self.snapshot is not None and self.snapshot.exists():
                learner = load_learner(self.snapshot)
            else:
                learner = Alex(**dict(params or {}))
        self.learner = learner
        self.stale_after, self.save_every_s = stale_after, save_every_s
        self.agents_every_s, self.status_every_s = agents_every_s, status_every_s
        self.decisions = 0  # decisions since this process started
        self.ignored = 0  # messages logged and ignored
        self.saved_decisions = 0  # decisions in the last saved snapshot (this process)
        self.exit_code: int | None = None
        self.refusal: str | None = None
        self._readings: dict[str, tuple[Reading, float]] = {}
        self._run: str | None = None
        self._last_step = -1
        self._last_ask: tuple[str, int, bool] | None = None
        self._saved_at = self._agents_at = self._status_at = time.monotonic()
        self._dirty = False
        self._agents_decisions = -1  # the decisions when the agents were last published
        self._lock = threading.RLock()
        self._warn = _Throttled()
        self._stopping = False
        self._serving = False
        self._done = threading.Event()  # set by a stop command, a signal (serve) or a refusal
        self._pending_subs: dict[int, list[str]] = {}
        self.connected = threading.Event()
        #: This process's claim on the effector: if another device of the same world and effector comes
        #: online later, this one gives way (two learners for one effector would answer the same cues).
        self.instance, self.started = uuid.uuid4().hex[:12], time.time()
        self.client = self._make_client(client_id or f"alex-{world}-{effector}-{self.instance}", keepalive)

    # -- MQTT ------------------------------------------------------------------------------------------

    def _t(self, kind: str, name: str | None = None) -> str:
        return topics.topic(self.world, kind, name or self.effector)

    def _make_client(self, client_id: str, keepalive: int) -> mqtt.Client:
        c = make_client(self.broker, client_id)
        c.will_set(self._t("status"), topics.encode(self._status(False, "connection lost")), topics.QOS, retain=True)
        c.on_connect, c.on_subscribe, c.on_message = self._on_connect, self._on_subscribe, self._on_message
        c.on_disconnect, c.on_publish = self._on_disconnect, self._on_publish
        c.on_connect_fail = lambda *_: self._warn.warn("connect", f"cannot reach the broker {self.broker.url()}; retrying")
        self._keepalive = keepalive
        return c

    def _on_connect(self, client: mqtt.Client, _u: Any, _f: Any, reason: Any, _p: Any) -> None:
        if reason.is_failure:
            name = str(reason)
            if name in _CREDENTIALS:
                self._refuse(REFUSED_CREDENTIALS, f"broker {self.broker.url()} refused the credentials: {name}")
            else:
                log.warning("broker %s refused the connection: %s; retrying", self.broker.url(), name)
            return
        obs = [self._t("obs", s) for s in self.sensors] if self.sensors else [self._t("obs", "+")]
        wanted = obs + [self._t("tutor"), self._t("ctl"), self._t("status")]
        _rc, mid = client.subscribe([(t, topics.QOS) for t in wanted])
        self._pending_subs[mid] = wanted
        log.info("connected to %s as %s/%s", self.broker.url(), self.world, self.effector)

    def _on_subscribe(self, client: mqtt.Client, _u: Any, mid: int, reasons: list, _p: Any) -> None:
        wanted = self._pending_subs.pop(mid, [])
        refused = [(t, r) for t, r in zip(wanted, reasons) if r.is_failure]
        if refused:
            self._refuse(REFUSED_TOPICS, f"broker {self.broker.url()} refused the subscription to "
                                         f"{', '.join(t for t, _ in refused)}: {refused[0][1]}")
            return
        with self._lock:
            self._publish_status()
            self._publish_agents()
        self.connected.set()

    def _on_publish(self, _c: Any, _u: Any, _mid: int, reason: Any, _p: Any) -> None:
        # Mosquitto 2.0 grants any subscription and filters on delivery; what tells a device that its
        # credentials do not cover this world is the "Not authorized" of its first publish (its status).
        if reason.is_failure and str(reason) == "Not authorized":
            self._refuse(REFUSED_TOPICS, f"broker {self.broker.url()} refused the topics of world {self.world}"
                                         f" for these credentials (publish: {reason})")

    def _on_disconnect(self, _c: Any, _u: Any, _f: Any, reason: Any, _p: Any) -> None:
        self.connected.clear()
        if not self._stopping and self.exit_code is None:
            log.warning("lost the broker %s (%s); reconnecting", self.broker.url(), reason)

    def _refuse(self, code: int, why: str) -> None:
        log.error("%s", why)
        self.refusal, self.exit_code = why, code
        self._stopping = True
        self._done.set()
        self.client.disconnect()

    def _on_message(self, _c: Any, _u: Any, msg: mqtt.MQTTMessage) -> None:
        try:
            kind, name = topics.split(self.world, msg.topic)
            limit = topics.MAX_SNAPSHOT if kind == "ctl" else topics.MAX_PAYLOAD
            message = topics.decode(msg.payload, limit)
            with self._lock:
                if kind == "obs":
                    self._keep_reading(name, topics.reading(message))
                elif kind == "tutor":
                    self._decide(topics.cue(message))
                elif kind == "ctl":
                    self._command(*topics.command(message))
                elif kind == "status" and name == self.effector:
                    self._another(message)
                    return
                self._housekeeping()
        except (PayloadError, ValueError, TypeError) as e:
            self.ignored += 1
            self._warn.warn(msg.topic, f"ignored a message on {msg.topic}: {e}")
        except Exception:  # noqa: BLE001 - a device goes on deciding whatever one message did
            self.ignored += 1
            log.exception("ignored a message on %s after an unexpected error", msg.topic)

    def _another(self, status: Mapping[str, Any]) -> None:
        """A status on this effector's topic: this device's own, a predecessor's will, or a newcomer's."""
        other = status.get("instance")
        if other == self.instance or status.get("online") is not True:
            return
        started = status.get("started")
        if isinstance(started, (int, float)) and (started, str(other)) > (self.started, self.instance):
            self._refuse(TAKEN_OVER, f"another device (pid {status.get('pid')}) came online as {self.world}/"
                                     f"{self.effector}: this one stops")

    # -- the decision ----------------------------------------------------------------------------------

    def _keep_reading(self, sensor: str, reading: Reading) -> None:
        now = self.clock()
        if sensor not in self._readings and len(self._readings) >= topics.MAX_SENSORS:
            # Room for a new sensor: forget the ones not heard from for longer than stale_after.
            for name, (_r, at) in list(self._readings.items()):
                if now - at > self.stale_after:
                    del self._readings[name]
            if len(self._readings) >= topics.MAX_SENSORS:
                raise PayloadError(f"sensor {sensor!r} would be one more than the {topics.MAX_SENSORS} heard lately")
        self._readings[sensor] = (reading, now)

    def observations(self, run: str, step: int) -> dict[str, float]:
        """What the learner sees at ``step`` of ``run``: that step's readings and the fresh free-running ones."""
        now, out = self.clock(), {}
        for reading, at in self._readings.values():
            if reading.step is None:
                if now - at <= self.stale_after:
                    out.update(reading.values)
            elif reading.run == run and reading.step == step:
                out.update(reading.values)
        return out

    def _decide(self, cue: Cue) -> None:
        if cue.run == self._run and cue.step <= self._last_step:
            return  # a duplicate (QoS 1) or a cue that came too late: each step of a run is decided once
        obs = self.observations(cue.run, cue.step)
        if cue.ask:
            if self._last_ask == (cue.run, cue.step, cue.guess):
                return
            proposal = _plain(self.learner.propose(obs, guess=cue.guess))
            self._last_ask = (cue.run, cue.step, cue.guess)
            self._publish("act", {"run": cue.run, "step": cue.step, "ask": True, "guess": cue.guess,
                                  "proposal": proposal})
            return
        learner = self.learner
        # ValueError (bad action or reading): nothing changed
        action = _plain(learner.step(obs, cue.action, follow=cue.follow and cue.action is None))
        self._run, self._last_step = cue.run, cue.step
        self.decisions += 1
        self._dirty = True
        d = learner.last_decision
        self._publish("act", {
            "run": cue.run, "step": cue.step, "action": action, "source": d.source if d else "none",
            "created": d.created if d else None, "agents": learner.agent_count,
            "created_count": learner.created_count, "destroyed_count": learner.destroyed_count,
            "signals": sorted(obs), "decision": decision_fields(d) if d else None,
        })

    def _command(self, cmd: str, snapshot: Any) -> None:
        if cmd == "save":
            self.save()
            self._publish_status()
        elif cmd == "agents":
            self._publish_agents()
        elif cmd == "stop":
            self.request_stop()
        elif cmd == "forget":
            self.learner = self.learner.clone()
            self._changed()
        elif cmd == "load":
            self.learner = Alex.from_dict(snapshot)  # ValueError: the learner stays as it was
            self._changed()

    def _changed(self) -> None:
        """A new learner (forget, load): saved and shown at once; the steps already decided stay decided."""
        self._dirty = True
        self.save()
        self._publish_agents()
        self._publish_status()

    def _housekeeping(self) -> None:
        now = time.monotonic()
        if self._dirty and now - self._saved_at >= self.save_every_s:
            self.save()
        if self.agents_every_s and now - self._agents_at >= self.agents_every_s and self._dirty_agents:
            self._publish_agents()
        if now - self._status_at >= self.status_every_s:
            self._publish_status()

    # -- publishing ------------------------------------------------------------------------------------

    def _publish(self, kind: str, message: Mapping[str, Any], retain: bool = False) -> None:
        self.client.publish(self._t(kind), topics.encode(message), topics.QOS, retain=retain)

    def _status(self, online: bool, reason: str | None = None) -> dict[str, Any]:
        out = {"online": online, "world": self.world, "effector": self.effector, "pid": os.getpid(),
               "instance": self.instance, "started": self.started,
               "decisions": self.decisions, "agents": self.learner.agent_count, "ignored": self.ignored,
               "saved_decisions": self.saved_decisions, "sensors": list(self.sensors) if self.sensors else None}
        if reason:
            out["reason"] = reason
        return out

    def _publish_status(self, online: bool = True, reason: str | None = None) -> None:
        self._status_at = time.monotonic()
        self._publish("status", self._status(online, reason), retain=True)

    @property
    def _dirty_agents(self) -> bool:
        return self._agents_decisions != self.decisions

    def _publish_agents(self) -> None:
        self._agents_at = time.monotonic()
        self._agents_decisions = self.decisions
        self._publish("agents", self.learner.to_dict(), retain=True)

    # -- life ------------------------------------------------------------------------------------------

    def save(self) -> bool:
        """Write the snapshot file now (nothing without one). A file that cannot be written (disk full,
        no permission) is logged and tried again at the next save: the device goes on deciding."""
        with self._lock:
            self._saved_at = time.monotonic()
            if self.snapshot is None:
                return False
            try:
                save_learner(self.learner, self.snapshot)
            except OSError as e:
                self._warn.warn("save", f"cannot save the snapshot {self.snapshot}: {e}")
                return False
            self.saved_decisions, self._dirty = self.decisions, False
            return True

    def start(self) -> AlexDevice:
        """Connect and run in paho's background thread (several devices can share a process)."""
        self.client.connect_async(self.broker.host, self.broker.port, self._keepalive)
        self.client.loop_start()
        threading.Thread(target=self._housekeeper, name=f"alex-device-{self.world}-{self.effector}", daemon=True).start()
        return self

    def _housekeeper(self) -> None:
        """Saves and publishes also when no message comes (the last decisions of a run, a quiet world)."""
        while not self._stopping:
            time.sleep(0.2)
            if self.client.is_connected() and not self._stopping:
                with self._lock:
                    self._housekeeping()

    def serve(self) -> int:
        """Connect and run until a stop (command or :meth:`request_stop`) or a refusal; the exit code.

        paho's network thread takes the messages; this thread only waits, so that a signal handler
        calling :meth:`request_stop` never interrupts a decision half-way.
        """
        self._serving = True
        self.start()
        while not self._done.wait(0.5):
            pass
        self.close()
        return self.exit_code if self.exit_code is not None else STOPPED

    def request_stop(self) -> None:
        """Ask the device to stop (safe from a signal handler or a paho callback)."""
        self._done.set()
        if not self._serving:
            threading.Thread(target=self.close, daemon=True).start()

    def stop(self) -> None:
        """Save, say offline and disconnect, after the decision under way (not from a paho callback)."""
        if self._stopping:
            return
        self._stopping = True
        with self._lock:
            self.save()
            if self.client.is_connected():
                self._publish_agents()
                info = self.client.publish(self._t("status"), topics.encode(self._status(False, "stopped")),
                                           topics.QOS, retain=True)
                if threading.current_thread() is not getattr(self.client, "_thread", None):
                    try:
                        info.wait_for_publish(timeout=2.0)
                    except (RuntimeError, ValueError):
                        pass
        self.client.disconnect()

    def _finish(self) -> None:
        if self.exit_code is None:
            self.exit_code = STOPPED
            with self._lock:
                if self._dirty:
                    self.save()

    def close(self) -> None:
        """After :meth:`start`: stop and wait for the thread."""
        self.stop()
        self.client.loop_stop()
        self._finish()
