"""The feedback the Exploitation mechanism sends to the Context agents (paper Algorithm 1)."""

from __future__ import annotations

from enum import Enum


class Feedback(str, Enum):
    """``GOOD``: the proposal was the tutor's action. ``NO_GOOD``: the tutor acted and no agent proposed
    that action (incompetence or contradiction). ``NOTHING``: the tutor was idle, nothing to learn.
    ``NONE``: neither tutor nor agents had anything to say (nothing demonstrated yet)."""

    GOOD = "good"
    NO_GOOD = "no_good"
    NOTHING = "nothing"
    NONE = "none"
