"""Every transition of the Adaptive Value Tracker's step."""

from __future__ import annotations

import numpy as np
import pytest

from alex.avt import GOOD, GREATER, LOWER, NONE, AdaptiveValueTracker, adapt_delta


@pytest.mark.parametrize(
    ("last", "direction", "expected"),
    [
        (NONE, GREATER, 1.0),  # first feedback: step unchanged
        (NONE, LOWER, 1.0),
        (GREATER, GREATER, 2.0),  # same direction twice: accelerate
        (LOWER, LOWER, 2.0),
        (GREATER, LOWER, 1 / 3),  # reversal: decelerate
        (LOWER, GREATER, 1 / 3),
        (GREATER, GOOD, 1 / 3),  # good: decelerate
        (NONE, GOOD, 1 / 3),
        (GOOD, GOOD, 1 / 3),
        (GOOD, GREATER, 1.0),  # a direction after good: step unchanged
    ],
)
def test_delta_transitions(last, direction, expected):
    assert adapt_delta(1.0, last, direction, 0.0, 10.0) == pytest.approx(expected)


def test_delta_is_clamped():
    assert adapt_delta(8.0, GREATER, GREATER, 0.5, 10.0) == 10.0
    assert adapt_delta(1.0, GREATER, LOWER, 0.5, 10.0) == 0.5


def test_vectorised_matches_scalar():
    last = np.array([NONE, GREATER, LOWER, GOOD])
    direction = np.array([GREATER, GREATER, GREATER, LOWER])
    got = adapt_delta(np.ones(4), last, direction, 0.0, 10.0)
    want = [adapt_delta(1.0, a, d, 0.0, 10.0) for a, d in zip(last, direction)]
    np.testing.assert_allclose(got, want)


def test_tracker_moves_value_and_remembers():
    t = AdaptiveValueTracker(0.0, 1.0, 0.01, 100.0)
    assert t.feedback(GREATER) == 1.0
    assert t.feedback(GREATER) == 3.0
    assert t.feedback(GREATER) == 7.0
    assert t.feedback(GOOD) == 7.0
    assert t.delta == pytest.approx(4 / 3)
    assert t.feedback(LOWER) == pytest.approx(7.0 - 4 / 3)  # after good: unchanged step


def test_feedback_towards_a_reached_bound_counts_as_good():
    t = AdaptiveValueTracker(1.0, 1.0, 0.01, 10.0, upper_bound=1.0)
    assert t.feedback(GREATER) == 1.0
    assert t.last == GOOD and t.delta == pytest.approx(1 / 3)


def test_bad_arguments():
    with pytest.raises(ValueError, match="delta_min"):
        AdaptiveValueTracker(0.0, 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="direction"):
        AdaptiveValueTracker(0.0, 1.0, 0.1, 1.0).feedback(5)
