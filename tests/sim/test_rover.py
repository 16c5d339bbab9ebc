"""The rover experiment (paper Algorithm 4) on fixed seeds, and its command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from sim.arena import OBSERVATIONS, WHEELS
from sim.experiments import rover

SEEDS = range(5)


@pytest.fixture(scope="module")
def one_demonstration():
    """``--supervise 0`` on seeds 0-4: a demonstration, then three windows of autonomy."""
    return {seed: rover.run(seed, supervise=0) for seed in SEEDS}


def test_the_collector_collects_several_boxes_in_its_five_minutes(one_demonstration):
    assert all(r.tutor_boxes >= 10 for r in one_demonstration.values())


@pytest.mark.slow
def test_after_one_demonstration_alex_reaches_80_percent_of_the_tutor_on_4_of_5_seeds(one_demonstration):
    passed = [s for s, r in one_demonstration.items() if np.mean(r.alex_boxes) >= 0.8 * r.tutor_boxes]
    assert len(passed) >= 4, {s: (r.tutor_boxes, r.alex_boxes) for s, r in one_demonstration.items()}


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="issue 3 not reached yet: after supervision ALEX's mean is below the "
                                       "tutor's count on some of seeds 0-4 (see the README)")
def test_after_supervision_alex_does_at_least_as_well_as_the_tutor():
    for seed in SEEDS:
        r = rover.run(seed)
        assert np.mean(r.alex_boxes) >= r.tutor_boxes and min(r.alex_boxes) >= 0.8 * r.tutor_boxes, (seed, r)


def test_the_two_learners_stay_independent_and_small(one_demonstration):
    r = one_demonstration[0]
    assert set(r.agents) == {"left", "right"}
    assert all(0 < n < 1000 for n in r.agents.values())
    assert r.unshown_pairs < 0.05  # joint commands the tutor never gave are rare


def test_observations_appear_and_disappear_at_every_step_without_error():
    session = rover.Session(seed=1)
    patterns = []
    for _ in range(400):
        patterns.append(frozenset(session.obs))
        session.demonstrate(1)
    for _ in range(400):
        patterns.append(frozenset(session.obs))
        session.autonomy(1)
    assert {len(p) for p in patterns} >= {2, 4}
    assert all(p <= set(OBSERVATIONS) for p in patterns)
    changes = sum(a != b for a, b in zip(patterns, patterns[1:]))
    assert changes >= 20
    for learner in session.learners.values():
        assert set(learner.signals) == set(OBSERVATIONS)


def test_supervision_counts_corrections_only_where_the_tutor_disagrees():
    session = rover.Session(seed=0)
    session.demonstrate(400)
    corrections = session.supervise(200)
    assert 0 < corrections < 200
    # With a learner that proposes exactly the tutor's command, there is nothing to correct.
    assert rover.agree([100.0, 50.0], (100.0, 50.0)) and rover.agree([90.0, 60.0], (100.0, 50.0))
    assert not rover.agree([None, 50.0], (100.0, 50.0)) and not rover.agree([50.0, 50.0], (100.0, 50.0))


def test_same_seed_same_experiment():
    a = rover.run(3, supervise=0.5, windows=1)
    b = rover.run(3, supervise=0.5, windows=1)
    assert a == b


def test_the_human_like_tutor_makes_mistakes_that_are_counted():
    r = rover.run(0, tutor="human", supervise=0, windows=1)
    assert r.mistakes > 0
    assert sum(c["created"] for c in r.mistake_agents.values()) > 0  # a mistake is a demonstration too
    for wheel, counts in r.mistake_agents.items():
        assert counts["created"] <= r.created[wheel]  # born on a mistake: among all the agents created
        assert counts["surviving"] <= r.agents[wheel]  # and, alive, among the living ones


def test_the_tutors_own_windows_are_a_reference():
    r = rover.run(0, supervise=0, windows=2, reference=True)
    assert len(r.tutor_windows) == 2 and all(b >= 10 for b in r.tutor_windows)
    # the tutor's own pace: what it collected in the 5-minute demonstration, give or take the arena's luck
    assert all(0.6 * r.tutor_boxes <= b <= 1.4 * r.tutor_boxes for b in r.tutor_windows)
    assert rover.run(0, supervise=0, windows=1).tutor_windows is None


def test_bad_arguments():
    with pytest.raises(ValueError, match="tutor"):
        rover.run(0, tutor="robot")
    with pytest.raises(ValueError, match="supervise"):
        rover.run(0, supervise=-1)


def test_command_line_prints_the_contract_fields_and_draws_the_figures(tmp_path):
    prefix = tmp_path / "rover"
    out = subprocess.run([sys.executable, "-m", "sim", "rover", "--seed", "0", "--supervise", "1", "--windows", "1",
                          "--json", "--reference", "--plot", str(prefix)], capture_output=True, text=True, check=True)
    fields = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"tutor_boxes", "corrections", "alex_boxes", "agents"} <= set(fields)
    assert isinstance(fields["alex_boxes"], list) and len(fields["alex_boxes"]) == 1
    assert set(fields["agents"]) == {"left", "right"}
    assert len(fields["tutor_windows"]) == 1
    for name in ("trajectory", "boxes", "agent"):
        png = tmp_path / f"rover-{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_line_rejects_bad_flags():
    out = subprocess.run([sys.executable, "-m", "sim", "rover", "--supervise", "-3"], capture_output=True, text=True)
    assert out.returncode == 2 and "minutes" in out.stderr


def test_the_wheels_doubt_the_human_like_tutors_slips_and_little_else():
    """A wheel's command that the situations of earlier visits contradict is a slip (alex.doubt): in a
    5-minute demonstration a third or more of the mistaken commands are doubted, and under 2% of the
    others."""
    s = rover.Session(0, "human")
    counts = {(m, d): 0 for m in (False, True) for d in (False, True)}
    for _ in range(rover.WINDOW_MINUTES * rover.STEPS_PER_MINUTE):
        command = s.tutor(s.obs)
        mistaken = [s.tutor.mistaken and s.wheel_mistaken(command, i) for i in range(len(WHEELS))]
        s._step(command, None)
        for m, w in zip(mistaken, WHEELS):
            counts[(m, s.learners[w].last_decision.source == "doubted")] += 1
    slips, others = counts[(True, True)] + counts[(True, False)], counts[(False, True)] + counts[(False, False)]
    assert slips > 50
    assert counts[(True, True)] / slips > 0.3
    assert counts[(False, True)] / others < 0.02


def test_a_late_tutor_teaches_better_paired_with_the_frame_it_answered():
    """A tutor one decision late (its reaction and the display): paired with the current frame its
    commands answer frames the learners no longer see, and agents pile up; paired with the frame it
    answered (``lag``), fewer agents and at least as many boxes (seeds 0-1)."""
    runs = {}
    for lag in (0, 1):
        runs[lag] = [rover.run(seed, supervise=0, windows=1, session=rover.Session(seed, delay=1, lag=lag))
                     for seed in (0, 1)]
    agents = {lag: sum(sum(r.agents.values()) for r in rs) for lag, rs in runs.items()}
    boxes = {lag: sum(sum(r.alex_boxes) for r in rs) for lag, rs in runs.items()}
    assert agents[1] < 0.5 * agents[0]
    assert boxes[1] >= boxes[0]


@pytest.mark.parametrize("bad", [-1, 1.0, True])
def test_delay_and_lag_are_counts_of_decisions(bad):
    for name in ("delay", "lag"):
        with pytest.raises(ValueError, match=name):
            rover.Session(0, **{name: bad})
