"""How far the decision cycle is from the cost of one bare numpy pass over the agents' bounds.

For learners of 10, 100, 1,000 and 10,000 Context agents on 8 signals, prints microseconds per
``step`` without a tutor action (a decision) and with one (a decision with learning) beside the cost of
one bare numpy pass ``((lo <= x) & (x <= hi)).all(axis=1)`` over the same agents x signals bounds,
measured in the same run, and their ratios. Targets: within 3x for a decision and 5x for a decision with
learning, at 1,000 agents and above.

The observations are drawn around the agents' own creation points, so a step meets the usual case of a
few valid agents; a second column gives the cost when nothing is valid (the nearest-agent fallback).

Run: ``make bench`` or ``python bench/decision_cycle.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from alex import Alex

SIGNALS = [f"s{i}" for i in range(8)]


def tutor(x: np.ndarray) -> int:
    return int(np.sign(x[0] + x[1] - x[2]))


def grow(n_agents: int, seed: int = 0) -> Alex:
    """A learner taught by a fixed tutor on random situations until it has ``n_agents`` agents."""
    rng = np.random.default_rng(seed)
    learner = Alex(seed=seed)
    while len(learner._store.ids[: learner._store.n]) < n_agents:
        x = rng.uniform(-1, 1, len(SIGNALS))
        learner.step(dict(zip(SIGNALS, x.tolist())), tutor(x))
    return learner


def per_call(fn, items, repeats: int = 5) -> float:
    """Best of ``repeats`` mean times per call, in microseconds."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, (time.perf_counter() - t) / len(items))
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[10, 100, 1000, 10000])
    parser.add_argument("--calls", type=int, default=400)
    args = parser.parse_args()
    print(f"{'agents':>7} {'floor us':>9} {'decide us':>10} {'ratio':>6} {'learn us':>9} {'ratio':>6} {'fallback us':>12}")
    for n in args.sizes:
        learner = grow(n)
        store = learner._store
        rng = np.random.default_rng(1)
        origins = store.origin[: store.n]
        picks = origins[rng.integers(0, store.n, args.calls)]
        near = picks + rng.normal(0, 0.002, picks.shape)
        obs = [dict(zip(SIGNALS, row.tolist())) for row in near]
        far = [dict(zip(SIGNALS, rng.uniform(-3, 3, len(SIGNALS)).tolist())) for _ in range(args.calls)]
        lo = np.ascontiguousarray(store.lo[: store.n])
        hi = np.ascontiguousarray(store.hi[: store.n])
        xs = [np.array(list(o.values())) for o in obs]
        floor = per_call(lambda x: ((lo <= x) & (x <= hi)).all(axis=1), xs)
        decide = per_call(learner.step, obs)
        fallback = per_call(learner.step, far)
        snapshot = learner.to_dict()
        teach = [(o, tutor(np.array(list(o.values())))) for o in obs]

        def learn(item, lr=[Alex.from_dict(snapshot)]):  # noqa: B006 - one learner per size
            lr[0].step(item[0], item[1])

        learn_us = per_call(learn, teach, repeats=1)
        print(f"{n:>7} {floor:>9.1f} {decide:>10.1f} {decide / floor:>6.2f} {learn_us:>9.1f} {learn_us / floor:>6.2f}"
              f" {fallback:>12.1f}")


if __name__ == "__main__":
    main()
