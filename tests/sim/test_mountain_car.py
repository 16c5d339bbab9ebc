"""The Mountain Car environment and the paper's experiment on fixed seeds."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from sim.experiments import mountain_car as exp
from sim.mountain_car import MountainCar
from sim.tutors import mountain_car_tutor


def test_update_function_as_written():
    env = MountainCar()
    env.reset(options={"position": -0.3, "velocity": 0.01})
    obs, reward, terminated, truncated, _ = env.step(-1)
    v = 0.01 - 0.001 + math.cos(3 * -0.3) * -0.0025
    assert obs == {"position": pytest.approx(-0.3 + v), "velocity": pytest.approx(v)}
    assert reward == pytest.approx(-1 + MountainCar.height(-0.3 + v))
    assert not terminated and not truncated


def test_bounds_and_left_wall():
    env = MountainCar()
    env.reset(options={"position": -1.19, "velocity": -0.07})
    obs, *_ = env.step(-1)
    assert obs["position"] == -1.2 and obs["velocity"] == 0.0
    env.reset(options={"position": -1.0, "velocity": 0.07})
    obs, *_ = env.step(1)
    assert obs["velocity"] == 0.07


def test_goal_and_truncation():
    env = MountainCar(max_steps=3)
    env.reset(options={"position": 0.59, "velocity": 0.05})
    assert env.step(1)[2] is True
    env.reset()
    for _ in range(3):
        *_, terminated, truncated, _ = env.step(0)
    assert truncated and not terminated


def test_same_seed_same_random_start():
    a, b = MountainCar(), MountainCar()
    assert a.reset(seed=4, options={"random": True}) == b.reset(seed=4, options={"random": True})
    assert -0.6 <= a.position <= -0.4


def test_bad_action_and_start():
    env = MountainCar()
    env.reset()
    with pytest.raises(ValueError, match="action 2"):
        env.step(2)
    with pytest.raises(ValueError, match="position"):
        env.reset(options={"position": 3.0})


def test_tutor_takes_126_steps_with_the_update_as_written():
    assert exp.episode(MountainCar(), None, tutor=True).steps == 126
    assert mountain_car_tutor({"velocity": 0.0}) == 1


@pytest.mark.parametrize("seed", [0, 1])
def test_one_demonstration_then_alone_within_two_steps_of_the_tutor_with_few_agents(seed):
    result = exp.run(seed)
    assert result.tutor_steps == 126
    assert result.alex_reached and result.alex_steps <= result.tutor_steps + 2
    assert 0 < result.agents <= 6


@pytest.mark.parametrize("seed", [0, 1])
def test_the_agents_are_cut_at_the_velocity_sign(seed):
    """The paper's Figure 6: what the tutor distinguishes is the velocity's sign, and the agents' velocity
    ranges stop there: no agent's range holds velocities of both signs."""
    _, learner, _, _ = exp.run_full(seed)
    for agent in learner.agents:
        v = agent.ranges["velocity"]
        assert v.hi < 0.0 or v.lo >= 0.0, agent


def test_learnt_agents_are_more_sensitive_to_velocity_than_to_position():
    widths = exp.run(0).median_width
    assert widths["velocity"] < widths["position"]


@pytest.mark.slow
def test_generalisation_from_three_demonstrations():
    g = exp.generalisation(seed=0)
    assert g.reached >= 19
    assert abs(g.mean_ratio - 1.0) <= 0.05


def test_command_line_json(tmp_path):
    png = tmp_path / "policy.png"
    out = subprocess.run([sys.executable, "-m", "sim", "mountain-car", "--seed", "0", "--json", "--plot", str(png)],
                         capture_output=True, text=True, check=True)
    fields = json.loads(out.stdout.strip().splitlines()[-1])
    assert fields["tutor_steps"] == 126 and fields["alex_steps"] <= 128 and fields["agents"] > 0
    assert png.stat().st_size > 10_000
