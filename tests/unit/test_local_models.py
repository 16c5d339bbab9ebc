"""Continuous actions: agents whose action follows the tutor (a running mean or a local linear model)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from alex import Alex, Interval
from alex.local_models import fit, learn, predict


def ramp(model: str, **kw) -> Alex:
    a = Alex(seed=0, action_space=Interval(-2, 2), action_model=model, **kw)
    for i in range(50):
        a.step({"x": i / 50}, 2 * i / 50 - 1)
    return a


def test_a_local_linear_model_learns_a_ramp_with_one_agent():
    a = ramp("linear")
    assert len(a.agents) == 1
    for x in (0.1, 0.3, 0.5, 0.9):
        assert a.propose({"x": x}) == pytest.approx(2 * x - 1, abs=0.05)


def test_running_means_follow_a_ramp_within_the_tolerance():
    """An agent's running mean holds while the ramp stays within the tolerance (5% of the interval: 0.2) of
    it; beyond, the guess recalls the nearest demonstrated point, which was right along the demonstration
    (condensing): no agent per tolerance of the ramp, and every proposal within the tolerance."""
    a = ramp("mean")
    assert 1 <= len(a.agents) <= 8
    for x in (0.1, 0.3, 0.5, 0.9):
        assert a.propose({"x": x}) == pytest.approx(2 * x - 1, abs=0.2)


def test_continuous_proposals_are_floats_within_the_interval():
    a = ramp("linear")
    for x in (-5.0, 0.5, 7.0):
        v = a.propose({"x": x})
        assert type(v) is float and -2.0 <= v <= 2.0
        assert type(a.clone_state().step({"x": x})) is float


@pytest.mark.parametrize("model", ["mean", "linear"])
def test_snapshots_of_continuous_learners_propose_exactly_as_the_original(model):
    a = ramp(model)
    b = Alex.from_dict(json.loads(json.dumps(a.to_dict())))
    for x in np.linspace(-0.5, 1.5, 41):
        assert b.propose({"x": float(x)}) == a.propose({"x": float(x)})
    a.step({"x": 0.33}, 1.5)
    b.step({"x": 0.33}, 1.5)
    assert a.to_dict() == b.to_dict()


def test_the_ridge_keeps_one_point_a_constant_and_a_line_recovers_its_slope():
    g, m = np.zeros((1, 3, 3)), np.zeros((1, 3))
    origin, present = np.array([0.0, 0.0]), np.array([True, True])
    learn(g, m, 0, np.array([0.0, 0.0]), origin, present, 0.7)
    assert predict(fit(g, m, np.array([0]), np.ones(2)), np.array([5.0, 5.0]), origin[None], present)[0] == \
        pytest.approx(0.7)
    for x in np.linspace(-1, 1, 21):
        learn(g, m, 0, np.array([x, 0.0]), origin, present, 0.7 + 3 * x)
    coef = fit(g, m, np.array([0]), np.ones(2), ridge=1e-9)[0]
    assert coef[:2] == pytest.approx([0.7, 3.0], abs=0.05) and abs(coef[2]) < 1e-6


def test_unknown_action_model_is_refused():
    with pytest.raises(ValueError, match="action_model"):
        Alex(action_model="cubic")
