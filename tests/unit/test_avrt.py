"""Validity ranges kept by Adaptive Value Range Trackers: extend, exclude, invert."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from alex import AdaptiveValueRangeTracker, ValidityRange
from alex.context_agents import ContextAgentStore


def make(lo=0.0, hi=1.0, delta=0.2):
    return AdaptiveValueRangeTracker(lo, hi, delta=delta, delta_min=0.01, delta_max=1.0)


def test_valid_and_validable():
    r = make()
    assert r.is_valid(0.0) and r.is_valid(1.0) and not r.is_valid(1.1)
    assert r.is_validable(1.1) and r.is_validable(-0.2) and not r.is_validable(1.3)
    v = r.validity_range
    assert v == ValidityRange(0.0, 1.0, -0.2, 1.2)
    assert v.validable_lo <= v.lo <= v.hi <= v.validable_hi


def test_include_moves_only_the_bound_beyond_the_value():
    r = make()
    r.include(1.1)
    assert r.lo == 0.0 and r.hi == pytest.approx(1.2)  # moved by its step (first feedback: unchanged)
    r.include(1.3)
    assert r.hi == pytest.approx(1.6)  # same direction again: the step doubled
    r.include(0.5)  # already valid: nothing moves
    assert (r.lo, r.hi) == (0.0, pytest.approx(1.6))


def test_include_reaches_the_value_even_with_a_small_step():
    r = make(delta=0.01)
    r.include(-0.5)
    assert r.lo == -0.5 and r.is_valid(-0.5)


def test_exclude_cuts_the_nearest_bound_just_past_the_value():
    r = make()
    r.exclude(0.9)
    assert not r.is_valid(0.9) and r.hi < 0.9 and r.lo == 0.0
    assert r.is_valid(0.8999)
    r2 = make()
    r2.exclude(0.1)
    assert not r2.is_valid(0.1) and r2.lo > 0.1 and r2.hi == 1.0


def test_exclude_adapts_the_step():
    r = make()
    r.include(1.1)  # the upper bound moved up
    d = r.delta_hi
    r.exclude(1.15)  # now down: a reversal slows the tracker
    assert r.delta_hi == pytest.approx(d / 3)


def test_a_point_range_inverts_when_excluded():
    r = make(0.5, 0.5)
    r.exclude(0.5)
    assert r.inverted


def test_confirm_slows_the_nearest_bound():
    r = make()
    r.confirm(0.9)
    assert r.delta_hi == pytest.approx(0.2 / 3) and r.delta_lo == pytest.approx(0.2)


def test_ordered_bounds_required():
    with pytest.raises(ValueError):
        AdaptiveValueRangeTracker(1.0, 0.0, 0.1, 0.01, 1.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["include", "exclude", "confirm"]), st.floats(-3, 4)), max_size=25))
def test_the_learners_agents_move_their_ranges_as_the_tracker_does(ops):
    """One rule: a one-signal agent of the learner's store and the readable tracker agree step by step."""
    tracker = make(0.0, 1.0, delta=0.2)
    store = ContextAgentStore(1)
    store.create(np.array([0.5]), np.array([0.5]), np.array([0.2]), 0, 0, 0, 0.0, 0.5)
    dmin, dmax = np.array([0.01]), np.array([1.0])
    rows = np.array([0])
    for op, o in ops:
        if tracker.inverted:
            break
        x = np.array([o])
        if op == "include":
            tracker.include(o)
            store.include(0, x, dmin, dmax)
        elif op == "exclude" and tracker.is_valid(o):  # the learner only excludes where an agent is valid
            tracker.exclude(o)
            store.exclude(rows, x, dmin, dmax)
        elif op == "confirm" and tracker.is_valid(o):
            tracker.confirm(o)
            store.confirm(rows, x, dmin, dmax)
        assert (store.lo[0, 0], store.hi[0, 0]) == (tracker.lo, tracker.hi)
        assert (store.dlo[0, 0], store.dhi[0, 0]) == (tracker.delta_lo, tracker.delta_hi)
        assert (store.last_lo[0, 0], store.last_hi[0, 0]) == (tracker.last_lo, tracker.last_hi)
