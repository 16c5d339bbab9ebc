"""Confidence: the lambda update and death below the threshold (with the paper's arithmetic)."""

from __future__ import annotations

import pytest

from alex.confidence import is_dead, update


def test_update_is_the_papers_lambda():
    assert update(0.5, 1.0, 0.8) == pytest.approx(0.9)
    assert update(0.5, 0.0, 0.8) == pytest.approx(0.1)


def test_one_mistake_from_the_start_is_survived():
    v = update(0.5, 0.0, 0.8)
    assert v < 0.1  # IEEE doubles: 0.09999999999999998
    assert not is_dead(v, 0.1)  # the paper's arithmetic: exactly 0.1, alive


def test_two_mistakes_kill():
    assert is_dead(update(update(0.5, 0.0, 0.8), 0.0, 0.8), 0.1)


def test_clearly_below_is_dead():
    assert is_dead(0.0999, 0.1) and not is_dead(0.1001, 0.1)
