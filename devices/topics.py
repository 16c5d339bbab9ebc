"""The topic scheme and the payloads that devices, sensors and worlds exchange over an MQTT broker.

Every topic of a world ``W`` is under ``alex/W/``; every payload is one JSON object (UTF-8).

=============================== ========= ======== ================================================
topic                           QoS       retained payload
=============================== ========= ======== ================================================
``alex/W/obs/<sensor>``         1         no       ``{"values": {signal: number}, "run"?, "step"?}``
``alex/W/tutor/<effector>``     1         no       ``{"run", "step", "action": value | null}``, or
                                                   ``{"run", "step", "ask": true}``
``alex/W/act/<effector>``       1         no       ``{"run", "step", "action", "source", "created",
                                                   "agents", "created_count", "destroyed_count",
                                                   "signals"}``; to an ask ``{"run", "step", "ask":
                                                   true, "proposal"}``
``alex/W/agents/<effector>``    1         yes      the learner's snapshot (``Alex.to_dict()``), at
                                                   most once a second and on exit
``alex/W/status/<effector>``    1         yes      ``{"online", "pid", "decisions", "agents",
                                                   "ignored", "saved_decisions", ...}``; the broker
                                                   publishes ``{"online": false, "reason":
                                                   "connection lost"}`` as the device's will
``alex/W/ctl/<effector>``       1         no       ``{"cmd": "save" | "stop" | "agents" | "forget"}``
                                                   or ``{"cmd": "load", "snapshot": {...}}``
=============================== ========= ======== ================================================

**Lock-step.** A world (a simulation, the server) publishes, for its step ``n`` of run ``R``, each
sensor's reading tagged ``"run": R, "step": n``, then one tutor message per effector (``"action":
null`` when the tutor is idle). The tutor message is the effector's cue to decide: it takes the
readings tagged with that run and step, adds every *free-running* reading (one without a step, from a
sensor that is its own device on its own clock) received in the last ``stale_after`` seconds, and
answers on ``act``. A sensor that sees nothing publishes ``"values": {}``; a sensor that stops
publishing is, after ``stale_after``, an absent signal; a new one is a new signal, as for
:class:`alex.Alex` itself.

**Why QoS 1** on the decision path: a lost message is a lost step, and the run and step tags make a
duplicate harmless (an effector decides each step of a run once). ``agents`` and ``status`` are retained
so that a viewer that subscribes late sees the latest at once.

Anything that does not fit (not JSON, not an object, larger than :data:`MAX_PAYLOAD`, a non-finite or
non-numeric reading, a bad name, a step that is not a whole number) raises :class:`PayloadError`, whose
message names what is wrong; devices log it and go on.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any
from urllib.parse import unquote, urlsplit

PREFIX = "alex"
QOS = 1
#: Largest payload a device reads on ``obs``, ``tutor`` and ``ctl`` (a ``load`` snapshot may be larger).
MAX_PAYLOAD = 64 * 1024
MAX_SNAPSHOT = 16 * 1024 * 1024
MAX_SIGNALS = 64
#: Sensors an effector keeps a reading of at once (a flood of new sensor names cannot grow it further).
MAX_SENSORS = 64
#: World, sensor, effector and signal names: no MQTT wildcard or separator, nothing a shell would mangle.
NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")
COMMANDS = ("save", "stop", "agents", "forget", "load")


class PayloadError(ValueError):
    """A message that does not fit its topic; the message says what is wrong."""


def check_name(kind: str, name: str) -> str:
    """``name`` if it is a valid world, sensor, effector or signal name, else ``ValueError`` naming it."""
    if not isinstance(name, str) or not NAME.match(name):
        raise ValueError(f"{kind} name must be 1-64 letters, digits, '_', '.' or '-' (not starting with"
                         f" '.' or '-'), not {name!r}")
    return name


def topic(world: str, kind: str, name: str) -> str:
    """``alex/<world>/<kind>/<name>``."""
    return f"{PREFIX}/{world}/{kind}/{name}"


def split(world: str, topic_name: str) -> tuple[str, str]:
    """``(kind, name)`` of a topic of ``world``; ``PayloadError`` for any other topic."""
    parts = topic_name.split("/")
    if len(parts) != 4 or parts[0] != PREFIX or parts[1] != world:
        raise PayloadError(f"topic {topic_name!r} is not alex/{world}/<kind>/<name>")
    return parts[2], parts[3]


@dataclass(frozen=True)
class Broker:
    """Where the broker is, and the credentials to give it (from ``mqtt://[user[:password]@]host[:port]``)."""

    host: str
    port: int = 1883
    username: str | None = None
    password: str | None = None

    @classmethod
    def parse(cls, url: str) -> Broker:
        """The broker of an ``mqtt://`` URL; ``ValueError`` naming what is wrong."""
        parts = urlsplit(url)
        if parts.scheme != "mqtt":
            raise ValueError(f"broker must be an mqtt://host:port URL, not {url!r}")
        if not parts.hostname:
            raise ValueError(f"broker URL {url!r} has no host")
        try:
            port = parts.port or 1883
        except ValueError:
            raise ValueError(f"broker URL {url!r} has a bad port") from None
        if parts.path not in ("", "/") or parts.query or parts.fragment:
            raise ValueError(f"broker URL {url!r} must be only mqtt://[user[:password]@]host[:port]")
        user = unquote(parts.username) if parts.username else None
        password = unquote(parts.password) if parts.password is not None else None
        return cls(parts.hostname, port, user, password)

    def url(self) -> str:
        """The URL without the password (for logs and results)."""
        who = f"{self.username}@" if self.username else ""
        return f"mqtt://{who}{self.host}:{self.port}"


def encode(message: Mapping[str, Any]) -> bytes:
    """One compact JSON object; floats are written exactly (a reading goes through unchanged)."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode()


def _reject_constant(name: str) -> float:
    raise PayloadError(f"{name} is not a finite number")


def decode(payload: bytes, limit: int = MAX_PAYLOAD) -> dict[str, Any]:
    """The JSON object of a payload; ``PayloadError`` if it is too large, not JSON or not an object."""
    if len(payload) > limit:
        raise PayloadError(f"payload of {len(payload)} bytes is over the limit of {limit}")
    try:
        message = json.loads(payload.decode("utf-8"), parse_constant=_reject_constant)
    except PayloadError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise PayloadError(f"payload is not JSON: {str(e)[:80]}") from None
    if not isinstance(message, dict):
        raise PayloadError(f"payload must be a JSON object, not {type(message).__name__}")
    return message


def _number(what: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PayloadError(f"{what} must be a number, not {v!r}"[:160])
    f = float(v)
    if not math.isfinite(f):
        raise PayloadError(f"{what} must be finite, not {v!r}")
    return f


def _step(message: Mapping[str, Any], required: bool) -> tuple[str | None, int | None]:
    """The ``run`` and ``step`` tags of a message (both or neither)."""
    run, step = message.get("run"), message.get("step")
    if run is None and step is None and not required:
        return None, None
    if not isinstance(run, str) or not 0 < len(run) <= 64:
        raise PayloadError(f"run must be a string of 1-64 characters, not {run!r}"[:160])
    if isinstance(step, bool) or not isinstance(step, int) or step < 0:
        raise PayloadError(f"step must be a whole number >= 0, not {step!r}"[:160])
    return run, step


@dataclass(frozen=True)
class Reading:
    """One sensor message: its signal values, and its run and step when it belongs to a world's step."""

    values: dict[str, float]
    run: str | None = None
    step: int | None = None


def reading(message: Mapping[str, Any]) -> Reading:
    """Check an ``obs`` message."""
    values = message.get("values")
    if not isinstance(values, dict):
        raise PayloadError(f"values must be an object of signal: number, not {values!r}"[:160])
    if len(values) > MAX_SIGNALS:
        raise PayloadError(f"{len(values)} signals in one reading, over the limit of {MAX_SIGNALS}")
    out = {}
    for name, v in values.items():
        if not NAME.match(name):
            raise PayloadError(f"signal name {name!r} is not a valid name"[:160])
        out[name] = _number(f"signal {name}", v)
    run, step = _step(message, required=False)
    return Reading(out, run, step)


@dataclass(frozen=True)
class Cue:
    """One tutor message: decide (with the tutor's ``action``, ``None`` when idle) or only ``ask``.

    ``follow`` (deciding with no action): the world judged that what the effectors would do together is
    no command the tutor gave (:meth:`alex.Alex.step`'s ``follow``). ``guess`` (asking): ``False`` asks
    what the learner knows, ``None`` where it would guess (:meth:`alex.Alex.propose`'s ``guess``).
    """

    run: str
    step: int
    action: Any = None
    ask: bool = False
    follow: bool = False
    guess: bool = True


def cue(message: Mapping[str, Any]) -> Cue:
    """Check a ``tutor`` message (the action itself is checked by the learner against its action space)."""
    run, step = _step(message, required=True)
    ask, follow, guess = (message.get(k, d) for k, d in (("ask", False), ("follow", False), ("guess", True)))
    for k, v in (("ask", ask), ("follow", follow), ("guess", guess)):
        if not isinstance(v, bool):
            raise PayloadError(f"{k} must be true or false, not {v!r}"[:160])
    action = message.get("action")
    if action is not None:
        if isinstance(action, float) or isinstance(action, bool):
            _number("action", action)  # a bool or a non-finite number (1e999 reads as inf) is refused
        elif isinstance(action, int):
            pass
        elif not isinstance(action, str) or len(action) > 64:
            raise PayloadError(f"action must be a number, a short string or null, not {action!r}"[:160])
    return Cue(run, step, action, ask, follow, guess)  # type: ignore[arg-type]


def command(message: Mapping[str, Any]) -> tuple[str, Any]:
    """Check a ``ctl`` message: ``(cmd, snapshot or None)``."""
    cmd = message.get("cmd")
    if cmd not in COMMANDS:
        raise PayloadError(f"cmd must be one of {COMMANDS}, not {cmd!r}"[:160])
    snap = message.get("snapshot")
    if cmd == "load" and not isinstance(snap, dict):
        raise PayloadError("load needs a snapshot object")
    return cmd, snap
