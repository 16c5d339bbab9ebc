"""Stalls: a guess that keeps bringing the learner back is set aside (alex.stalls)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from alex import Alex
from alex.stalls import StallMemory

SCALE = np.array([10.0, 10.0])
ABSENT = -np.inf


def vec(*v: float) -> np.ndarray:
    return np.array(v, dtype=float)


def feed(memory: StallMemory, decisions: list[tuple[np.ndarray, int | None]], start: int = 0,
         guess: bool = True) -> list[bool]:
    """Record each ``(situation, agent)``; agent k acts with action k (-1 for none)."""
    return [memory.record(start + t, x, k, -1 if k is None else k, guess, SCALE) for t, (x, k) in enumerate(decisions)]


def test_a_guess_that_changes_nothing_is_set_aside_after_three_returns() -> None:
    m = StallMemory(repeats=3)
    x = vec(4.0, 2.0)
    assert feed(m, [(x, 7)] * 4) == [False, False, False, True]
    assert m.set_aside(4, x, SCALE) == [7]
    # Only near where it was set aside, and only for HOLD decisions.
    assert m.set_aside(4, vec(4.0 + 0.2 * 10, 2.0), SCALE) == []
    assert m.set_aside(3 + StallMemory.HOLD, x, SCALE) == [7]  # HOLD decisions after step 3
    assert m.set_aside(4 + StallMemory.HOLD, x, SCALE) == []


def test_two_guesses_that_undo_each_other_are_both_set_aside() -> None:
    m = StallMemory(repeats=3)
    a, b = vec(4.0, 2.0), vec(6.0, 2.0)
    out = feed(m, [(a, 1), (b, 2)] * 4)
    assert out.index(True) == 6  # agent 1's third return
    assert out[7]  # and agent 2's
    assert m.set_aside(8, a + 0.1, SCALE) == [1]
    assert m.set_aside(8, b, SCALE) == [2]


def test_a_cycle_that_drifts_slowly_is_still_a_cycle() -> None:
    m = StallMemory(repeats=3)
    decisions = []
    for i in range(4):
        drift = 0.25 * i  # 2.5% of the domain per cycle, under BACK
        decisions += [(vec(4.0 + drift, 2.0), 1), (vec(6.0 + drift, 2.0), 2)]
    assert any(feed(m, decisions))


def test_only_guesses_are_watched_and_only_actions_that_undo_each_other() -> None:
    """A valid agent acts as the tutor showed; two agents with the same action do not undo each other."""
    m = StallMemory(repeats=3)
    a, b = vec(4.0, 2.0), vec(6.0, 2.0)
    assert not any(feed(m, [(a, 1), (b, 2)] * 4, guess=False))
    assert not any(feed(m, [(a, 7)] * 6, start=20, guess=False))
    m = StallMemory(repeats=3)
    assert not any(m.record(t, (a, b)[t % 2], 1 + t % 2, 5, True, SCALE) for t in range(8))


def test_progress_is_not_a_stall() -> None:
    """The same guess again and again while the situation moves on (an approach) is never set aside."""
    m = StallMemory(repeats=3)
    assert not any(feed(m, [(vec(9.0 - 0.3 * t, 2.0), 5) for t in range(20)]))


def test_nothing_is_judged_without_a_signal_or_without_a_guess() -> None:
    m = StallMemory(repeats=3)
    assert not any(feed(m, [(vec(ABSENT, ABSENT), 3)] * 10))
    m = StallMemory(repeats=3)
    assert not any(feed(m, [(vec(4.0, 2.0), None)] * 10))


def test_a_decision_in_between_or_a_gap_in_time_breaks_the_count() -> None:
    m = StallMemory(repeats=3)
    x = vec(4.0, 2.0)
    assert not any(m.record(t, x, 7, 7, True, SCALE) for t in (0, 2, 4, 6, 8, 10))  # never consecutive


def test_a_different_presence_is_a_different_situation() -> None:
    m = StallMemory(repeats=3)
    assert not any(feed(m, [(vec(4.0, 2.0), 1), (vec(4.0, ABSENT), 1)] * 4))


def test_off_clear_and_forget() -> None:
    m = StallMemory(repeats=0)
    assert not any(feed(m, [(vec(4.0, 2.0), 7)] * 10))
    m = StallMemory(repeats=3)
    feed(m, [(vec(4.0, 2.0), 7)] * 4)
    m.forget((7,))
    assert m.set_aside(4, vec(4.0, 2.0), SCALE) == []
    feed(m, [(vec(4.0, 2.0), 8)] * 4, start=10)
    m.clear()
    assert m.set_aside(14, vec(4.0, 2.0), SCALE) == [] and m.recent == []


def test_snapshot_round_trip() -> None:
    m = StallMemory(repeats=3)
    feed(m, [(vec(4.0, ABSENT), 1), (vec(6.0, ABSENT), 2)] * 4)
    copy = StallMemory.from_dict(json.loads(json.dumps(m.to_dict())), 3)
    assert copy.to_dict() == m.to_dict()
    assert copy.set_aside(8, vec(4.0, ABSENT), SCALE) == m.set_aside(8, vec(4.0, ABSENT), SCALE)
    with pytest.raises(ValueError, match="stalls: a count"):
        StallMemory.from_dict({**m.to_dict(), "returns": [[1, -1]]}, 3).check(2, 10, 3, 3)


# -- in the learner -----------------------------------------------------------------------------------

#: A world where two guesses undo each other: at s=4 the action "p" leads to s=6, at s=6 "q" leads back
#: to 4; anything else leads out (s=9). Nobody showed 4 or 6.
def trap(s: float, action: str) -> float:
    if s == 4.0 and action == "p":
        return 6.0
    if s == 6.0 and action == "q":
        return 4.0
    return 9.0


def taught(shifted: bool = False, **params) -> Alex:
    """Agents e (s=0), z (10), p (3) and q (7); ``shifted``: after one at s=1.5 was created and destroyed
    (and two e's were shown beside it), so that agent ids and rows differ. Without a memory (``memory=0``,
    unless given) the agents guess themselves (:func:`alex.proposal.guess`): what is set aside is an agent;
    with one, the guess recalls the memory's points, which are set aside instead (tests below)."""
    params.setdefault("memory", 0)
    learner = Alex(seed=0, **params)
    lessons = [(0.0, "e"), (10.0, "z")]
    if shifted:
        lessons += [(1.5, "x"), (1.5, "e"), (1.45, "e"), (1.55, "e")]  # contradicted twice: x dies
    for s, a in lessons + [(3.0, "p"), (7.0, "q")]:
        learner.step({"s": s}, tutor_action=a)
        learner.step({}, None)  # an idle step between lessons: none continues another
    if shifted:
        assert "x" not in {a.action for a in learner.agents}
        assert [a.id for a in learner.agents] != list(range(len(learner.agents)))
    return learner


def run(learner: Alex, steps: int = 60) -> int | None:
    """Steps until the learner leaves the cycle (None: it never does)."""
    s = 4.0
    for t in range(steps):
        s = trap(s, learner.step({"s": s}))
        if s == 9.0:
            return t
    return None


def test_without_the_memory_the_learner_cycles_for_ever() -> None:
    assert run(taught(stall_repeats=0)) is None


@pytest.mark.parametrize("shifted", [False, True])
def test_the_learner_leaves_a_two_cycle_and_reports_what_it_set_aside(shifted) -> None:
    learner = taught(shifted)
    t = run(learner)
    assert t is not None and t < 12
    d = learner.last_decision
    assert d is not None and d.source == "guess" and d.set_aside


def primed(**params) -> Alex:
    """Taught, then idle in the trap until "p" is set aside at s=4 (and "q" at s=6); back at s=4."""
    learner = taught(stall_repeats=3, **params)
    s = 4.0
    for _ in range(8):  # "p" and "q" are set aside after their third returns, at steps 6 and 7
        s = trap(s, learner.step({"s": s}))
    assert s == 4.0
    p = next(a.id for a in learner.agents if a.action == "p")
    assert p in learner._state.stalls.set_aside(learner.steps, np.array([4.0]), np.array([10.0]))
    return learner


def test_propose_respects_what_is_set_aside_and_the_tutor_clears_it() -> None:
    learner = primed()
    assert learner.propose({"s": 4.0}) != "p"
    learner.step({"s": 9.0}, tutor_action="z")  # the tutor acts elsewhere: no new agent near s=4
    assert learner.propose({"s": 4.0}) == "p"


def test_a_snapshot_keeps_what_is_set_aside() -> None:
    learner = primed()
    copy = Alex.from_dict(json.loads(json.dumps(learner.to_dict())))
    assert copy.to_dict() == learner.to_dict()
    for s in (4.0, 6.0, 4.0, 6.0):
        assert copy.step({"s": s}) == learner.step({"s": s})
        assert copy.last_decision == learner.last_decision


@pytest.mark.parametrize("bad, what", [
    ({"aside": [[0, 3, [float("nan")]]]}, "finite"),
    ({"aside": [["2", 3, [4.0]]]}, "integer"),
    ({"aside": [[True, 3, [4.0]]]}, "integer"),
    ({"aside": [[99, 3, [4.0]]]}, "agent id"),
    ({"aside": [[0, 10**9, [4.0]]]}, "step"),
    ({"aside": [[0, 3, [4.0, 1.0, 2.0]]]}, "at most"),
    ({"aside": [[0, 3, [4.0]], [0, 4, [4.0]]]}, "twice"),
    ({"recent": [[3, [4.0], 0, 77]]}, "action index"),
    ({"returns": [[0, 1.9]]}, "integer"),
    ({"recent": [[3, [4.0], 0]]}, "not a stall memory"),
    ({"recent": None}, "not a stall memory"),
])
def test_a_bad_stall_memory_in_a_snapshot_is_refused_by_name(bad, what) -> None:
    snapshot = primed().to_dict()
    snapshot["stalls"] = {**snapshot["stalls"], **bad}
    with pytest.raises(ValueError, match=f"stalls.*{what}"):
        Alex.from_dict(snapshot)


def test_a_snapshot_without_a_stall_memory_still_loads() -> None:
    snapshot = primed().to_dict()
    del snapshot["stalls"]
    assert Alex.from_dict(snapshot).propose({"s": 4.0}) == "p"


def test_a_new_signal_does_not_make_propose_and_step_disagree_nor_free_what_is_set_aside() -> None:
    learner = primed()
    probe = {"s": 4.0, "new": 1.0}
    assert learner.propose(probe) == learner.step(probe)
    learner = primed()
    learner.step({"other": 1.0})  # a new sensor somewhere else
    assert learner.propose({"s": 4.0}) != "p"


def test_valid_agents_are_trusted_even_when_they_undo_each_other() -> None:
    """Only guesses are watched: where the tutor showed p at 4 and q at 6, the cycle is the tutor's."""
    learner = Alex(seed=0)
    for s, a in ((0.0, "e"), (10.0, "z"), (4.0, "p"), (6.0, "q")):
        learner.step({"s": s}, tutor_action=a)
        learner.step({}, None)
    s, seen = 4.0, set()
    for _ in range(60):
        s = trap(s, learner.step({"s": s}))
        seen.add(learner.last_decision.source)
        assert not learner.last_decision.set_aside and not learner._state.stalls.aside
    assert s in (4.0, 6.0) and seen == {"valid"}


def test_actions_equal_within_the_tolerance_do_not_undo_each_other() -> None:
    """Two guesses whose actions are the same action (within ``action_tolerance``) are no cycle."""
    learner = Alex(seed=0, action_tolerance=0.1)
    for s, a in ((0.0, -5.0), (10.0, 5.0), (3.0, 1.0), (7.0, 1.05)):
        learner.step({"s": s}, tutor_action=a)
        learner.step({}, None)  # two agents, 1.0 and 1.05, not one grown from 3 to 7
    assert len(learner.agents) == 4
    s = 4.0
    for _ in range(30):
        a = learner.step({"s": s})
        s = 6.0 if s == 4.0 and abs(a - 1.0) < 0.1 else 4.0 if s == 6.0 and abs(a - 1.0) < 0.1 else 9.0
        assert not learner.last_decision.set_aside
    assert s != 9.0


def test_when_every_guess_here_was_set_aside_the_oldest_guesses_again() -> None:
    """Not the last action kept for ever: the agent set aside longest ago acts."""
    learner = Alex(seed=0)
    for s, a in ((3.0, "p"), (0.0, "e")):
        learner.step({"s": s}, tutor_action=a)
        learner.step({}, None)
    sources = []
    for _ in range(12):  # s=1.5 never moves: both guesses are set aside in turn
        learner.step({"s": 1.5})
        sources.append(learner.last_decision.source)
    assert set(sources) == {"guess"}


def test_propose_judges_nearness_with_the_domains_step_will_see() -> None:
    """A value beyond a signal's observed domain widens it in step(); propose() must judge as step does."""
    learner = Alex(seed=0, stall_repeats=3)
    for obs, a in (((0, 0), "e"), ((10, 10), "z"), ((3, 9.4), "p"), ((7, 9.4), "q")):
        learner.step({"s": obs[0], "w": obs[1]}, tutor_action=a)
        learner.step({}, None)
    s = 4.0
    for _ in range(8):
        s = trap(s, learner.step({"s": s, "w": 9.4}))
    assert s == 4.0
    probe = {"s": 4.0, "w": 11.0}  # 1.6 from where p was set aside: beyond 15% of 10, within 15% of 11
    assert learner.propose(probe) == learner.step(probe)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from([4.0, 6.0, 4.0, 6.0, 4.2, 9.0]), min_size=1, max_size=30),
       st.sampled_from([{"s": 4.0}, {"s": 6.0}, {"s": 4.0, "new": 1.0}, {"s": 4.0, "w": 3.0}, {"s": 40.0}, {}]))
def test_propose_is_what_step_does_next_whatever_is_set_aside(walk, probe) -> None:
    learner = taught()
    for s in walk:
        learner.step({"s": s})
    assert learner.propose(probe) == learner.step(probe)


def test_stall_repeats_is_checked() -> None:
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="stall_repeats"):
            Alex(stall_repeats=bad)
