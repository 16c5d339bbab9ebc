"""How much faster than real time the headless rover experiment runs, and where its time goes.

Runs ``sim.experiments.rover.run(seed=0)``, by default the paper's 25 simulated minutes (5 of
demonstration, 5 of supervised autonomy, 3 windows of 5 of autonomy: 6,000 decisions), and prints its
wall time, the simulated time and their ratio. Target: at least 100x faster than real time (the whole
experiment in under 15 s).

The split: the same number of bare ``Arena.step`` calls, driven by the collector tutor (pure physics
and camera, the tutor's share measured apart), against the rest of the experiment's time ("learners+": the two
learners, and the bookkeeping of the phases).

Run: ``python bench/rover_speed.py``.
"""

from __future__ import annotations

import argparse
import time

from sim.arena import Arena
from sim.experiments import rover
from sim.tutors import CollectorTutor

TARGET = 100.0


def best_of(fn, repeats: int) -> float:
    """Best wall time of ``repeats`` calls, in seconds."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def physics(steps: int, seed: int) -> tuple[float, float]:
    """Seconds for ``steps`` collector-driven arena steps, and for the tutor's decisions alone."""
    arena, tutor = Arena(), CollectorTutor()
    obs, _ = arena.reset(seed=seed)
    commands, frames = [], []
    t = time.perf_counter()
    for _ in range(steps):
        frames.append(obs)
        command = tutor(obs)
        commands.append(command)
        obs, *_ = arena.step(command)
    total = time.perf_counter() - t
    tutor.reset()
    t = time.perf_counter()
    for obs in frames:
        tutor(obs)
    return total, time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tutor", choices=rover.TUTORS, default="collector")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()
    minute = rover.STEPS_PER_MINUTE
    steps = rover.WINDOW_MINUTES * minute * (1 + 1 + 3)  # demonstration, supervision, 3 autonomy windows
    simulated = steps * Arena.STEP_S

    result: list[rover.Result] = []
    wall = best_of(lambda: result.append(rover.run(seed=args.seed, tutor=args.tutor)), args.repeats)
    bare = [physics(steps, args.seed) for _ in range(args.repeats)]
    arena_s = min(b[0] for b in bare)
    tutor_s = min(b[1] for b in bare)
    physics_s = arena_s - tutor_s
    rest_s = max(0.0, wall - physics_s)
    ratio = simulated / wall

    r = result[-1]
    print(f"rover experiment, seed {args.seed}, {args.tutor} tutor: {steps} decisions, "
          f"boxes {r.tutor_boxes} (tutor) / {r.alex_boxes} (ALEX)")
    print(f"{'simulated s':>12} {'wall s':>8} {'sim/wall':>9} {'target':>7}")
    print(f"{simulated:>12.0f} {wall:>8.2f} {ratio:>8.0f}x {TARGET:>6.0f}x  {'ok' if ratio >= TARGET else 'SLOW'}")
    print(f"{'split':>12} {'wall s':>8} {'share':>9} {'us/step':>8}")
    for name, seconds in (("physics", physics_s), ("tutor", tutor_s), ("learners+", rest_s - tutor_s)):
        print(f"{name:>12} {seconds:>8.2f} {seconds / wall:>8.0%} {seconds / steps * 1e6:>8.0f}")


if __name__ == "__main__":
    main()
