"""Proposal: valid before validable before a guess, and how a guess is chosen."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from alex import Alex, Interval, nearness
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


def plain_nearest(store, situation):
    """The agents at the least distance, by a plain loop over agents and signals."""
    def distance(r):
        total = 0.0
        for c in situation.cols.tolist():
            v = situation.x[c]
            g = max(store.lo[r, c] - v, v - store.hi[r, c], 0.0) / situation.scale[c]
            total += g * g
        return total

    d = [distance(r) for r in range(store.n)]
    return {r for r in range(store.n) if d[r] == min(d)}


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 5), st.integers(10, 200), st.booleans())
def test_the_nearest_agents_are_exactly_those_a_plain_loop_finds(seed, s, n, touching):
    """Near-ties included: an agent cut just past a value and one grown to it sit one float apart."""
    rng = np.random.default_rng(seed)
    sig = Signals()
    names = tuple(f"s{i}" for i in range(s))
    sig.add(names)
    sig.observe(list(range(s)), [-100.0] * s)
    sig.observe(list(range(s)), [100.0] * s)
    store = ContextAgentStore(s)
    for i in range(n):
        store.create(rng.uniform(-80, 80, s), rng.uniform(0.1, 10, s), np.full(s, 0.1), 0, i, 0, 0.0, 0.5)
    probe = rng.uniform(-120, 120, s)
    if touching:  # the nearest boxes' bounds one float apart, and one box at exactly the same distance
        r = int(rng.integers(n))
        c = int(rng.integers(s))
        store.lo[r] = np.minimum(store.lo[r], probe - 1.0)
        store.hi[r] = np.maximum(store.hi[r], probe - 1.0)
        store.hi[r, c] = probe[c] - 1.0
        store.lo[(r + 1) % n], store.hi[(r + 1) % n] = store.lo[r], store.hi[r]
        store.hi[(r + 1) % n, c] = np.nextafter(probe[c] - 1.0, -np.inf)
        store.refresh(np.arange(n))
    sit = Perception(sig).perceive(dict(zip(names, probe.tolist())))
    got = nearness.nearest(store, np.arange(n), sit)
    assert set(got.tolist()) == plain_nearest(store, sit)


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


bound = st.one_of(st.floats(allow_nan=False), st.sampled_from([0.0, -0.0, 1e-300, 5e-324]))


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # gaps beyond floats are infinite
@settings(max_examples=150, deadline=None)
@given(st.integers(1, 4), st.data())
def test_distances_on_python_floats_are_the_numpy_formula_to_the_bit(s, data):
    """Any boxes (crossed, open, unranged, near the limits of floats) and any present signals: the
    few-agent path gives exactly numpy's distances, so which agent acts never depends on the path."""
    n = data.draw(st.integers(1, 12))
    store = ContextAgentStore(s)
    for i in range(n):
        store.create(np.zeros(s), np.ones(s), np.full(s, 0.1), 0, i, 0, 0.0, 0.5)
    store.lo[:n] = data.draw(st.lists(st.lists(bound, min_size=s, max_size=s), min_size=n, max_size=n))
    store.hi[:n] = data.draw(st.lists(st.lists(bound, min_size=s, max_size=s), min_size=n, max_size=n))
    store.refresh(np.arange(n))
    names = tuple(f"s{i}" for i in range(s))
    sig = Signals()
    sig.add(names)
    finite = st.floats(allow_nan=False, allow_infinity=False)
    probe = data.draw(st.dictionaries(st.sampled_from(names), finite, min_size=1))
    sig.observe([sig.column[k] for k in probe], list(probe.values()))
    sit = Perception(sig).perceive(dict(data.draw(st.permutations(list(probe.items())))))
    rows = np.array(data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True)), dtype=np.intp)
    with np.errstate(invalid="ignore"):
        expected = nearness.plain(store, rows, sit)
    got = nearness.plain_floats(store, rows.tolist(), sit)
    assert np.array_equal(np.array(got), expected, equal_nan=True)
    assert [np.signbit(v) for v in got] == np.signbit(expected).tolist()


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # gaps beyond floats are infinite
def test_observations_near_the_limits_of_floats_still_guess_the_nearest():
    """Up to a domain as wide as a double holds; one wider is refused (every width, distance and policy map
    is relative to it), naming the signal, and the learner is left as it was."""
    a = Alex(seed=0)
    for obs, act in (({"x": 1e305, "y": -1e306}, "a"), ({"x": -1e307, "y": 1e307}, "b"), ({"x": 0.0, "y": 0.0}, "c")):
        a.step(obs, act)
    before = a.to_dict()
    for probe in ({"x": 1.79e308, "y": 0.0}, {"x": 0.0, "y": -1.79e308}):
        with pytest.raises(ValueError, match="wider than a double"):
            a.step(probe, "a")
        with pytest.raises(ValueError, match="wider than a double"):
            a.propose(probe)
    assert a.to_dict() == before
    for probe in ({"x": 1.5e308, "y": -1.5e308}, {"x": 5e306, "y": 0.0}, {"x": -2e307, "y": 9e306}):
        st_ = a._state
        sit = st_.perception.perceive(probe)  # its scale: the domains as step will see them
        nearest = {g.action for r, g in enumerate(a.agents) if r in plain_nearest(st_.agents, sit)}
        assert a.propose(probe) in nearest
        assert a.step(probe) in nearest and a.last_decision.source == "guess"


@pytest.mark.parametrize(("n", "s"), [(300, 4), (300, 12), (40, 12)])
def test_the_validable_and_valid_agents_of_a_large_store_are_those_a_plain_loop_finds(n, s):
    """Many agents on many signals: the test runs in stages (the first signals, then the others)."""
    rng = np.random.default_rng(n + s)
    store = ContextAgentStore(s)
    for i in range(n):
        store.create(rng.uniform(-1, 1, s), rng.uniform(0.2, 0.9, s), rng.uniform(0.0, 0.3, s), 0, i, 0, 0.0, 0.5)
    sig = Signals()
    names = tuple(f"s{i}" for i in range(s))
    sig.add(names)
    found = 0
    for k in range(40):  # half the probes near an agent, where some are validable or valid
        probe = rng.uniform(-1.5, 1.5, s) if k % 2 else store.origin[k % n] + rng.normal(0, 0.15, s)
        sit = Perception(sig).perceive(dict(zip(names, probe.tolist())))
        rows, valid = store.candidates(sit.y)
        lo, hi, dlo, dhi = store.lo[:n], store.hi[:n], store.dlo[:n], store.dhi[:n]
        validable = {r for r in range(n) if all(lo[r, c] - dlo[r, c] <= probe[c] <= hi[r, c] + dhi[r, c] for c in range(s))}
        inside = {r for r in range(n) if all(lo[r, c] <= probe[c] <= hi[r, c] for c in range(s))}
        assert set(rows.tolist()) == validable and {int(r) for r, v in zip(rows, valid) if v} == inside
        found += len(validable) + len(inside)
    assert found > 20


def far_agents(names, gaps_a, gaps_b, x=0.5):
    """A learner (every domain [0, 1]) with two agents neither valid nor validable at ``x`` on every
    signal: A is ``gaps_a`` short of it on each signal and more confident, B ``gaps_b`` short."""
    base = Alex(seed=0)
    base.step({n: 0.0 for n in names}, "A")
    base.step({n: 1.0 for n in names}, "B")
    snap = base.to_dict()

    def agent(i, conf, gaps):
        return {"id": i, "action": i, "confidence": conf, "open": [], "selections": 0, "created_at": 0,
                "tiebreak": 0.5, "origin": {}, "support": 1,
                "ranges": {n: [-2.0, x - g, 0.001, 0.001, 2, 2] for n, g in zip(names, gaps)}}

    snap["agents"] = [agent(0, 0.9, gaps_a), agent(1, 0.8, gaps_b)]
    snap["next_id"], snap["previous_id"] = 2, None
    return Alex.from_dict(snap)


#: ``G * G`` is below half an ulp of 1, two of them above: ``1 + G*G + G*G`` is 1 or not by the order.
G = float(np.sqrt(0.75 * 2.0**-53))


both_paths = pytest.mark.parametrize("cells", [nearness.CELLS, 0], ids=["python-floats", "numpy"])


@both_paths
def test_a_near_tie_does_not_depend_on_the_order_the_observations_list_their_signals(cells, monkeypatch):
    monkeypatch.setattr(nearness, "CELLS", cells)
    names = ("a", "b", "c")
    a = far_agents(names, [G, G, 1.0], [0.0, 0.0, 1.0])  # summed a, b, c: a tie at 1.0; c, b, a: A is farther
    x = {"a": 0.5, "b": 0.5, "c": 0.5}
    listed = [a.clone_state().step(dict(order)) for order in (x.items(), reversed(x.items()))]
    assert listed[0] == listed[1]


@both_paths
def test_propose_is_what_step_does_when_a_new_signal_comes_with_many(cells, monkeypatch):
    """Seven signals and a new one: step counts the new signal (every agent accepts it: a zero gap),
    propose does not; the near-tie between A and B must come out the same."""
    monkeypatch.setattr(nearness, "CELLS", cells)
    names = tuple(f"s{i}" for i in range(7))
    a = far_agents(names, [1.0] + [G] * 6, [1.0] + [0.0] * 6)
    probe = {**{n: 0.5 for n in names}, "new": 0.3}
    before = a.to_dict()
    assert a.propose(probe) == a.clone_state().step(probe) and a.to_dict() == before


def test_a_guess_is_the_vote_of_the_three_nearest_agents_by_inverse_distance():
    """One "a" agent nearest, two "b" agents a little farther: three vote and "b" guesses (its nearer
    agent acts); with ``guess_neighbours=1`` the nearest alone does, as before."""
    shown = [(0.0, "c"), (10.0, "c"), (4.0, "a"), (5.3, "b"), (6.5, "b")]
    for k, expected in ((3, "b"), (1, "a")):
        learner = Alex(seed=0, guess_neighbours=k, extend_previous=False, condense=False, memory=0)
        for x, act in shown:
            learner.step({"x": x}, act)
        assert len(learner.agents) == 5
        assert learner.step({"x": 4.6}) == expected and learner.last_decision.source == "guess"
        if k == 3:
            chosen = next(g for g in learner.agents if g.id == learner.last_decision.selected)
            assert chosen.origin == {"x": 5.3}


def test_the_k_nearest_are_those_a_full_sort_of_the_exact_distances_finds():
    """:func:`alex.nearness.nearest_k` prunes by the estimate with many agents: the same rows, distances
    and order as sorting every exact distance."""
    rng = np.random.default_rng(0)
    a = Alex(seed=0, condense=False)
    for _ in range(1500):
        x = rng.uniform(-1, 1, 4)
        a.step({f"s{j}": float(v) for j, v in enumerate(x)}, int(x[0] + x[1] > 0))
    st = a._state
    rows = np.arange(st.agents.n)
    assert rows.size > nearness.FEW
    for _ in range(100):
        sit = st.perception.perceive({f"s{j}": float(v) for j, v in enumerate(rng.uniform(-3, 3, 4))})
        sit.measure(st.percepts.metric(sit.scale))
        near, d = nearness.nearest_k(st.agents, rows, sit, 3)
        every = nearness.plain(st.agents, rows, sit)
        order = np.argsort(every, kind="stable")[:3]
        assert near.tolist() == rows[order].tolist() and d.tolist() == every[order].tolist()


def test_learners_shown_the_same_situations_follow_the_same_one_into_a_command_the_tutor_gave():
    """Told that their joint proposal is no command the tutor gave (``follow``), two learners of one machine
    do what the tutor did in the nearest situation it demonstrated: the same one, since they were shown the
    same, so their pair is one the tutor gave, though neither reads the other."""
    rng = np.random.default_rng(4)
    left, right = Alex(seed=1, action_space=Interval(-100, 100)), Alex(seed=2, action_space=Interval(-100, 100))
    shown = set()
    for _ in range(120):
        x = {"a": float(rng.uniform(-1, 1)), "b": float(rng.uniform(-1, 1))}
        pair = (100.0, 50.0) if x["a"] > 0.3 else (50.0, 100.0) if x["a"] < -0.3 else (-50.0, 50.0)
        left.step(x, pair[0])
        right.step(x, pair[1])
        shown.add(pair)
    for _ in range(60):
        x = {"a": float(rng.uniform(-3, 3)), "b": float(rng.uniform(-3, 3))}
        assert (left.propose(x, follow=True), right.propose(x, follow=True)) in shown
        pair = (left.step(x, follow=True), right.step(x, follow=True))
        assert pair in shown and left.last_decision.source == right.last_decision.source == "guess"
