"""Perception: one path from observations to the situation, for step and propose alike."""

from __future__ import annotations

import numpy as np
import pytest

from alex import Alex
from alex.perception import Perception, read
from alex.signals import Signals


def test_the_vector_holds_present_values_and_minus_infinity_for_absent_ones():
    sig = Signals()
    sig.add(("a", "b", "c"))
    sig.observe([0, 1, 2], [0.0, 0.0, 0.0])
    sit = Perception(sig).perceive({"c": 3.0, "a": 1.0})
    assert sit.x.tolist() == [1.0, -np.inf, 3.0]
    assert sit.y.tolist() == [-1.0, np.inf, -3.0, 1.0, -np.inf, 3.0]
    assert sit.present.tolist() == [True, False, True] and not sit.new


def test_perceiving_changes_nothing_and_taking_in_learns_signals_and_domains():
    sig = Signals()
    perception = Perception(sig)
    sit = perception.perceive({"a": 2.0, "b": -1.0})
    assert sig.names == [] and sit.new == ("a", "b") and sit.x.size == 0
    sit, added = perception.take_in(sit, {"a": 2.0, "b": -1.0})
    assert added == 2 and sig.names == ["a", "b"] and sit.x.tolist() == [2.0, -1.0]
    sit = perception.perceive({"a": 4.0})
    assert sig.domain("a") == (2.0, 2.0) and sit.widens
    assert sit.scale[0] == 2.0  # the domain as it will be once taken in
    perception.take_in(sit, {"a": 4.0})
    assert sig.domain("a") == (2.0, 4.0)


@pytest.mark.parametrize(("obs", "culprit"), [
    ({"x": float("nan")}, "'x'"), ({"x": 1.0, 3: 1.0}, "3"), ({"x": "1"}, "'x'"), ({"x": 1j}, "'x'"),
    ([("x", 1.0)], "mapping"), ({"x": 1e400}, "'x'"), ({"x": 10**400}, "'x'"), ({"x": np.complex64(1 + 2j)}, "'x'"),
])
def test_bad_observations_are_named(obs, culprit):
    with pytest.raises(ValueError, match=culprit):
        read(obs)


def test_numbers_of_any_numeric_type_are_read_as_floats():
    assert read({"a": 1, "b": np.float32(0.5), "c": np.int64(3)}) == (("a", "b", "c"), [1.0, 0.5, 3.0])


def test_the_order_of_the_names_does_not_matter():
    a = Alex(seed=0)
    a.step({"g": 1.0, "b": 2.0}, "push")
    assert a.propose({"b": 2.0, "g": 1.0}) == "push" and a.step({"b": 2.0, "g": 1.0}) == "push"
    assert a.last_decision.source == "valid"


def test_propose_sees_a_widened_domain_as_step_will():
    """A value beyond a domain widens it, which clamps every tracker's step again (to at least delta_min
    of the wider domain): the agent becomes validable there, for propose as for step."""
    a = Alex(seed=0, delta_min=0.2, delta_max=0.2, initial_width=0.02)
    a.step({"x": 0.0}, "a")
    a.step({"x": 1.0}, "b")  # "b": [0.98, 1.02], validable up to 1.22 (20% of the domain [0, 1])
    assert a.agents[1].ranges["x"].validable_hi == pytest.approx(1.22)
    # At 1.25 the domain becomes [0, 1.25], the margin 0.25: validable up to 1.27.
    assert a.propose({"x": 1.25}, guess=False) == "b"
    assert a.step({"x": 1.25}) == "b" and a.last_decision.source == "validable"


def test_a_signal_never_seen_is_left_out_by_propose_and_taken_in_by_step():
    a = Alex(seed=0)
    a.step({"x": 1.0}, "a")
    before = a.to_dict()
    assert a.propose({"x": 1.0, "new": 5.0}) == "a"
    assert a.to_dict() == before and a.signals == ("x",)
    assert a.step({"x": 1.0, "new": 5.0}) == "a" and a.signals == ("x", "new")
