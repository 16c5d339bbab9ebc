"""ALEX, the Adaptive Learner by EXperiments (Verstaevel et al.): learning from demonstration with a
self-organising set of Context agents. numpy only; nothing here knows of the web.

>>> from alex import Alex
>>> motor = Alex(seed=1)
>>> motor.step({"position": -0.5, "velocity": 0.0}, tutor_action=1)
1
"""

from __future__ import annotations

from .actions import Interval
from .avrt import AdaptiveValueRangeTracker
from .avt import AdaptiveValueTracker
from .context_agents import ContextAgent
from .feedback import Feedback
from .decision import Decision
from .learner import Alex
from .parameters import Parameters
from .validity import ValidityRange

__all__ = [
    "AdaptiveValueRangeTracker",
    "AdaptiveValueTracker",
    "Alex",
    "ContextAgent",
    "Decision",
    "Feedback",
    "Interval",
    "Parameters",
    "ValidityRange",
]
