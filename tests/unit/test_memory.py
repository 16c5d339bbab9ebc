"""The bounded memory of demonstrated situations that keeps agents from growing over another action."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from alex import Alex
from alex.memory import Demonstrations
from alex.signals import MIN_SCALE


def test_it_keeps_everything_while_it_has_room_then_a_uniform_sample():
    m = Demonstrations(capacity=100)
    m.add_signals(1)
    rng = np.random.default_rng(0)
    for i in range(1000):
        m.add(np.array([float(i)]), 0, np.nan, rng)
    assert m.n == 100 and m.seen == 1000
    kept = m.x[: m.n, 0]
    assert kept.mean() > 300  # not only the first hundred
    assert len(set(kept.tolist())) == 100


def test_contradicts_reads_presence_as_the_store_does():
    m = Demonstrations(capacity=8)
    m.add_signals(2)
    rng = np.random.default_rng(0)
    m.add(np.array([0.5, -np.inf]), 1, np.nan, rng)  # the second signal absent
    other = lambda rows: m.action[rows] != 0  # noqa: E731
    assert m.contradicts(np.array([0.0, -np.inf]), np.array([1.0, -np.inf]), other)  # requires it absent
    assert not m.contradicts(np.array([0.0, 0.0]), np.array([1.0, 1.0]), other)  # requires it present
    assert m.contradicts(np.array([0.0, -np.inf]), np.array([1.0, np.inf]), other)  # open: either


def test_a_learner_without_memory_keeps_none():
    a = Alex(seed=0, memory=0)
    a.step({"x": 0.0}, 1)
    assert a._state.memory.n == 0 and a.to_dict()["memory"]["x"] == []


situations = st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.sampled_from("abc")), min_size=1, max_size=60)


@settings(max_examples=60, deadline=None)
@given(situations, st.sampled_from([0.0, 0.05, 0.3]))
@example([(0.0, 1.0, "a"), (0.0, 0.9999999999999999, "b")], 0.05)  # (found by a CI run: 1 ulp apart)
@example([(0.0, 1.0, "a"), (0.0, 0.999, "b")], 0.05)  # apart: told apart
def test_no_agent_holds_a_situation_the_tutor_showed_with_another_action(shown, width):
    """Growth, creation and merging never take in a kept point labelled otherwise (the memory is
    larger than the demonstration here, so every point shown is kept). Two situations shown with two
    actions that the learner cannot tell apart are the one exception: equal ones, or closer than its
    resolution (a signal's scale is floored at ``MIN_SCALE`` of its values' magnitude, so a new agent
    is never narrower than that: 0.0 and 1 ulp below 1.0 shown as two actions are one situation to it)."""
    a = Alex(seed=0, initial_width=width)
    for x, y, act in shown:
        a.step({"x": x, "y": y}, act)

    def apart(p: tuple[float, float], q: tuple[float, float]) -> bool:
        return any(abs(u - v) > MIN_SCALE * max(1.0, abs(u), abs(v)) for u, v in zip(p, q))

    labels: dict[tuple[float, float], set[str]] = {}
    for x, y, _ in shown:
        labels[(x, y)] = {act for u, v, act in shown if not apart((x, y), (u, v))}
    for agent in a.agents:
        for (x, y), acts in labels.items():
            if len(acts) == 1 and agent.is_valid({"x": x, "y": y}):
                assert agent.action in acts, (agent, x, y, acts)


def test_nearest_leaves_out_a_window_of_steps_and_other_presence_patterns():
    m = Demonstrations(capacity=16)
    m.add_signals(2)
    rng = np.random.default_rng(0)
    for t, x in enumerate([0.0, 0.1, 0.2, 0.3, 0.4]):
        m.add(np.array([x, 0.0]), 0, np.nan, rng, when=t)
    m.add(np.array([0.05, -np.inf]), 0, np.nan, rng, when=5)  # the second signal absent
    metric = np.ones(2)
    rows = m.nearest(np.array([0.0, 0.0]), metric, 3, (-1, -1))
    assert rows.tolist() == [0, 1, 2]  # nearest first; the point with a signal absent is not a neighbour
    assert m.nearest(np.array([0.0, 0.0]), metric, 3, (0, 1)).tolist() == [2, 3, 4]
    assert m.nearest(np.array([0.0, -np.inf]), metric, 3, (-1, -1)).tolist() == [5]


def test_the_steps_and_doubts_of_the_points_survive_a_snapshot_and_old_ones_load():
    a = Alex(seed=0, doubt=3)
    for t in range(5):
        a.step({"x": float(t)}, "a")
    d = a.to_dict()
    assert d["memory"]["when"] == [0, 1, 2, 3, 4] and d["memory"]["doubted"] == [False] * 5
    assert Alex.from_dict(d).to_dict() == d
    old = {**d, "memory": {k: v for k, v in d["memory"].items() if k not in ("when", "doubted")}}
    assert Alex.from_dict(old).to_dict()["memory"]["when"] == [0] * 5  # written before the steps were kept
    bad = {**d, "memory": {**d["memory"], "when": [0, 1]}}
    with pytest.raises(ValueError, match="when"):
        Alex.from_dict(bad)
