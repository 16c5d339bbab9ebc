"""Percepts: each signal's spread over the labelled situations and its relevance learnt from mistakes."""

from __future__ import annotations

import numpy as np
import pytest

from alex import Alex
from alex.percepts import FLOOR, Percepts


def test_spread_is_the_standard_deviation_of_the_labelled_values():
    p = Percepts()
    p.add_signals(2)
    rng = np.random.default_rng(0)
    xs = rng.normal([0.0, 5.0], [1.0, 0.01], size=(500, 2))
    for x in xs:
        p.observe(x, np.array([True, True]))
    assert p.std() == pytest.approx(xs.std(axis=0, ddof=1))


def test_an_unknown_spread_falls_back_to_the_domain_and_absent_values_do_not_count():
    p = Percepts()
    p.add_signals(2)
    p.observe(np.array([1.0, -np.inf]), np.array([True, False]))
    p.observe(np.array([3.0, -np.inf]), np.array([True, False]))
    scale = np.array([10.0, 4.0])
    assert p.spread(scale).tolist() == [pytest.approx(2 ** 0.5), 4.0]
    assert p.metric(scale) is p.metric(scale)  # cached until something changes


def test_a_signal_that_separated_the_wrong_agent_gains_and_weights_average_one():
    p = Percepts(rate=0.2)
    p.add_signals(3)
    for _ in range(50):
        p.reinforce(np.array([0.0, 2.0, 0.1]), np.array([1.0, 0.0, 0.1]))
    assert p.weight[1] > 1.0 > p.weight[0] >= FLOOR
    assert p.weight.mean() == pytest.approx(1.0)


def test_rate_zero_keeps_every_weight_at_one():
    p = Percepts(rate=0.0)
    p.add_signals(2)
    p.reinforce(np.array([0.0, 2.0]), np.array([1.0, 0.0]))
    p.credit(np.array([1]))
    assert p.weight.tolist() == [1.0, 1.0]


def test_noise_signals_lose_relevance_to_the_signal_that_decides():
    """The distractor rows: the action is the sign of ``v``; two noise signals vary as much. Over six
    demonstrations of 600 steps the learner weighs ``v`` above each noise signal and decides by it.
    (Where the guess recalls the memory, the agents are wrong less often and learn from fewer mistakes:
    ``v`` on average 1.3 against 0.8, where it was more than twice each noise signal with the agents'
    own guess; every probe is still decided right but a few.)"""
    weights, right = [], []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        a = Alex(seed=0)
        for _ in range(600):
            x = {"v": float(rng.uniform(-1, 1)), "n1": float(rng.uniform(-1, 1)), "n2": float(rng.uniform(-1, 1))}
            a.step(x, 1 if x["v"] > 0 else -1)
        w = dict(zip(a.signals, a._state.percepts.weight.tolist()))
        weights.append([w["v"], w["n1"], w["n2"]])
        probes = [{"v": float(v), "n1": float(rng.uniform(-1, 1)), "n2": float(rng.uniform(-1, 1))}
                  for v in rng.uniform(-1, 1, 200)]
        right.append(sum(a.propose(x) == (1 if x["v"] > 0 else -1) for x in probes))
    assert all(w[0] > max(w[1:]) for w in weights)  # v the most relevant in every one of the six
    assert min(right) >= 190
