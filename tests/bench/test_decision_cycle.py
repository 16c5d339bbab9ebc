"""The decision-cycle bench's machinery: its learners are the sizes it says, its contenders are given
the same samples, and what it times as a guess is a guess.

Timings themselves are never asserted here (these machines are shared and noisy): the bench prints them.
"""

from __future__ import annotations

from collections import Counter

from bench import decision_cycle as dc


def test_a_grown_learner_has_at_least_the_agents_asked_for_and_counts_them_right():
    learner = dc.grow(60, 4)
    assert len(learner.agents) >= 60
    assert learner.created_count - learner.destroyed_count == len(learner.agents)
    assert learner.signals == tuple(f"s{i}" for i in range(4))


def test_the_mountain_car_contenders_hold_the_same_demonstrated_samples():
    learner, knn, hoeffding, observations, samples = dc.mountain_car_learners("absent", 1)
    assert 100 < samples < 400  # one demonstration of the virtual tutor: about 120 steps
    # river's KNN keeps every sample it was given (its window is larger than one demonstration).
    assert len(knn._nn) == samples
    assert hoeffding.n_nodes >= 1
    # The timed observations are ALEX's own runs with the velocity absent on about a fifth of them.
    absent = sum("velocity" not in o for o in observations) / len(observations)
    assert 0.1 < absent < 0.3
    # With the velocity missing the learner keeps its last action: no agent is needed for position alone.
    assert 0 < len(learner.agents) <= 6


def test_what_the_large_table_times_as_guesses_are_guesses_and_it_prints_a_row_per_size(capsys):
    dc.large_table([(30, 4), (30, 8)], calls=5, rounds=1)  # asserts itself that the last step guessed
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip()[:1].isdigit()]
    assert [(r[0], r[1]) for r in rows] == [("30", "4"), ("30", "8")]
    assert all(len(r) == 9 and all(float(v) > 0 for v in r[2:]) for r in rows)


def test_interleaved_times_every_contender_on_every_item():
    calls: Counter[str] = Counter()
    out = dc.interleaved({"a": lambda _i: calls.update("a"), "b": lambda _i: calls.update("b")}, range(7), 3)
    assert calls == {"a": 21, "b": 21}
    assert set(out) == {"a", "b"} and all(v > 0 for v in out.values())
