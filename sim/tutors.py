"""Scripted tutors: they act as a person would, from what the learners perceive."""

from __future__ import annotations

from collections.abc import Mapping


def mountain_car_tutor(observations: Mapping[str, float]) -> int:
    """The virtual tutor of the paper's Algorithm 2: push in the direction of the velocity.

    >>> mountain_car_tutor({"position": -0.5, "velocity": 0.0}), mountain_car_tutor({"velocity": -0.01})
    (1, -1)
    """
    return -1 if observations["velocity"] < 0 else 1
