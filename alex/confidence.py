"""Confidence of a Context agent (paper 3.3.4).

``v <- v (1 - alpha) + F alpha`` with ``F = 1`` for a correct proposal and ``F = 0`` otherwise; an agent
whose confidence falls below the death threshold destroys itself.

The paper's arithmetic gives exactly 0.1 after one mistake from the start value 0.5, and the agent lives
(it dies only below 0.1). In IEEE doubles ``0.5 * (1 - 0.8)`` is 0.09999999999999998, so a naive
comparison would kill every new agent on its first mistake. :func:`is_dead` therefore compares with a
relative tolerance far below any meaningful confidence difference.

>>> v = update(0.5, 0.0, 0.8)
>>> v < 0.1, is_dead(v, 0.1)
(True, False)
>>> is_dead(update(v, 0.0, 0.8), 0.1)
True
"""

from __future__ import annotations

import numpy as np

ALPHA = 0.8
INITIAL = 0.5
DEATH_THRESHOLD = 0.1
#: Relative tolerance of the death comparison (see the module docstring).
TOLERANCE = 1e-9


def update(v: np.ndarray | float, feedback: np.ndarray | float, alpha: float = ALPHA) -> np.ndarray | float:
    """The confidence after one feedback ``F`` in [0, 1]."""
    return v * (1.0 - alpha) + feedback * alpha


def is_dead(v: np.ndarray | float, threshold: float = DEATH_THRESHOLD) -> np.ndarray | bool:
    """Whether confidence ``v`` is below ``threshold`` (with the tolerance of the module docstring)."""
    return v < threshold * (1.0 - TOLERANCE)
