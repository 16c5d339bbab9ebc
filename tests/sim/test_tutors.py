"""The rover's scripted tutors: the collector's policy, its competence, and the human-like tutor's flaws."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sim.arena import Arena
from sim.tutors import ARC_LEFT, ARC_RIGHT, COMMANDS, FORWARD, SPIN_LEFT, SPIN_RIGHT, CollectorTutor, HumanTutor


def green(angle: float, distance: float = 200.0) -> dict[str, float]:
    return {"green_distance": distance, "green_angle": angle}


def blue(angle: float, distance: float = 300.0) -> dict[str, float]:
    return {"blue_distance": distance, "blue_angle": angle}


def frames(n: int, seed: int = 0) -> list[dict[str, float]]:
    """Varied camera frames: none, green only, blue only, both; near and far; all angles in front."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        obs: dict[str, float] = {}
        if rng.random() < 0.7:
            obs.update(green(float(rng.uniform(-1.5, 1.5)), float(rng.choice([30.0, 200.0]))))
        if rng.random() < 0.5:
            obs.update(blue(float(rng.uniform(-1.5, 1.5))))
        out.append(obs)
    return out


# -- the collector's policy ------------------------------------------------------------------------------


@pytest.mark.parametrize("obs", [{}, blue(0.0), blue(1.0)])
def test_no_green_spins_left(obs):
    assert CollectorTutor().policy(obs) == SPIN_LEFT


@pytest.mark.parametrize("obs, command", [
    (green(0.0), FORWARD),
    (green(0.1), FORWARD),
    (green(-0.15), FORWARD),
    (green(0.3), ARC_LEFT),
    (green(-0.3), ARC_RIGHT),
    (green(1.0), SPIN_LEFT),
    (green(-1.0), SPIN_RIGHT),
    (green(1.5), SPIN_LEFT),
    ({**green(0.3), **blue(-1.0)}, ARC_LEFT),  # not held: blue does not matter
    ({**green(1.0, distance=30.0), **blue(0.0)}, SPIN_LEFT),  # close but off-centre: not held
])
def test_steers_to_a_box_not_held(obs, command):
    assert CollectorTutor().policy(obs) == command


@pytest.mark.parametrize("obs, command", [
    ({**green(0.0, 30.0), **blue(0.0)}, FORWARD),
    ({**green(0.1, 40.0), **blue(0.3)}, ARC_LEFT),
    ({**green(-0.35, 20.0), **blue(-0.3)}, ARC_RIGHT),
    ({**green(0.0, 30.0), **blue(1.0)}, SPIN_LEFT),
    ({**green(0.35, 30.0), **blue(-1.0)}, SPIN_RIGHT),
])
def test_box_held_with_blue_ahead_steers_to_blue(obs, command):
    assert CollectorTutor().policy(obs) == command


@pytest.mark.parametrize("obs", [green(0.0, 30.0), green(-0.3, 40.0), green(0.35, 10.0)])
def test_box_held_without_blue_arcs_left(obs):
    assert CollectorTutor().policy(obs) == ARC_LEFT


def test_held_limits():
    tutor = CollectorTutor()
    # just outside the held box: steered to the box (forward), not to the blue area (spin right)
    assert tutor.policy({**green(0.0, 40.5), **blue(-1.0)}) == FORWARD
    assert tutor.policy({**green(0.36, 30.0), **blue(-1.0)}) == ARC_LEFT
    assert tutor.policy({**green(0.0, 40.0), **blue(-1.0)}) == SPIN_RIGHT


def test_collector_call_without_delay_is_the_policy():
    tutor = CollectorTutor()
    for obs in frames(200):
        assert tutor(obs) == CollectorTutor().policy(obs)


@pytest.mark.parametrize("delay", [1, 3])
def test_collector_delay_acts_on_an_old_frame(delay):
    seen = frames(60)
    tutor, policy = CollectorTutor(delay=delay), CollectorTutor().policy
    commands = [tutor(obs) for obs in seen]
    assert commands == [policy(seen[max(0, t - delay)]) for t in range(len(seen))]
    tutor.reset()
    assert tutor(seen[-1]) == policy(seen[-1])  # reset forgets the frames


def test_collector_refuses_a_negative_delay():
    with pytest.raises(ValueError, match="delay"):
        CollectorTutor(delay=-1)


def test_collector_collects_boxes_in_five_minutes():
    arena, tutor = Arena(), CollectorTutor()
    obs, _ = arena.reset(seed=0)
    rewards = 0
    for _ in range(1200):  # 5 simulated minutes
        obs, reward, *_ = arena.step(tutor(obs))
        rewards += reward
    assert arena.boxes >= 10
    assert rewards == arena.boxes


# -- the human-like tutor --------------------------------------------------------------------------------


def drive_with(tutor, steps: int, seed: int = 0) -> tuple[list[dict[str, float]], list[tuple[float, float]]]:
    """The frames a tutor saw and the commands it gave, driving an arena."""
    arena = Arena()
    obs, _ = arena.reset(seed=seed)
    seen, commands = [], []
    for _ in range(steps):
        command = tutor(obs)
        seen.append(obs)
        commands.append(command)
        obs, *_ = arena.step(command)
    return seen, commands


def test_human_same_seed_same_commands():
    seen = frames(300)
    a, b, c = HumanTutor(seed=5), HumanTutor(seed=5), HumanTutor(seed=6)
    ca, cb, cc = [a(o) for o in seen], [b(o) for o in seen], [c(o) for o in seen]
    assert ca == cb and a.mistakes == b.mistakes
    assert ca != cc


@pytest.mark.parametrize("jitter, lowest", [(10.0, -60.0), (60.0, -100.0)])
def test_human_commands_stay_within_the_wheels_range(jitter, lowest):
    tutor = HumanTutor(seed=1, jitter=jitter, mistake_rate=0.1)
    commands = [tutor(o) for o in frames(400)]
    values = [v for c in commands for v in c]
    assert all(isinstance(v, float) and -100.0 <= v <= 100.0 for v in values)
    assert max(values) == 100.0  # full speed plus jitter is clipped, not beyond
    assert min(values) >= lowest and (lowest > -100 or min(values) == -100.0)  # a half-speed spin less the jitter
    assert len(set(commands)) > len(COMMANDS)  # the sticks are imprecise


def test_human_without_flaws_is_the_collector():
    human = HumanTutor(seed=2, jitter=0.0, mistake_rate=0.0, reaction=0)
    seen, commands = drive_with(human, 400)
    collector = CollectorTutor()
    assert commands == [collector(o) for o in seen]
    assert human.mistakes == 0


def test_human_mistakes_counts_the_mistaken_steps():
    # a constant frame: the intended command never changes, so every mistaken step gives another command
    human = HumanTutor(seed=3, jitter=0.0, mistake_rate=0.1, delay=0)
    commands = [human({}) for _ in range(500)]
    wrong = [c != SPIN_LEFT for c in commands]
    assert human.mistakes == sum(wrong) > 0
    assert all(c in COMMANDS for c in commands)
    runs = [len(list(g)) for k, g in itertools.groupby(wrong) if k]
    assert min(runs) >= 2  # a mistake is kept 2 to 4 steps before being noticed
    human.reset()
    assert human.mistakes == 0


def test_human_default_mistake_rate_is_about_two_percent():
    human = HumanTutor(seed=4, jitter=0.0, delay=0)
    for _ in range(5000):
        human({})
    # a mistake starts on about 2% of the steps free of one and lasts 3 steps on average
    assert 0.03 < human.mistakes / 5000 < 0.09


@pytest.mark.parametrize("delay", [1, 2, 4])
def test_human_fixed_delay_acts_on_the_frame_delay_steps_ago(delay):
    seen = frames(80, seed=delay)
    human = HumanTutor(seed=0, jitter=0.0, mistake_rate=0.0, reaction=0, delay=delay)
    policy = CollectorTutor().policy
    commands = [human(o) for o in seen]
    assert commands == [policy(seen[max(0, t - delay)]) for t in range(len(seen))]
    assert commands != [policy(o) for o in seen]  # the frames are varied enough for the delay to show


@pytest.mark.parametrize("reaction", [1, 2])
def test_human_reaction_time_follows_a_change_of_intent_late_by_at_most_reaction_steps(reaction):
    seen = frames(300, seed=reaction)
    human = HumanTutor(seed=0, jitter=0.0, mistake_rate=0.0, reaction=reaction)
    wanted = [CollectorTutor().policy(o) for o in seen]
    commands = [human(o) for o in seen]
    assert commands[0] == wanted[0]
    assert commands != wanted  # some changes came late
    # every command is what the person wanted now or at most ``reaction`` steps before
    for t, c in enumerate(commands):
        assert c in wanted[max(0, t - reaction): t + 1]


def test_human_bad_parameters():
    for kw in ({"reaction": -1}, {"delay": 1.5}, {"jitter": -1.0}, {"mistake_rate": 2.0}):
        with pytest.raises(ValueError):
            HumanTutor(seed=0, **kw)


def test_human_tells_what_it_meant_at_each_step():
    """``intended`` is the command before imprecision and mistakes: the rover counts a wheel's agent as
    born on a mistake only where that wheel's command is not the meant one."""
    human = HumanTutor(seed=3, jitter=10.0, mistake_rate=0.1, delay=0)
    assert human.intended is None
    for _ in range(500):
        command = human({})
        assert human.intended == SPIN_LEFT  # a constant frame: the meant command never changes
        off = max(abs(c - i) for c, i in zip(command, human.intended))
        assert off > 10.0 if human.mistaken else off <= 10.0
