"""``alex-device --broker mqtt://HOST:PORT --world W --effector NAME [--snapshot FILE]``: one effector's ALEX.

The credentials are the URL's (``mqtt://user:password@host:port``), or its user with the password read
from ``--password-file`` or the ``ALEX_MQTT_PASSWORD`` environment variable (so that it is not on the
command line). Exit codes: 0 stopped (SIGTERM, SIGINT or a ``stop`` command; the snapshot is saved),
1 bad arguments or snapshot, 2 credentials refused, 3 the world's topics refused by the broker's ACL,
4 another device came online as the same world and effector (the newcomer stays).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path
from typing import Any

from alex import Interval

from . import topics
from .device import AlexDevice
from .topics import Broker


def parse_actions(spec: str) -> Interval | tuple[Any, ...]:
    """``LOW:HIGH`` is an interval of numbers; ``A,B,C`` a set of actions (numbers where they read as such).

    >>> parse_actions("-100:100")
    Interval(low=-100.0, high=100.0)
    >>> parse_actions("-1,0,1")
    (-1, 0, 1)
    """
    def value(text: str) -> Any:
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    if ":" in spec:
        low, _, high = spec.partition(":")
        try:
            return Interval(float(low), float(high))
        except ValueError as e:
            raise argparse.ArgumentTypeError(f"actions {spec!r}: {e}") from None
    items = tuple(value(t.strip()) for t in spec.split(",") if t.strip())
    if not items:
        raise argparse.ArgumentTypeError(f"actions must be LOW:HIGH or A,B,C, not {spec!r}")
    return items


def _name(kind: str):
    def parse(text: str) -> str:
        try:
            return topics.check_name(kind, text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    return parse


def _broker(text: str) -> Broker:
    try:
        return Broker.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not 0 <= v <= 3600:
        raise argparse.ArgumentTypeError(f"seconds must be in [0, 3600], not {text}")
    return v


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="alex-device", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--broker", type=_broker, required=True, help="mqtt://[user[:password]@]host[:port]")
    p.add_argument("--world", type=_name("world"), required=True, help="the world's name (topics alex/<world>/...)")
    p.add_argument("--effector", type=_name("effector"), required=True, help="the effector this device controls")
    p.add_argument("--snapshot", type=Path, help="the learner's file: loaded if it exists, saved while learning")
    p.add_argument("--sensor", type=_name("sensor"), action="append", dest="sensors",
                   help="a sensor to listen to (repeat; default every sensor of the world)")
    p.add_argument("--password-file", type=Path, help="the broker password, for the URL's user")
    g = p.add_argument_group("a new learner (ignored when the snapshot file exists: it has its own)")
    g.add_argument("--seed", type=int, help="makes every choice of the learner deterministic")
    g.add_argument("--actions", type=parse_actions, help="LOW:HIGH (amounts) or A,B,C (choices)")
    g.add_argument("--tolerance", type=float, default=0.0, help="numeric actions within it are the same action")
    t = p.add_argument_group("timing")
    t.add_argument("--stale", type=_seconds, default=1.0, help="free-running readings count for this long (s)")
    t.add_argument("--save-every", type=_seconds, default=5.0, help="save at most this often while learning (s)")
    t.add_argument("--agents-every", type=_seconds, default=1.0,
                   help="publish the agents at most this often (s; 0: only on request and at exit)")
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format=f"%(asctime)s alex-device {args.world}/{args.effector} %(levelname)s %(message)s")
    broker = args.broker
    if broker.username and broker.password is None:
        password = os.environ.get("ALEX_MQTT_PASSWORD")
        if args.password_file:
            try:
                password = args.password_file.read_text().strip()
            except OSError as e:
                print(f"alex-device: cannot read the password file: {e}", file=sys.stderr)
                return 1
        broker = Broker(broker.host, broker.port, broker.username, password)
    params: dict[str, Any] = {"seed": args.seed, "action_tolerance": args.tolerance}
    if args.actions is not None:
        params["action_space"] = args.actions
    try:
        device = AlexDevice(broker, args.world, args.effector, snapshot=args.snapshot, params=params,
                            sensors=args.sensors, stale_after=args.stale, save_every_s=args.save_every,
                            agents_every_s=args.agents_every)
    except ValueError as e:
        print(f"alex-device: {e}", file=sys.stderr)
        return 1
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: device.request_stop())
    logging.getLogger(__name__).info("%s agents%s", device.learner.agent_count,
                                     f", snapshot {args.snapshot}" if args.snapshot else "")
    code = device.serve()
    if device.refusal:
        print(f"alex-device: {device.refusal}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
