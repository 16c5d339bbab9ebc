"""The guess recalls the nearest demonstrated situation, by distances whose relevance the memory learns
from the recall's own mistakes; a trajectory goes on through a signal missing for a step."""

from __future__ import annotations

import json

import numpy as np
import pytest

from alex import Alex, Interval
from alex.memory import RECENT, Demonstrations


def memory_of(points: list[tuple[list[float], int]], when: int = 0) -> Demonstrations:
    m = Demonstrations(capacity=64)
    m.add_signals(len(points[0][0]))
    rng = np.random.default_rng(0)
    for x, a in points:
        m.add(np.array(x, dtype=float), a, np.nan, rng, when)
    return m


def test_a_mistake_of_the_recall_moves_relevance_to_the_signal_that_tells_the_actions_apart():
    # Action 1 where s0 > 0, whatever s1: the point nearest to (0.2, 0) is (-0.3, 0.05), labelled 0.
    m = memory_of([([-0.3, 0.05], 0), ([0.6, 0.9], 1), ([0.5, -0.9], 1), ([-0.6, -0.8], 0)])
    spread = np.ones(2)
    hit = lambda rows: m.action[rows] == 1  # noqa: E731
    assert m.reinforce(np.array([0.2, 0.0]), spread, hit, before=1, rate=0.2)
    assert m.weight[0] > 1.0 > m.weight[1] and m.weight.mean() == pytest.approx(1.0)
    # Right already (the nearest is labelled 1): nothing to learn.
    before = m.weight.copy()
    assert not m.reinforce(np.array([0.55, 0.8]), spread, hit, before=1, rate=0.2)
    assert np.array_equal(m.weight, before)


def test_points_of_the_visit_under_way_do_not_judge_the_recall():
    m = memory_of([([-0.3, 0.05], 0), ([0.6, 0.9], 1)], when=10)
    hit = lambda rows: m.action[rows] == 1  # noqa: E731
    assert not m.reinforce(np.array([0.2, 0.0]), np.ones(2), hit, before=10, rate=0.2)
    assert m.reinforce(np.array([0.2, 0.0]), np.ones(2), hit, before=11, rate=0.2)


def test_the_guess_is_what_the_tutor_did_in_the_nearest_demonstrated_situation():
    a = Alex(seed=0)
    for x, act in ((0.0, 0), (1.0, 0), (5.0, 1), (9.0, 2), (10.0, 2)):
        a.step({"s": x}, act)
        a.step({})  # the tutor idle between lessons
    assert a.step({"s": 6.8}) == 1 and a.last_decision.source == "guess"
    assert type(a.step({"s": 8.1})) is int  # a discrete action comes back as the tutor gave it


def test_the_recall_leaves_out_the_tutors_doubted_slips():
    a = Alex(seed=0, doubt=3)
    for _ in range(3):  # three visits of [0, 1] showing "a", idle between them
        for v in np.linspace(0.0, 1.0, 11):
            a.step({"x": float(v)}, "a")
        for _ in range(RECENT + 1):
            a.step({"x": 50.0})
    a.step({"x": 0.5}, "b")  # a slip where "a" is known: doubted
    assert a.last_decision.source == "doubted"
    assert a.propose({"x": 1.6}) == "a"  # beyond every agent: the recall, and not of the slip


def test_a_trajectory_goes_on_through_a_signal_missing_for_a_step():
    """The agent pushing one way grows along the whole stretch, not only up to the first step a signal was
    missing (where another agent, of the position alone, was made)."""
    a = Alex(seed=0)
    for i in range(30):  # the way there, pushing the other way, seen by the position alone
        a.step({"position": -0.3 - 0.01 * i}, 2)
    a.step({})
    for i in range(30):
        x = {"position": -0.3 - 0.01 * i, "velocity": -0.001 - 0.001 * i}
        if i % 5 == 2:
            del x["velocity"]
        a.step(x, 0)
    both = [g for g in a.agents if g.action == 0 and set(g.ranges) == {"position", "velocity"}]
    assert len(both) == 1 and both[0].ranges["position"].lo == pytest.approx(-0.59)


def test_the_memorys_relevance_and_the_trail_survive_a_snapshot():
    rng = np.random.default_rng(0)
    a = Alex(seed=0)
    for _ in range(300):
        x = {"v": float(rng.uniform(-1, 1)), "n": float(rng.uniform(-1, 1))}
        a.step(x, int(x["v"] > 0))
    assert not np.allclose(a._state.memory.weight, 1.0)
    b = Alex.from_dict(json.loads(json.dumps(a.to_dict())))
    assert np.array_equal(b._state.memory.weight, a._state.memory.weight) and b._state.trail == a._state.trail
    for v in np.linspace(-2, 2, 21):
        assert b.propose({"v": float(v), "n": 1.5}) == a.propose({"v": float(v), "n": 1.5})


@pytest.mark.parametrize("bad, said", [({"memory": {"weight": [1.0]}}, "weight"),
                                       ({"memory": {"weight": "x"}}, "weight"),
                                       ({"memory": {"weight": [1.0, -1.0]}}, "weight"),
                                       ({"trail": [10_000]}, "trail"), ({"trail": "0"}, "trail")])
def test_a_bad_relevance_or_trail_in_a_snapshot_is_refused_by_name(bad, said):
    a = Alex(seed=0, action_space=Interval(-1, 1))
    for i in range(20):
        a.step({"v": i / 20, "n": (i % 3) / 3}, i / 20 - 0.5)
    d = a.to_dict()
    for key, value in bad.items():
        d[key] = {**d[key], **value} if isinstance(value, dict) else value
    with pytest.raises(ValueError, match=said):
        Alex.from_dict(d)
    assert Alex.from_dict(a.to_dict()).to_dict() == a.to_dict()
