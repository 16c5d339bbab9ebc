"""``python -m sim``: the paper's experiments, headless."""

from __future__ import annotations

import argparse
import json
import sys

from .experiments import mountain_car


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


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one experiment."""
    parser = argparse.ArgumentParser(prog="python -m sim", description=__doc__)
    sub = parser.add_subparsers(dest="experiment", required=True)
    mc = sub.add_parser("mountain-car", help="paper 4.1: one demonstration, then ALEX alone")
    mc.add_argument("--seed", type=int, default=0, help="seed of the learner (default 0)")
    mc.add_argument("--json", action="store_true", help="print one JSON object")
    mc.add_argument("--plot", metavar="FILE.png", help="draw the paper's Figures 4 and 6 side by side")
    mc.set_defaults(func=_mountain_car)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
