"""The learner: agent creation, each non-cooperative situation, autonomy, presence, actions, bad input."""

from __future__ import annotations

import json
from pathlib import Path
import math
import pickle

import numpy as np
import pytest

from alex import Alex, Feedback, Interval


def teach(learner, points, action):
    for p in points:
        learner.step(p, action)


def grown(seed=0, **kw):
    """A learner that knows x in [0, 1]: action 'a' below 0.5, 'b' above."""
    a = Alex(seed=seed, **kw)
    for v in np.linspace(0.0, 1.0, 41):
        a.step({"x": float(v)}, "a" if v < 0.5 else "b")
    return a


# -- creation -------------------------------------------------------------------------------------------


def test_nothing_demonstrated_yet():
    a = Alex()
    assert a.step({"x": 1.0}) is None and a.propose({"x": 1.0}) is None and a.agents == ()


def test_first_demonstration_creates_an_agent_around_the_situation():
    a = Alex(seed=0)
    assert a.step({"x": 2.0, "y": -1.0}, 7) == 7
    (agent,) = a.agents
    assert agent.action == 7 and agent.confidence == 0.5 and agent.id == 0
    assert set(agent.ranges) == {"x", "y"}
    assert agent.ranges["x"].is_valid(2.0) and agent.ranges["y"].is_valid(-1.0)
    assert a.last_decision.created == 0 and a.last_decision.feedback is Feedback.NO_GOOD


def test_new_agent_width_is_relative_to_the_observed_domain():
    a = Alex(seed=0, initial_width=0.02)
    a.step({"x": 0.0}, 1)
    a.step({"x": 10.0}, 2)  # domain of x is now [0, 10]
    new = a.agents[-1].ranges["x"]
    assert new.lo == pytest.approx(10.0 - 0.2) and new.hi == pytest.approx(10.0 + 0.2)
    assert a.domain("x") == (0.0, 10.0)


def test_ids_are_unique_for_life():
    a = Alex(seed=0)
    seen = set()
    for i in range(30):
        a.step({"x": float(i % 5)}, i % 3)
        seen.update(ag.id for ag in a.agents)
    assert len({ag.id for ag in a.agents}) == len(a.agents)
    assert max(seen) == a.created_count - 1


# -- non-cooperative situation (b): contradiction, and death ------------------------------------------


def test_a_valid_agent_contradicted_by_the_tutor_loses_confidence_and_excludes_the_situation():
    a = Alex(seed=0)
    a.step({"x": 0.0}, 1)
    a.step({"x": 10.0}, 1)  # domain [0, 10]
    a.step({"x": 5.0}, 1)
    agent = next(ag for ag in a.agents if ag.ranges["x"].is_valid(5.0))
    a.step({"x": 5.0}, 2)  # contradiction
    after = {ag.id: ag for ag in a.agents}[agent.id]
    assert after.confidence == pytest.approx(agent.confidence * 0.2)
    assert not after.ranges["x"].is_valid(5.0)
    assert a.last_decision.feedback is Feedback.NO_GOOD and agent.id in a.last_decision.valid


def contradicted_once():
    """A learner whose agent valid at (5, 5) the tutor contradicted once (confidence 0.1, alive by the
    paper's arithmetic), and a situation where that agent is valid again."""
    a = Alex(seed=0)
    a.step({"x": 0.0, "y": 0.0}, 1)
    a.step({"x": 10.0, "y": 10.0}, 1)
    a.step({"x": 5.0, "y": 5.0}, 1)
    target = next(ag for ag in a.agents if ag.is_valid({"x": 5.0, "y": 5.0}))
    a.step({"x": 4.95, "y": 4.95}, 2)
    again = {ag.id: ag for ag in a.agents}.get(target.id)
    p = None if again is None else {"x": again.ranges["x"].lo + 0.001, "y": again.ranges["y"].lo + 0.001}
    return a, target, again, p


def test_an_agent_wrong_twice_from_the_start_destroys_itself():
    a, target, again, p = contradicted_once()
    assert target.id in {ag.id for ag in a.agents}
    # valid again where it is wrong: contradict it again
    assert again.is_valid(p)
    a.step(p, 2)
    assert target.id not in {ag.id for ag in a.agents}
    assert target.id in a.last_decision.destroyed and a.destroyed_count >= 1


def test_exclusion_cuts_one_signal_only():
    a = Alex(seed=0, initial_width=0.2)
    a.step({"x": 0.0, "y": 0.0}, 1)
    a.step({"x": 10.0, "y": 10.0}, 1)
    a.step({"x": 5.0, "y": 5.0}, 1)
    agent = next(ag for ag in a.agents if ag.is_valid({"x": 5.0, "y": 5.0}))
    a.step({"x": 5.5, "y": 4.2}, 2)  # near y's lower bound: cutting y there loses the least
    after = {ag.id: ag for ag in a.agents}[agent.id]
    assert (after.ranges["x"].lo, after.ranges["x"].hi) == (agent.ranges["x"].lo, agent.ranges["x"].hi)
    assert after.ranges["y"].lo > 4.2


# -- non-cooperative situation (a): several proposers -------------------------------------------------


def overlapping():
    """Two agents valid at 5: "left" (shown 4 times at 5, then contradicted once at 5.5) and "right".
    Without the memory of what was shown (``memory=0``) a new agent is created as wide as asked, over
    where "left" was shown: the overlap NCS (a) is about."""
    a = Alex(seed=0, initial_width=0.3, memory=0)
    a.step({"x": 0.0}, "low")
    a.step({"x": 10.0}, "high")  # the domain is [0, 10]: new ranges are +-3 wide
    for _ in range(4):
        a.step({"x": 5.0}, "left")  # created, then confirmed 3 times: 0.5, 0.9, 0.98, 0.996
    a.step({"x": 5.5}, "right")  # "left" is valid there: contradicted (0.1992), cut below 5.5; "right" born
    agents = {g.action: g for g in a.agents}
    assert agents["left"].is_valid({"x": 5.0}) and agents["right"].is_valid({"x": 5.0})
    return a


def test_the_most_confident_of_several_valid_agents_wins():
    """NCS (a): confidence decides, not how often the tutor showed an action there. With alpha 0.8 the
    last feedback weighs most: one contradiction takes "left" from 0.996 to 0.1992, below the newborn
    "right" (0.5), so "right" wins at 5 although the tutor showed "left" there four times."""
    a = overlapping()
    agents = {g.action: g for g in a.agents}
    assert agents["left"].confidence == pytest.approx(0.1992)
    assert agents["right"].confidence == 0.5
    assert a.propose({"x": 5.0}) == "right"
    a.step({"x": 2.2}, "left")  # only "left" is valid at 2.2: confirmed, 0.1992 -> 0.83984
    assert {g.action: g for g in a.agents}["left"].confidence == pytest.approx(0.83984)
    assert a.propose({"x": 5.0}) == "left"


def test_with_the_tutor_every_valid_agent_is_judged():
    """NCS (a) with the tutor: every valid agent is judged by the tutor's action, not only the winner."""
    a = overlapping()
    a.step({"x": 2.2}, "left")  # "left" 0.83984, "right" 0.5: both valid at 5, "left" proposes
    before = {g.action: g for g in a.agents}
    a.step({"x": 5.0}, "left")
    after = {g.action: g for g in a.agents}
    assert set(a.last_decision.valid) == {before["left"].id, before["right"].id}
    assert after["left"].confidence == pytest.approx(0.83984 * 0.2 + 0.8)
    # The outvoted agent was judged too: it lost confidence (0.5 -> 0.1, alive) and excluded 5.
    assert after["right"].id == before["right"].id and after["right"].confidence == pytest.approx(0.1)
    assert not after["right"].is_valid({"x": 5.0}) and after["right"].is_valid({"x": 6.0})


# -- non-cooperative situation (c): incompetence --------------------------------------------------------


def test_a_validable_agent_with_the_tutors_action_grows_instead_of_a_new_agent():
    a = Alex(seed=0, initial_width=0.05, delta_init=0.05)
    a.step({"x": 0.0}, 1)
    a.step({"x": 10.0}, 1)
    a.step({"x": 5.0}, 1)
    agent = next(ag for ag in a.agents if ag.is_valid({"x": 5.0}))
    r = agent.ranges["x"]
    beyond = r.hi + (r.validable_hi - r.hi) / 2
    n = a.created_count
    a.step({"x": beyond}, 1)
    assert a.created_count == n
    assert {ag.id: ag for ag in a.agents}[agent.id].ranges["x"].is_valid(beyond)


def test_otherwise_a_new_agent_is_created_with_the_tutors_action():
    a = grown()
    n = a.created_count
    a.step({"x": 3.0}, "c")  # far outside everything
    assert a.created_count == n + 1 and a.agents[-1].action == "c"


def test_the_previous_agent_extends_along_a_demonstrated_trajectory():
    a = Alex(seed=0)
    a.step({"x": 0.0, "y": 0.0}, 1)
    first = a.agents[0].id
    for v in np.linspace(0.1, 1.0, 10):  # far beyond any validable margin at every step
        a.step({"x": float(v), "y": 0.0}, 1)
        assert a.last_decision.extended == first and a.last_decision.created is None
    r = a.agents[0].ranges["x"]
    assert len(a.agents) == 1 and r.lo <= 0.0 and r.hi >= 1.0 and r.hi - r.lo < 1.1


def test_the_previous_agent_does_not_extend_to_another_action_or_signal_pattern():
    a = Alex(seed=0)
    a.step({"x": 0.0}, 1)
    a.step({"x": 5.0}, 2)  # another action: a new agent
    assert a.last_decision.created is not None and len(a.agents) == 2
    a.step({"x": 9.0, "y": 1.0}, 2)  # same action, but a signal the previous agent has no range for
    # No agent knows (x, y): the learner would have kept 2, the tutor's action, so nothing is created.
    assert a.last_decision.extended is None and a.last_decision.created is None
    a.step({"x": 9.5, "y": 1.0}, 1)  # keeping 2 would be wrong: an agent for (x, y)
    assert a.last_decision.created is not None and set(a.agents[-1].ranges) == {"x", "y"}


def test_only_a_step_the_tutor_showed_is_extended():
    a = Alex(seed=0)
    a.step({"x": 0.0}, 1)
    a.step({"x": 0.001})  # the learner acts alone: nothing was shown at this step
    assert a.previous_id is None
    a.step({"x": 5.0}, 1)  # the guess was right (condensing): no agent, and no extension either
    assert a.last_decision.created is None and a.last_decision.extended is None
    assert a.agents[0].ranges["x"].hi == 0.0


def test_the_previous_agent_grows_along_a_trajectory_its_guesses_get_right():
    a = Alex(seed=0)
    for v in np.linspace(0.0, 1.0, 5):
        a.step({"x": float(v)}, 1)
    assert len(a.agents) == 1 and a.last_decision.extended == a.agents[0].id
    assert (a.agents[0].ranges["x"].lo, a.agents[0].ranges["x"].hi) == (0.0, 1.0)


def test_without_extend_previous_agents_do_not_grow_along_a_trajectory():
    a = Alex(seed=0, extend_previous=False)
    for v in np.linspace(0.0, 1.0, 5):
        a.step({"x": float(v)}, 1)  # every guess right: one agent, never grown
    assert len(a.agents) == 1 and a.agents[0].ranges["x"].hi == 0.0
    for i, v in enumerate(np.linspace(2.0, 3.0, 5)):
        a.step({"x": float(v)}, 2 + i % 2)  # every guess wrong: an agent each
    assert len(a.agents) == 6 and a.last_decision.extended is None


def test_the_acting_agent_is_remembered_in_snapshots():
    a = Alex(seed=0)
    a.step({"x": 0.0}, 1)
    b = Alex.from_dict(json.loads(json.dumps(a.to_dict())))
    assert b.previous_id == a.previous_id == a.agents[0].id
    a.step({"x": 3.0}, 1)
    b.step({"x": 3.0}, 1)
    assert a.to_dict() == b.to_dict() and len(b.agents) == 1


def test_incompetence_without_tutor_guess():
    a = grown(autonomy="guess")
    assert a.step({"x": -3.0}) == "a" and a.last_decision.source == "guess"
    assert a.step({"x": 4.0}) == "b"


def test_an_agent_the_tutor_contradicted_does_not_guess_while_another_can():
    """A guess carries an agent beyond where the tutor showed it: not one the tutor contradicted there."""
    a = Alex(seed=0, initial_width=0.02, memory=0)  # the agents' own guess: without a memory to recall
    for s, act in ((0.0, "e"), (10.0, "z"), (3.0, "a")):
        a.step({"s": s}, act)
        a.step({}, None)
    a.step({"s": 2.85}, "b")  # "a" is valid here and contradicted: confidence 0.1, cut above 2.85
    a.step({}, None)
    wrong = next(g for g in a.agents if g.action == "a")
    assert wrong.confidence < 0.5 and wrong.ranges["s"].lo > 2.85
    # "a" is the nearest agent to 4.5, the new "b" the next: the contradicted one does not guess.
    assert a.step({"s": 4.5}) == "b" and a.last_decision.source == "guess"


def test_incompetence_without_tutor_maintain():
    a = grown(autonomy="maintain")
    a.step({"x": 0.9})
    assert a.step({"x": -3.0}) == "b" and a.last_decision.source == "maintain"


def test_incompetence_without_tutor_ask():
    a = grown(autonomy="ask")
    a.step({"x": 0.1})
    assert a.step({"x": -3.0}) == "a" and a.tutor_needed
    a.step({"x": 0.1})
    assert not a.tutor_needed


def test_no_learning_in_autonomy_by_default():
    a = grown()

    def learnt(learner):  # everything but the selection counts
        return [{k: v for k, v in r.items() if k != "selections"} for r in learner.to_dict()["agents"]]

    before = learnt(a)
    for v in np.linspace(0.0, 1.0, 30):
        a.step({"x": float(v)})
    assert learnt(a) == before
    ranges = [(ag.id, ag.confidence, ag.ranges["x"].lo, ag.ranges["x"].hi) for ag in a.agents]
    for v in np.linspace(-1.0, 2.0, 30):  # unseen values widen the observed domain, nothing else
        a.step({"x": float(v)})
    assert [(ag.id, ag.confidence, ag.ranges["x"].lo, ag.ranges["x"].hi) for ag in a.agents] == ranges


def test_learn_in_autonomy_grows_the_selected_validable_agent():
    a = Alex(seed=0, learn_in_autonomy=True, delta_init=0.05)
    a.step({"x": 0.0}, 1)
    a.step({"x": 10.0}, 2)
    r = a.agents[1].ranges["x"]
    p = r.hi + (r.validable_hi - r.hi) / 2
    assert a.step({"x": p}) == 2
    assert a.agents[1].ranges["x"].is_valid(p)


# -- presence: absent and new signals ------------------------------------------------------------------


def test_an_agent_is_not_valid_when_one_of_its_signals_is_absent():
    a = Alex(seed=0)
    a.step({"g": 1.0, "b": 2.0}, "push")
    a.step({"g": 1.0}, "turn")  # same g, b absent: a different situation
    assert a.created_count == 2
    assert a.propose({"g": 1.0}) == "turn"
    assert a.propose({"g": 1.0, "b": 2.0}) == "push"


def test_an_agent_is_not_valid_when_a_known_signal_it_lacks_is_present():
    a = Alex(seed=0)
    a.step({"g": 1.0, "b": 2.0}, "push")
    a.step({"g": 1.0}, "turn")
    turn = a.agents[1]
    assert "b" not in turn.ranges
    assert not turn.is_valid({"g": 1.0, "b": 2.0})


def test_a_new_signal_is_open_for_older_agents_then_gets_a_range():
    a = Alex(seed=0)
    a.step({"g": 1.0}, "turn")
    a.step({"g": 1.0, "new": 5.0}, "turn")  # a sensor appears: the old agent still valid
    (agent,) = a.agents
    assert "new" in agent.ranges and agent.ranges["new"].is_valid(5.0)
    assert a.created_count == 1


def test_open_signal_is_accepted_absent_or_present_until_judged():
    a = Alex(seed=0)
    a.step({"g": 1.0}, "turn")
    a.step({"h": 0.0}, "other")  # h appears: agent 0 gets an open cell for h
    assert a.agents[0].open_signals == ("h",)
    assert a.propose({"g": 1.0}) == "turn"


def test_no_observation_at_all():
    a = Alex(seed=0, initial_width=0.02)
    assert a.step({}, 1) == 1
    assert a.propose({}) == 1
    a.step({"x": 1.0}, 2)  # agent 0 is open to the new x: judged, it takes a range on x, then is cut
    first = a.agents[0]
    assert "x" in first.ranges and not first.ranges["x"].is_valid(1.0) and first.confidence < 0.5
    assert a.propose({}) == 2  # no agent for "nothing seen" any more: the last action is kept


# -- actions ----------------------------------------------------------------------------------------------


def test_action_tolerance():
    a = Alex(seed=0, action_tolerance=0.5)
    a.step({"x": 0.0}, 10.0)
    a.step({"x": 0.0}, 10.4)  # the same action: the agent is confirmed, nothing new
    assert a.created_count == 1 and a.agents[0].confidence == pytest.approx(0.9)


def test_action_space_set_and_interval():
    a = Alex(action_space={-1, 0, 1})
    with pytest.raises(ValueError, match="tutor action 2 is outside the action space"):
        a.step({"x": 0.0}, 2)
    b = Alex(action_space=Interval(-100, 100))
    assert b.step({"x": 0.0}, 99.5) == 99.5
    with pytest.raises(ValueError, match="-101"):
        b.step({"x": 0.0}, -101)


def test_bad_action_values():
    a = Alex()
    with pytest.raises(ValueError, match="not hashable"):
        a.step({"x": 0.0}, [1])
    with pytest.raises(ValueError, match="finite"):
        a.step({"x": 0.0}, float("nan"))
    with pytest.raises(ValueError, match="finite"):
        a.step({"x": 0.0}, 10**400)  # an integer beyond floats
    assert a.agents == ()


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # validable margins beyond floats
def test_ranges_stay_finite_near_the_largest_floats():
    """An infinite bound means "no range": a range growing past the largest float keeps a finite bound."""
    a = Alex(seed=0)
    for v in (0.5e308, 1.5e308, 1.5e308, 1.7e308, 1.79e308, 1.795e308, 1.6e308):
        a.step({"x": v}, "b" if v > 1e308 else "a")
    for g in a.agents:
        assert math.isfinite(g.ranges["x"].lo) and math.isfinite(g.ranges["x"].hi) and not g.open_signals
    assert a.propose({"x": 1.795e308}) == "b"


# -- bad input changes nothing -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("obs", "action", "culprit"),
    [
        ({"x": float("nan")}, 1, "'x'"),
        ({"x": 0.5, "y": math.inf}, 1, "'y'"),
        ({"x": 0.5, 3: 1.0}, 1, "3"),
        ({"x": "0.5"}, 1, "'x'"),
        ([("x", 0.5)], 1, "mapping"),
        ({"x": 0.5}, "z", "'z'"),
    ],
)
def test_bad_input_raises_naming_the_culprit_and_changes_nothing(obs, action, culprit):
    a = grown(action_space={"a", "b"})
    before = json.dumps(a.to_dict(), sort_keys=True)
    with pytest.raises(ValueError, match=culprit):
        a.step(obs, action)
    if action != "z":  # propose checks the observations the same way
        with pytest.raises(ValueError, match=culprit):
            a.propose(obs)
    assert json.dumps(a.to_dict(), sort_keys=True) == before


def test_bad_parameters():
    for kw, what in (({"alpha": 2.0}, "alpha"), ({"autonomy": "wander"}, "autonomy"),
                     ({"delta_min": 0.5, "delta_max": 0.1}, "delta_min"), ({"seed": -1}, "seed"),
                     ({"initial_width": float("nan")}, "initial_width"), ({"action_space": 5}, "action_space"),
                     ({"autonomy": "nearest"}, "now called 'guess'")):
        with pytest.raises(ValueError, match=what):
            Alex(**kw)


def test_parameters_are_read_only_and_old_snapshots_keep_loading():
    a = grown(seed=1)
    with pytest.raises(AttributeError):
        a.alpha = 0.5
    old = a.to_dict()
    old["params"]["autonomy"] = "nearest"  # what snapshots written before the rename say
    b = Alex.from_dict(old)
    assert b.autonomy == "guess" and b.to_dict() == a.to_dict()


# -- identity, aliases, snapshots ------------------------------------------------------------------------


def test_params_clone_and_repr():
    a = grown(seed=3, autonomy="ask")
    assert a.params["seed"] == 3 and a.autonomy == "ask"
    c = a.clone()
    assert c.params == a.params and c.agents == ()
    assert repr(a) == "Alex(autonomy='ask', seed=3)"


def test_river_aliases():
    a = Alex(seed=0)
    assert a.learn_one({"x": 1.0}, 5) is None
    assert a.predict_one({"x": 1.0}) == 5 == a.propose({"x": 1.0})


def test_snapshot_is_json_and_round_trips():
    a = grown(seed=2)
    d = json.loads(json.dumps(a.to_dict()))
    b = Alex.from_dict(d)
    assert [ag.id for ag in b.agents] == [ag.id for ag in a.agents]
    assert b.agents == a.agents
    for v in np.linspace(-0.5, 1.5, 25):
        assert b.propose({"x": float(v)}) == a.propose({"x": float(v)})
    for v in np.linspace(-0.5, 1.5, 25):
        assert b.step({"x": float(v)}, "a") == a.step({"x": float(v)}, "a")
    assert b.to_dict() == a.to_dict()


def test_from_dict_rejects_garbage():
    with pytest.raises(ValueError, match="snapshot"):
        Alex.from_dict({"version": 1})
    with pytest.raises(ValueError, match="snapshot"):
        Alex.from_dict({"version": 2})
    for version in (99, 0, True, "2", None):
        with pytest.raises(ValueError, match=f"unsupported snapshot version {version!r}: this ALEX reads versions 1, 2"):
            Alex.from_dict({"version": version})


V1 = Path(__file__).parent.parent / "fixtures" / "snapshots_v1.json"


@pytest.mark.parametrize("kind", ["discrete", "continuous"])
def test_a_version_1_snapshot_is_converted_and_decides_as_it_did(kind):
    """Snapshots written by the learner before percepts, memory and local models (version 1, kept in
    ``tests/fixtures``, written with the proposals that learner made) load as version 2: the same agents,
    and the same proposals (continuous: within the old learner's tolerance, 0.1, since valid agents'
    proposals are now blended by confidence)."""
    case = json.loads(V1.read_text())[kind]
    old = case["snapshot"]
    a = Alex.from_dict(old)
    assert a.to_dict()["version"] == 2
    assert [g.id for g in a.agents] == [g["id"] for g in old["agents"]]
    assert all(set(g.ranges) == set(o["ranges"]) for g, o in zip(a.agents, old["agents"]))
    got = [a.propose(x) for x in case["probes"]]
    if kind == "discrete":
        assert got == case["proposals"]
    else:
        assert max(abs(g - e) for g, e in zip(got, case["proposals"])) <= 0.1
    # Converted, it round-trips as any version 2 snapshot and goes on learning.
    b = Alex.from_dict(json.loads(json.dumps(a.to_dict())))
    assert b.to_dict() == a.to_dict()
    x, act = case["probes"][0], case["proposals"][0]
    assert b.step(x, act) == a.step(x, act) and b.to_dict() == a.to_dict()


@pytest.mark.parametrize("spoil", [
    lambda d: d["agents"][0].update(action=99),
    lambda d: d.update(actions=[]),
    lambda d: d["agents"][0].update(id=2**70),
    lambda d: d["agents"][0].update(selections=2**70),
    lambda d: d.update(next_id=10**300),
    lambda d: d.update(steps=-1),
    lambda d: d["agents"][0].update(confidence=1.5),
    lambda d: d["agents"][1].update(id=d["agents"][0]["id"]),
    lambda d: d["signals"].update(low=[0.0, 1.0]),
])
def test_from_dict_refuses_a_snapshot_whose_parts_do_not_fit(spoil):
    d = json.loads(json.dumps(grown().to_dict()))
    spoil(d)
    with pytest.raises(ValueError):
        Alex.from_dict(d)


def test_snapshots_hold_only_json_numbers():
    a = Alex(seed=0)
    a.step({}, 1)  # no signal at all: nothing observed, every scale undefined
    text = json.dumps(a.to_dict(), allow_nan=False)
    assert Alex.from_dict(json.loads(text)).to_dict() == a.to_dict()


def test_clone_state_is_an_independent_copy_with_what_was_learned():
    a = grown()
    b = a.clone_state()
    assert b.to_dict() == a.to_dict()
    b.step({"x": 0.25}, "b")
    assert b.to_dict() != a.to_dict() and a.propose({"x": 0.25}) == "a"


def test_the_decision_names_the_agents_as_they_were_before_the_step_destroyed_some():
    a, target, _, p = contradicted_once()
    a.step(p, 2)  # contradicted again: destroyed in this very step
    d = a.last_decision
    assert target.id in d.destroyed and target.id in d.valid and d.selected == target.id
    assert target.id not in {g.id for g in a.agents}
    assert f"destroyed=({target.id},)" in repr(d)


def test_a_pickled_learner_goes_on_exactly_as_the_original():
    a = grown(seed=4)
    for v in (-1.0, 2.0, 0.3):  # guesses and stalls leave state in the memory too
        a.step({"x": v})
    b = pickle.loads(pickle.dumps(a))
    for v in np.linspace(-1.0, 2.0, 20):
        assert b.step({"x": float(v)}) == a.step({"x": float(v)})
        assert b.last_decision == a.last_decision
    assert b.to_dict() == a.to_dict()


def test_agent_count_is_the_number_of_living_agents() -> None:
    learner = Alex(seed=0)
    assert learner.agent_count == 0
    for v, a in [(-0.01, -1), (0.01, 1), (0.03, 1), (-0.02, -1), (0.011, -1)]:
        learner.step({"velocity": v}, a)
    assert learner.agent_count == len(learner.agents) > 0
