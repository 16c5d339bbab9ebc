"""Proposal: valid before validable before a guess, and how a guess is chosen."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from alex import Alex
from alex.context_agents import ContextAgentStore
from alex.perception import Perception
from alex.signals import Signals


def taught(points, seed=0, **kw):
    """A learner shown ``points`` ``(observations, action)``, each followed by an idle step with nothing
    present (so that no agent extends along them)."""
    a = Alex(seed=seed, **kw)
    for obs, action in points:
        a.step(obs, action)
        a.step({}, None)
    return a


def test_a_valid_agent_proposes_before_a_validable_one_and_both_before_a_guess():
    a = taught([({"x": 0.0}, "lo"), ({"x": 10.0}, "hi"), ({"x": 5.0}, "mid")])
    mid = a.agents[2].ranges["x"]
    assert a.step({"x": 5.0}) == "mid" and a.last_decision.source == "valid"
    margin = (mid.hi + mid.validable_hi) / 2
    assert a.step({"x": margin}) == "mid" and a.last_decision.source == "validable"
    assert a.step({"x": 7.0}) in {"mid", "hi"} and a.last_decision.source == "guess"


def test_a_guess_is_the_agent_nearest_relative_to_each_domain():
    """x spans 0..100, y 0..1: 10 units of x are as far as 0.1 of y."""
    a = taught([({"x": 0.0, "y": 0.0}, "corner"), ({"x": 100.0, "y": 1.0}, "far"), ({"x": 50.0, "y": 0.5}, "centre"),
                ({"x": 20.0, "y": 0.5}, "west")])
    # From (35, 0.5): "centre" is 15 away in x (0.15 of the domain), "west" 15 too: a tie on x alone...
    # ... so y decides: 0.56 is 0.06 from both. Move x instead: (33, 0.5) is nearer "west" (0.13 vs 0.17).
    assert a.step({"x": 33.0, "y": 0.5}) == "west"
    # (44, 0.8): "centre" is 0.06 away in x and 0.3 in y; "far" is 0.56 in x: "centre".
    assert a.step({"x": 44.0, "y": 0.8}) == "centre"
    # In absolute units "corner" at (0, 0) is nearest to (40, 0.95) (40 against 60); relative to the
    # domains it is 0.4 and 0.95 away (1.06 squared), "far" 0.6 and 0.05 (0.36): "far" wins.
    b = taught([({"x": 0.0, "y": 0.0}, "corner"), ({"x": 100.0, "y": 1.0}, "far")])
    assert b.step({"x": 40.0, "y": 0.95}) == "far"


def test_only_agents_with_the_present_signals_guess():
    a = taught([({"g": 0.0, "b": 0.0}, "both"), ({"g": 10.0}, "green"), ({"g": 0.0, "b": 10.0}, "both2")])
    assert a.step({"g": 0.5}) == "green"  # "both" is nearer on g, but it needs b present
    assert a.step({"g": 9.0, "b": 0.2}) == "both"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.booleans()), min_size=1, max_size=12),
       st.tuples(st.floats(-80, 80), st.floats(-80, 80)))
def test_store_distances_are_the_distances_to_the_boxes(boxes, probe):
    """The store's distance (transposed, without numpy's maximum) is exactly four times the plain
    per-signal gap to each box relative to each domain, squared and summed: it ranks agents as that
    does, near-ties included."""
    sig = Signals()
    sig.add(("x", "y"))
    sig.observe([0, 1], [-100.0, -10.0])
    sig.observe([0, 1], [100.0, 10.0])
    store = ContextAgentStore(2)
    for i, (cx, cy, wide) in enumerate(boxes):
        half = np.array([8.0, 2.0]) if wide else np.array([1.0, 0.5])
        store.create(np.array([cx, cy / 5]), half, np.array([0.1, 0.1]), 0, i, 0, 0.0, 0.5)
    sit = Perception(sig).perceive({"x": probe[0], "y": probe[1]})
    got = store.distances(sit.x0, sit.scale)
    scale = sit.scale  # the domains once the probe is taken in

    def plain(r):  # the gap to the box, per signal relative to its domain, squared and summed in order
        total = 0.0
        for c, v in enumerate(probe):
            g = max(store.lo[r, c] - v, v - store.hi[r, c], 0.0) / scale[c]
            total += g * g
        return total

    assert got.tolist() == [4 * plain(r) for r in range(store.n)]  # exactly: the same comparisons


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.dictionaries(st.sampled_from("abc"), st.floats(-10, 10), max_size=3),
                          st.sampled_from([0, 1, 2])), min_size=1, max_size=40),
       st.dictionaries(st.sampled_from("abc"), st.floats(-12, 12), max_size=3))
def test_the_store_tests_agree_with_the_agents_views(steps, probe):
    """Valid and validable as the transposed store computes them, and as each agent's ranges say."""
    a = Alex(seed=0)
    for obs, act in steps:
        a.step(obs, act)
    st_ = a._state
    sit = st_.perception.perceive(probe)
    if sit.new:
        return
    rows, valid = st_.agents.candidates(sit.y)
    agents = a.agents
    by_view = {r for r, g in enumerate(agents) if g.is_valid(probe)}
    assert {int(r) for r, v in zip(rows, valid) if v} == by_view
    present = set(probe)

    def validable(g):
        if not set(g.ranges) <= present or present - set(g.ranges) - set(g.open_signals):
            return False
        return all(g.ranges[s].is_validable(probe[s]) for s in g.ranges)

    assert {int(r) for r in rows} == {r for r, g in enumerate(agents) if validable(g)}
