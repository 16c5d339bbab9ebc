"""Doubt: a slip of the tutor where it has shown otherwise on earlier visits is applied, kept in the
memory, and learnt from by nothing else; a new situation and a lasting change of mind are learnt."""

from __future__ import annotations

import numpy as np
import pytest

from alex import Alex, Interval
from alex.doubt import AGREE, GAP


def visits(learner, passes, action, lo=0.0, hi=1.0, n=21):
    """``passes`` sweeps of x over [lo, hi] (y fixed), the tutor showing ``action`` all along, with a
    pause of more than the doubt's gap between them (the tutor idle elsewhere)."""
    for _ in range(passes):
        for v in np.linspace(lo, hi, n):
            learner.step({"x": float(v), "y": 0.0}, action)
        for _ in range(GAP + 1):
            learner.step({"x": 10.0, "y": 10.0})


def slip(learner, action, at=0.5, steps=2):
    sources = []
    for i in range(steps):
        learner.step({"x": at + 0.01 * i, "y": 0.0}, action)
        sources.append(learner.last_decision.source)
    return sources


def test_a_slip_where_the_tutor_showed_otherwise_is_doubted_and_changes_no_agent():
    a = Alex(seed=0, doubt=5)
    visits(a, 3, "a")
    before = a.to_dict()["agents"]
    assert slip(a, "b") == ["doubted", "doubted"]
    assert a.to_dict()["agents"] == before  # nothing created, grown, confirmed or blamed
    assert a.propose({"x": 0.5, "y": 0.0}) == "a"
    snapshot = a.to_dict()
    memory = snapshot["memory"]
    assert memory["doubted"][-2:] == [True, True] and memory["action"][-1] == snapshot["actions"].index("b")


def test_without_doubt_the_same_slip_is_learnt():
    a = Alex(seed=0)
    visits(a, 3, "a")
    assert slip(a, "b") == ["tutor", "tutor"]
    assert any(agent.action == "b" for agent in a.agents)


def test_a_new_situation_is_never_doubted():
    a = Alex(seed=0, doubt=5)
    visits(a, 3, "a")
    a.step({"x": 50.0, "y": 0.0}, "b")  # far from every agent: no agent knows it
    assert a.last_decision.source == "tutor" and a.last_decision.created is not None


def test_too_few_earlier_visits_are_no_ground_for_doubt():
    a = Alex(seed=0, doubt=5)
    for v in np.linspace(0.0, 1.0, 4):  # four points shown, and only just
        a.step({"x": float(v), "y": 0.0}, "a")
    for _ in range(GAP + 1):
        a.step({"x": 10.0, "y": 10.0})
    assert slip(a, "b", steps=1) == ["tutor"]


def test_the_last_gap_steps_do_not_judge_the_tutor():
    """A switch of action at the end of a pass no longer than GAP steps is learnt: those points are the
    visit under way, not earlier visits."""
    a = Alex(seed=0, doubt=5)
    for v in np.linspace(0.0, 0.5, GAP):
        a.step({"x": float(v), "y": 0.0}, "a")
    a.step({"x": 0.51, "y": 0.0}, "b")
    assert a.last_decision.source == "tutor"


def test_on_a_pass_slower_than_the_gap_the_first_steps_after_a_switch_are_doubted_then_learnt():
    """What the docstring of alex.doubt warns of: steps, not seconds. The pass's own points more than GAP
    steps back judge the first steps after the switch; once the new ones count, the tutor is followed."""
    a = Alex(seed=0, doubt=5)
    for v in np.linspace(0.0, 0.5, 30):
        a.step({"x": float(v), "y": 0.0}, "a")
    sources = []
    for v in np.linspace(0.51, 0.7, 3 * GAP):
        a.step({"x": float(v), "y": 0.0}, "b")
        sources.append(a.last_decision.source)
    assert sources[0] == "doubted" and "doubted" not in sources[-GAP:]
    assert a.propose({"x": 0.7, "y": 0.0}) == "b"


def test_a_lasting_change_of_mind_is_followed():
    a = Alex(seed=0, doubt=5)
    visits(a, 3, "a")
    for _ in range(6):
        visits(a, 1, "b", lo=0.4, hi=0.6, n=9)
    assert a.propose({"x": 0.5, "y": 0.0}) == "b"


def test_continuous_actions_are_doubted_beyond_the_tolerance_only():
    a = Alex(seed=0, doubt=5, action_space=Interval(-100.0, 100.0), action_tolerance=20.0)
    visits(a, 3, 100.0)
    assert slip(a, 90.0, steps=1) != ["doubted"]  # the same command, a little off: learnt
    assert slip(a, -50.0, at=0.3, steps=1) == ["doubted"]
    assert a.propose({"x": 0.3, "y": 0.0}) == pytest.approx(100.0, abs=20.0)


def test_one_agreeing_neighbour_does_not_make_a_slip_right():
    assert AGREE == 1
    a = Alex(seed=0, doubt=5)
    visits(a, 3, "a")
    slip(a, "b", steps=1)  # doubted, kept in the memory
    for _ in range(GAP + 1):
        a.step({"x": 10.0, "y": 10.0})
    assert slip(a, "b", steps=1) == ["doubted"]  # one earlier "b" among the five nearest


def test_doubt_survives_a_snapshot():
    a = Alex(seed=0, doubt=5)
    visits(a, 3, "a")
    b = Alex.from_dict(a.to_dict())
    assert b.params["doubt"] == 5
    assert slip(b, "b") == slip(a, "b") == ["doubted", "doubted"]
    assert b.to_dict() == a.to_dict()


@pytest.mark.parametrize("bad", [-1, 1.5, True, "5"])
def test_doubt_must_be_a_non_negative_int(bad):
    with pytest.raises(ValueError, match="doubt"):
        Alex(doubt=bad)
