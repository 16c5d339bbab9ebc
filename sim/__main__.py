"""``python -m sim``: the paper's experiments, headless."""

from __future__ import annotations

import argparse
import json
import sys

from .experiments import mountain_car, rover, rover_devices


def _bounded(kind: type, lo: float, hi: float, what: str):
    """An argparse type: a ``kind`` number in [``lo``, ``hi``], or an error that names ``what``."""

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be in [{lo:g}, {hi:g}], not {text}")
        return v

    return parse


_minutes = _bounded(float, 0, 600, "a number of minutes")
_count = _bounded(int, 0, 100, "a whole number of windows")


def _mountain_car(args: argparse.Namespace) -> int:
    result, learner, demo, _alone = mountain_car.run_full(args.seed)
    fields = result.to_dict()
    if args.plot:
        from .plots import policy_figure
        from .tutors import mountain_car_tutor

        policy_figure(learner, mountain_car_tutor, args.plot, trajectory=(demo.positions, demo.velocities))
        fields["plot"] = args.plot
    if args.json:
        print(json.dumps(fields))
    else:
        print(f"tutor_steps  {result.tutor_steps}   (demonstration from position -0.5, velocity 0)")
        reached = "" if result.alex_reached else f"   (goal NOT reached in {mountain_car.MAX_STEPS} steps)"
        print(f"alex_steps   {result.alex_steps}{reached}")
        print(f"agents       {result.agents}   (created {result.created}, destroyed {result.destroyed})")
        widths = ", ".join(f"{k} {v:.4f}" for k, v in result.median_width.items())
        print(f"median range width / observed domain: {widths}")
        if args.plot:
            print(f"plot         {args.plot}")
    return 0 if result.alex_reached else 1


def _rover(args: argparse.Namespace) -> int:
    if args.broker:
        return _rover_on_broker(args)
    traces: dict = {} if args.plot else None  # type: ignore[assignment]
    snapshots: dict = {} if args.plot else None  # type: ignore[assignment]
    result = rover.run(args.seed, args.tutor, args.supervise, args.windows, progress=rover.progress_bar(),
                       traces=traces, snapshots=snapshots, reference=args.reference)
    fields = result.to_dict()
    if args.plot:
        fields["plots"] = _rover_plots(args.plot, result, traces["demonstration"], snapshots)
    return _rover_report(args, result, fields)


def _rover_report(args: argparse.Namespace, result: rover.Result, fields: dict) -> int:
    if args.json:
        print(json.dumps(fields))
        return 0
    print(f"tutor_boxes  {result.tutor_boxes}   ({args.tutor} tutor, 5-minute demonstration)")
    print(f"corrections  {result.corrections}   ({args.supervise:g} supervised minutes)")
    print(f"alex_boxes   {result.alex_boxes}   (5-minute windows of complete autonomy)")
    if result.tutor_windows is not None:
        print(f"tutor_windows {result.tutor_windows}   (the tutor itself in the same windows)")
    print(f"agents       {result.agents}   (created {result.created}, destroyed {result.destroyed})")
    if args.tutor == "human":
        print(f"mistakes     {result.mistakes} steps; agents born on them: {result.mistake_agents}")
    for path in fields.get("plots", []):
        print(f"plot         {path}")
    if "devices" in fields:
        d = fields["devices"]
        late = ", ".join(f"{w} {n}" for w, n in d["late"].items())
        print(f"devices      {d['broker']} world {d['world']}: {d['steps']} steps, late decisions {late}"
              f" (deadline {d['deadline_s']:g} s), round trip p50 {d['round_trip_ms']['p50']} ms"
              f" p99 {d['round_trip_ms']['p99']} ms")
    return 0


def _rover_on_broker(args: argparse.Namespace) -> int:
    """``--broker``: the same experiment, each wheel an ``alex-device`` on that broker."""
    if args.plot:
        print("python -m sim rover: --plot needs each agent's ranges at its birth, which stay on the devices;"
              " run it without --broker", file=sys.stderr)
        return 2
    try:
        result, info = rover_devices.run(args.seed, args.tutor, args.supervise, args.windows, args.broker,
                                         world=args.world, deadline=args.deadline, external=args.external_devices,
                                         reference=args.reference, progress=rover.progress_bar())
    except (ValueError, ConnectionError, TimeoutError) as e:
        print(f"python -m sim rover: {e}", file=sys.stderr)
        return 2
    fields = result.to_dict()
    fields["devices"] = info
    return _rover_report(args, result, fields)


def _rover_plots(prefix: str, result: rover.Result, demo: rover.Trace, at_end: dict) -> list[str]:
    from .arena import OBSERVATIONS, Arena
    from .plots import agent_ranges_figure, boxes_figure, rover_trajectory_figure

    paths = [f"{prefix}-trajectory.png", f"{prefix}-boxes.png", f"{prefix}-agent.png"]
    rover_trajectory_figure(demo.x, demo.y, demo.created, paths[0], size=Arena.SIZE, blue=Arena.BLUE)
    boxes_figure(result.tutor_boxes, result.alex_boxes, paths[1], corrections=result.corrections,
                 tutor_windows=result.tutor_windows)
    # Figure 10: the left wheel's most selected agent that sees both artefacts and lived to the end.
    alive = at_end["left"]
    full = [a for a in alive.values() if set(a.ranges) == set(OBSERVATIONS) and a.id in demo.born["left"]]
    pool = full or [a for a in alive.values() if a.id in demo.born["left"]]
    if pool:
        agent = max(pool, key=lambda a: (a.selections, -a.id))
        agent_ranges_figure(demo.born["left"][agent.id], dict(agent.ranges), paths[2],
                            title=f"Figure 10: left-wheel agent {agent.id} (action {agent.action:g}), "
                                  "birth vs end of demonstration")
    else:
        paths.pop()
    return paths


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one experiment."""
    parser = argparse.ArgumentParser(prog="python -m sim", description=__doc__)
    sub = parser.add_subparsers(dest="experiment", required=True)
    mc = sub.add_parser("mountain-car", help="paper 4.1: one demonstration, then ALEX alone")
    mc.add_argument("--seed", type=int, default=0, help="seed of the learner (default 0)")
    mc.add_argument("--json", action="store_true", help="print one JSON object")
    mc.add_argument("--plot", metavar="FILE.png", help="draw the paper's Figures 4 and 6 side by side")
    mc.set_defaults(func=_mountain_car)
    rv = sub.add_parser("rover", help="paper 4.2: demonstration, supervised autonomy, then windows of autonomy")
    rv.add_argument("--seed", type=int, default=0, help="seed of the arena, the tutor and the learners (default 0)")
    rv.add_argument("--tutor", choices=rover.TUTORS, default="collector", help="scripted tutor (default collector)")
    rv.add_argument("--supervise", type=_minutes, default=5.0, metavar="MINUTES",
                    help="minutes of supervised autonomy after the demonstration (default 5; 0 skips it)")
    rv.add_argument("--windows", type=_count, default=3, metavar="K",
                    help="5-minute windows of complete autonomy (default 3)")
    rv.add_argument("--reference", action="store_true",
                    help="also run the tutor alone through the same windows (its own boxes per window)")
    rv.add_argument("--json", action="store_true", help="print one JSON object")
    rv.add_argument("--plot", metavar="PREFIX", help="write PREFIX-trajectory.png, PREFIX-boxes.png, PREFIX-agent.png")
    rv.add_argument("--broker", metavar="mqtt://HOST:PORT",
                    help="each wheel's learner an alex-device process on this MQTT broker (same JSON, plus 'devices')")
    rv.add_argument("--world", help="with --broker: the world's name on the broker (default rover-SEED-xxxxxx)")
    rv.add_argument("--deadline", type=_bounded(float, 0.001, 60, "a number of seconds"), default=rover_devices.DEADLINE_S,
                    metavar="SECONDS", help="with --broker: a wheel's decision later than this keeps its last command")
    rv.add_argument("--external-devices", action="store_true",
                    help="with --broker: the devices are already running (alex-device ... --world W); do not start them")
    rv.set_defaults(func=_rover)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
