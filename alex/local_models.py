"""Continuous actions: what a Context agent proposes when its action is a number on an :class:`Interval`.

A wheel speed, a torque or a throttle is a continuous command: a tutor never gives the same value
twice, and an agent per value would leave hundreds of agents where a few describe the behaviour. So a
continuous agent's action follows the tutor. Two models, the learner's ``action_model`` parameter:

* ``"mean"``: the running mean of the tutor's actions it was created or confirmed on (within the
  tolerance, :attr:`alex.parameters.Parameters.same_tolerance`);
* ``"linear"`` (the default): a local linear model of the action on the signals around the agent's
  creation point, ``a = b + g . (x - origin)``, fitted on the same actions by ridge regression (AMOEBA's
  context agents and LWPR's receptive fields carry such a model; Vijayakumar, D'Souza & Schaal 2005).
  The ridge is light (:data:`RIDGE`): it only keeps a slope at 0 along a direction the agent's points
  do not vary in (one point, points along a line). A stiffer one (a point one spread away, 1.0) shrank
  the slope of a pendulum's PD law fitted over a few hundredths of a radian to a third, and the
  pendulum fell where it was held (Pendulum-v1, 10 demonstrations, 10 starts x 2 draws: -893 against -333).
  ``"mean"`` is the limit of an infinitely stiff ridge. An agent only ever shown one value proposes
  exactly that value.

Each agent keeps the sufficient statistics of its fit (:attr:`ContextAgentStore.gram`, ``moment``, ``span``: ``(1 +
signals)^2 + (1 + signals) + 2`` numbers), so a fit costs one small solve and nothing of the points is kept.
Where several agents are valid their proposals are blended by confidence (:func:`alex.proposal.blend`).

>>> import numpy as np
>>> g, m = np.zeros((1, 2, 2)), np.zeros((1, 2))
>>> for x, a in ((0.0, 0.0), (1.0, 1.0), (2.0, 2.0)):
...     learn(g, m, 0, np.array([x]), np.array([0.0]), np.array([True]), a)
>>> coef = fit(g, m, np.array([0]), np.array([1.0]), ridge=0.0)
>>> coef.round(6).tolist()
[[0.0, 1.0]]
"""

from __future__ import annotations

import numpy as np

ACTION_MODELS = ("mean", "linear")
#: The ridge on each slope, in units of "one labelled point one spread away saying the slope is 0":
#: a ten-thousandth of one, enough to keep the fit well posed.
RIDGE = 0.0001
#: The ridge on the intercept: none to speak of (every agent has at least its creation point).
INTERCEPT_RIDGE = 1e-9


def design(x: np.ndarray, origin: np.ndarray, present: np.ndarray) -> np.ndarray:
    """``[1, x - origin]`` over the present signals (0 where absent or where the agent has no origin)."""
    with np.errstate(invalid="ignore"):
        d = x - origin
    return np.concatenate(([1.0], np.where(present & np.isfinite(d), d, 0.0)))


def learn(gram: np.ndarray, moment: np.ndarray, r: int, x: np.ndarray, origin: np.ndarray, present: np.ndarray,
          a: float, span: np.ndarray | None = None) -> None:
    """One labelled point ``(x, a)`` into agent ``r``'s fit (and the range ``span`` of its actions)."""
    d = design(x, origin, present)
    gram[r] += np.outer(d, d)
    moment[r] += d * a
    if span is not None:
        span[r] = (min(span[r, 0], a), max(span[r, 1], a))


def fit(gram: np.ndarray, moment: np.ndarray, rows: np.ndarray, spread: np.ndarray, ridge: float = RIDGE) -> np.ndarray:
    """The coefficients ``[b, g...]`` of ``rows`` (a row each): ridge regression on their statistics,
    each slope penalised by ``ridge * spread^2`` (a slope over one spread, in action units)."""
    penalty = np.concatenate(([INTERCEPT_RIDGE], ridge * spread * spread))
    a = gram[rows] + np.eye(penalty.size) * penalty
    return np.linalg.solve(a, moment[rows][..., None])[..., 0]


def predict(coef: np.ndarray, x: np.ndarray, origins: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Each row's proposal at ``x`` (``coef`` and ``origins`` a row per agent)."""
    with np.errstate(invalid="ignore"):
        d = x - origins
    d = np.where(present & np.isfinite(d), d, 0.0)
    return coef[:, 0] + (coef[:, 1:] * d).sum(axis=1)
