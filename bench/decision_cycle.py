"""What one decision costs, beside what a user would use instead and beside the bare numpy floor.

Two tables, each measured in one run, every contender timed in interleaved rounds on the same inputs
(the best round's mean counts: this machine is shared and noisy, and the best round is the one least
disturbed):

1. **Mountain Car sizes.** ALEX taught by the paper's virtual tutor on the Mountain Car (also with the
   velocity absent on 20% of the steps, and with two noise signals), beside river's
   ``KNNClassifier(n_neighbors=1)`` (and river's Hoeffding tree) given the same demonstrated samples.
   The observations timed are those of the learner's own autonomous runs from unseen starts, so the
   usual mix of valid, validable and guessed decisions is met; the shares are printed. ``step`` is a
   decision with the tutor idle, ``propose`` what a policy map or a supervisor asks. Target: ALEX's
   ``step`` no slower than the KNN's ``predict_one``.
2. **Large learners.** Learners of 10 to 10,000 Context agents on 4, 8 and 32 signals, taught on random
   situations by a fixed linear tutor; microseconds per ``step`` without a tutor action near the agents
   (``decide``: a few valid), with one (``learn``), and far from every agent (``guess``: no agent valid
   or validable, the nearest acts), beside one bare numpy pass ``((lo <= x) & (x <= hi)).all(axis=1)``
   over the same agents x signals bounds, and the ratios. Target: a guess within 3x of the pass at
   1,000 and 10,000 agents.

3. **Where a step's time goes** (``--profile``): a learner of 1,000 agents on 8 signals (and 32) is
   taught near its agents and decides there, under :mod:`cProfile`; each of the learner's modules'
   own time (``perception``: the situation; ``exploitation`` and ``validity``: the decision;
   ``cooperation``: learning, with the merge attempt (``absorb``, ``merge``), the memory's checks
   (``memory``, ``other_than``) and the AVRT (``avrt``) named apart; ``percepts``: the relevance) as a
   share of the step, and the functions that cost most, so that the next change is measured, not guessed.

Run: ``make bench`` or ``python bench/decision_cycle.py`` (about 3 minutes; ``--quick``: 20 seconds;
``--profile``: only the profile, a minute).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from alex import Alex
from sim.mountain_car import MountainCar
from sim.tutors import mountain_car_tutor


def interleaved(contenders: dict[str, Callable[[Any], Any]], items: Sequence[Any], rounds: int) -> dict[str, float]:
    """Microseconds per call of each contender: the best of ``rounds`` rounds' means, the contenders
    taking turns within each round (in alternating order), so that the same disturbances meet all."""
    best = {k: np.inf for k in contenders}
    order = list(contenders.items())
    for r in range(rounds):
        for name, fn in order if r % 2 else order[::-1]:
            t = time.perf_counter()
            for it in items:
                fn(it)
            best[name] = min(best[name], (time.perf_counter() - t) / len(items) * 1e6)
    return best


# -- 1. Mountain Car sizes ----------------------------------------------------------------------------------


def mountain_car_learners(variant: str, demonstrations: int, seed: int = 0) -> tuple[Alex, Any, Any, list[dict], int]:
    """ALEX, river's 1-NN and Hoeffding tree taught the same ``demonstrations`` episodes; the
    observations of ALEX's own autonomous runs from three unseen starts (the decisions timed); and
    how many samples were demonstrated."""
    from river import neighbors, tree

    env = MountainCar(max_steps=400)
    rng = np.random.default_rng(seed)

    def sense(obs: dict[str, float]) -> dict[str, float]:
        o = dict(obs)
        if variant == "absent" and rng.random() < 0.2:
            del o["velocity"]
        elif variant == "noise":
            o["noise_a"], o["noise_b"] = (float(v) for v in rng.uniform(-1, 1, 2))
        return o

    learner = Alex(seed=seed, action_space={-1, 0, 1})
    knn, hoeffding = neighbors.KNNClassifier(n_neighbors=1), tree.HoeffdingTreeClassifier()
    samples = 0
    for k in range(demonstrations):
        obs, _ = env.reset(seed=1000 + k, options={"random": k > 0})
        while not env.done and env.steps < env.max_steps:
            o, action = sense(obs), mountain_car_tutor(obs)
            learner.step(o, action)
            knn.learn_one(o, action)
            hoeffding.learn_one(o, action)
            samples += 1
            obs, *_ = env.step(action)
    observations = []
    for k in range(3):
        driver = learner.clone_state()
        obs, _ = env.reset(seed=2000 + k, options={"random": True})
        while not env.done and env.steps < env.max_steps:
            o = sense(obs)
            observations.append(o)
            obs, *_ = env.step(driver.step(o) or 0)
    return learner, knn, hoeffding, observations, samples


def mountain_car_table(rounds: int) -> None:
    print("Mountain Car sizes: microseconds per decision, same demonstrated samples (river KNN window 1000)")
    print(f"{'task':<28} {'agents':>6} {'samples':>7} {'ALEX step':>9} {'propose':>8} {'KNN':>7} {'step/KNN':>8} "
          f"{'Hoeffding':>9}  ALEX decided from")
    for variant, demos in (("plain", 1), ("plain", 10), ("absent", 1), ("absent", 3), ("absent", 10), ("noise", 10)):
        learner, knn, hoeffding, observations, samples = mountain_car_learners(variant, demos)
        driver = learner.clone_state()  # decides along the runs, as in autonomy
        sources: Counter[str] = Counter()
        for o in observations:
            driver.step(o)
            sources[driver.last_decision.source] += 1
        driver = learner.clone_state()
        us = interleaved({"step": driver.step, "propose": learner.propose, "knn": knn.predict_one,
                          "hoeffding": hoeffding.predict_one}, observations, rounds)
        share = ", ".join(f"{k} {v / len(observations):.0%}" for k, v in sources.most_common())
        print(f"{variant + f', {demos} demonstration' + ('s' if demos > 1 else ''):<28} {len(learner.agents):>6} "
              f"{samples:>7} {us['step']:>9.1f} {us['propose']:>8.1f} {us['knn']:>7.1f} {us['step'] / us['knn']:>8.2f} "
              f"{us['hoeffding']:>9.1f}  {share}")


# -- 2. Large learners ----------------------------------------------------------------------------------------


def tutor(x: np.ndarray) -> int:
    return int(np.sign(x[0] + x[1] - x[2]))


def grow(n_agents: int, n_signals: int, seed: int = 0) -> Alex:
    """A learner with the library's defaults and ``n_agents`` agents, taught by a fixed tutor on random
    situations. It is grown with ``condense=False`` (a condensing learner creates agents only where it
    errs, and would take millions of situations to reach 10,000 of them), then read back from its
    snapshot with ``condense=True``: what is timed decides and learns as the default learner does."""
    rng = np.random.default_rng(seed)
    names = [f"s{i}" for i in range(n_signals)]
    learner = Alex(seed=seed, condense=False)
    while learner.created_count - learner.destroyed_count < n_agents:  # the living agents, counted cheaply
        for _ in range(max(1, (n_agents - learner.created_count + learner.destroyed_count) // 2)):
            x = rng.uniform(-1, 1, n_signals)
            learner.step(dict(zip(names, x.tolist())), tutor(x))
    snapshot = learner.to_dict()
    snapshot["params"]["condense"] = True
    return Alex.from_dict(snapshot)


def large_table(sizes: Sequence[tuple[int, int]], calls: int, rounds: int) -> None:
    print()
    print("Large learners: microseconds per step, beside one bare numpy pass over the same bounds")
    print(f"{'agents':>7} {'signals':>7} {'floor':>8} {'decide':>8} {'ratio':>6} {'learn':>8} {'ratio':>6} "
          f"{'guess':>8} {'ratio':>6}")
    for n, s in sizes:
        learner = grow(n, s)
        names = learner.signals
        rng = np.random.default_rng(1)
        agents = learner.agents
        origins = np.array([[a.origin.get(k, 0.0) for k in names] for a in agents])
        picks = origins[rng.integers(0, len(agents), calls)]
        near = [dict(zip(names, row.tolist())) for row in picks + rng.normal(0, 0.002, picks.shape)]
        far = [dict(zip(names, rng.uniform(-3, 3, s).tolist())) for _ in range(calls)]
        lo = np.array([[a.ranges[k].lo for k in names] for a in agents])
        hi = np.array([[a.ranges[k].hi for k in names] for a in agents])
        xs = [np.array(list(o.values())) for o in near]
        deciding, guessing = learner.clone_state(), learner.clone_state()
        for o in far:  # the far situations widen the domains once, before they are timed
            guessing.step(o)
        teach = [(o, tutor(np.array(list(o.values())))) for o in near]
        teacher = learner.clone_state()
        timed = interleaved({"floor": lambda i: ((lo <= xs[i]) & (xs[i] <= hi)).all(axis=1),
                             "decide": lambda i: deciding.step(near[i]),
                             "guess": lambda i: guessing.step(far[i])}, range(calls), rounds)
        learn_us = interleaved({"learn": lambda i: teacher.step(*teach[i])}, range(calls), 1)["learn"]
        f = timed["floor"]
        print(f"{n:>7} {s:>7} {f:>8.1f} {timed['decide']:>8.1f} {timed['decide'] / f:>6.2f} {learn_us:>8.1f} "
              f"{learn_us / f:>6.2f} {timed['guess']:>8.1f} {timed['guess'] / f:>6.2f}")
        assert guessing.last_decision is not None and guessing.last_decision.source == "guess"


# -- 3. Where a step's time goes ------------------------------------------------------------------------------

#: The learner's functions named apart in the profile (each also inside its module's share).
NAMED = {"absorb": "merge attempt", "merge": "merge", "other_than": "memory check (other_than)",
         "contradicts": "memory check (contradicts)", "inside": "memory check (inside)", "include": "AVRT include",
         "exclude": "AVRT exclude", "confirm": "AVRT confirm", "remember": "memory add",
         "reinforce_percepts": "percepts update", "learn_from_tutor": "learning (all of it)"}


def profile_steps(fn: Callable[[int], Any], calls: int) -> tuple[float, Any]:
    """``fn(i)`` for ``i < calls`` under :mod:`cProfile`: microseconds per call, and the profile
    (:meth:`pstats.Stats.get_stats_profile`, whose times are rounded to the millisecond over all the calls:
    ``1000 / calls`` microseconds a step)."""
    import cProfile
    import pstats

    profiler = cProfile.Profile()
    t = time.perf_counter()
    profiler.enable()
    for i in range(calls):
        fn(i)
    profiler.disable()
    us = (time.perf_counter() - t) / calls * 1e6
    return us, pstats.Stats(profiler).get_stats_profile()


def print_profile(title: str, us: float, prof: Any, calls: int) -> None:
    import os

    total = prof.total_tt or 1.0
    print(f"\n{title}: {us:.1f} us a step under the profiler")
    by_module: Counter[str] = Counter()
    for fp in prof.func_profiles.values():
        path = fp.file_name or ""
        parts = path.replace(os.sep, "/").split("/")
        name = f"alex.{parts[-1][:-3]}" if len(parts) > 1 and parts[-2] == "alex" else \
            "numpy" if "/numpy/" in path else "other (Python, builtins)"
        by_module[name] += fp.tottime
    print(f"  {'own time by module':<34} {'share':>6} {'us/step':>8}")
    for name, t in by_module.most_common():
        print(f"  {name:<34} {t / total:>6.1%} {t / calls * 1e6:>8.1f}")
    print(f"  {'named parts (with what they call)':<34} {'share':>6} {'us/step':>8} {'calls/step':>10}")
    for fname, label in NAMED.items():
        fps = [fp for key, fp in prof.func_profiles.items() if key == fname and "/alex/" in (fp.file_name or "")]
        if fps:
            cum = sum(fp.cumtime for fp in fps)
            n = sum(int(str(fp.ncalls).split("/")[0]) for fp in fps)
            print(f"  {label:<34} {cum / total:>6.1%} {cum / calls * 1e6:>8.1f} {n / calls:>10.2f}")


def profile_table(sizes: Sequence[tuple[int, int]], calls: int) -> None:
    print()
    print("Where a step's time goes (cProfile; shares of the profiled time, which the profiler inflates evenly)")
    for n, s in sizes:
        learner = grow(n, s)
        names = learner.signals
        rng = np.random.default_rng(1)
        origins = np.array([[a.origin.get(k, 0.0) for k in names] for a in learner.agents])
        picks = origins[rng.integers(0, len(origins), calls)]
        near = [dict(zip(names, row.tolist())) for row in picks + rng.normal(0, 0.002, picks.shape)]
        teach = [(o, tutor(np.array(list(o.values())))) for o in near]
        deciding, teacher = learner.clone_state(), learner.clone_state()
        print_profile(f"{n} agents x {s} signals, decide", *profile_steps(lambda i: deciding.step(near[i]), calls), calls)
        print_profile(f"{n} agents x {s} signals, learn", *profile_steps(lambda i: teacher.step(*teach[i]), calls), calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer sizes and rounds (a smoke run)")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--profile", action="store_true", help="only where a step's time goes (cProfile)")
    args = parser.parse_args()
    if args.profile:
        profile_table([(1000, 8), (1000, 32)] if not args.quick else [(100, 8)], calls=100 if args.quick else 400)
        return
    rounds = 3 if args.quick else args.rounds
    mountain_car_table(rounds)
    sizes = [(100, 8), (1000, 4)] if args.quick else [(10, 8), (100, 8), (1000, 8), (10000, 8), (1000, 4),
                                                       (10000, 4), (1000, 32), (10000, 32)]
    large_table(sizes, calls=100 if args.quick else 400, rounds=rounds)


if __name__ == "__main__":
    main()
