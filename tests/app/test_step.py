"""A step's record is typed once where the step happens (:class:`app.worlds.step.Step`) and read as such
by the batching, the history and a replay; the store keeps its JSON and reads it back the same."""

from __future__ import annotations

import pytest

from app.kinds import make_world
from app.worlds.step import Step


def test_a_world_makes_the_record_of_its_step():
    world = make_world("mountain_car", "w", seed=0)
    first = world.step(world.check_tutor({"motor": 1}))
    assert isinstance(first, Step) and first.step == 0 and first.mode == "demonstration"
    assert first.tutor == {"motor": 1} == first.applied and first.tutored and not first.corrected
    assert first.observations == {"position": -0.5, "velocity": 0.0} and first.feedback == {"motor": "no_good"}
    world.mode = "autonomy"
    second = world.step(world.check_tutor(None))
    assert second.step == 1 and not second.tutored and second.tutor == {"motor": None}


def test_the_json_the_store_keeps_reads_back_as_the_same_step():
    step = Step(7, "autonomy", {"x": 0.25}, {"a": 1, "b": None}, {"a": 1, "b": 0}, {"a": "good", "b": "nothing"},
                {"boxes": 2}, episode=3, reward=-0.5, terminated=True)
    assert Step.from_json(step.to_json()) == step and step.corrected


def test_a_record_kept_before_modes_tallies_and_episodes_reads_with_their_defaults():
    old = {"step": 4, "observations": {"x": 1.0}, "tutor": {"a": 0}, "applied": {"a": 0}, "feedback": {"a": "good"}}
    step = Step.from_json(old)
    assert (step.mode, step.tally, step.episode) == ("demonstration", {}, 0)
    assert (step.reward, step.terminated, step.truncated) == (0.0, False, False)


@pytest.mark.parametrize("kind, tutor, reward", [("cartpole", {"push": 1}, 1.0), ("acrobot", {"torque": 1}, -1.0)])
def test_a_record_carries_what_the_simulation_gave_for_its_actions(kind, tutor, reward):
    world = make_world(kind, "w", seed=0)
    first = world.step(world.check_tutor(tutor))
    assert first.reward == reward and not first.terminated and not first.truncated


def test_a_record_says_when_the_simulation_ended_its_episode():
    world = make_world("cartpole", "w", seed=0)
    while not world.done:
        last = world.step(world.check_tutor({"push": 1}))  # always right: the pole falls
    assert last.terminated and not last.truncated


def test_a_step_in_no_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        Step(0, "dreaming", {}, {}, {})
