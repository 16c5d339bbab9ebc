"""Properties of the learner on arbitrary finite observation streams whose keys come and go."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from alex import Alex

SIGNALS = ["a", "b", "c", "d"]
value = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
observation = st.dictionaries(st.sampled_from(SIGNALS), value, max_size=4)
action = st.one_of(st.none(), st.sampled_from([-1, 0, 1]))
stream = st.lists(st.tuples(observation, action), min_size=1, max_size=60)
settings.register_profile("alex", max_examples=60, deadline=None)
settings.load_profile("alex")


def run(steps, seed=0, **kw):
    learner = Alex(seed=seed, **kw)
    for obs, act in steps:
        learner.step(obs, act)
    return learner


@given(stream)
def test_ranges_stay_ordered_or_the_agent_dies(steps):
    learner = Alex(seed=0)
    for obs, act in steps:
        learner.step(obs, act)
        for agent in learner.agents:
            assert 0.1 * (1 - 1e-9) <= agent.confidence <= 1.0
            for r in agent.ranges.values():
                assert r.validable_lo <= r.lo <= r.hi <= r.validable_hi


@given(stream)
def test_step_never_fails_and_acts_once_taught(steps):
    learner = Alex(seed=0)
    taught = False
    for obs, act in steps:
        out = learner.step(obs, act)
        taught = taught or act is not None
        if act is not None:
            assert out == act
        if taught:
            assert out is not None


@given(stream, st.lists(observation, max_size=10))
def test_snapshot_round_trips_to_identical_proposals(steps, probes):
    learner = run(steps)
    copy = Alex.from_dict(json.loads(json.dumps(learner.to_dict())))
    for p in probes:
        assert copy.propose(p) == learner.propose(p)
    for obs, act in steps[:10]:
        assert copy.step(obs, act) == learner.step(obs, act)
    assert copy.to_dict() == learner.to_dict()


@given(stream, st.lists(observation, min_size=1, max_size=10))
def test_propose_changes_nothing(steps, probes):
    learner = run(steps)
    before = learner.to_dict()
    for p in probes:
        learner.propose(p)
    assert learner.to_dict() == before


@given(stream, observation)
def test_propose_is_what_step_does_with_the_tutor_idle(steps, probe):
    learner = run(steps)
    assert learner.propose(probe) == learner.step(probe)


@given(stream)
def test_same_seed_same_inputs_same_snapshot(steps):
    assert run(steps, seed=5).to_dict() == run(steps, seed=5).to_dict()
