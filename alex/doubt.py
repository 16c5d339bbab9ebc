"""Doubt: a tutor's slip is not learnt (the paper's Fig. 10, made to hold for a person).

The paper observes that a tele-operation mistake leaves Context agents that "will never be reselected
as they correspond to a non-desired action and will then self-destroy": the learnt behaviour is filtered
of the tutor's mistakes. With agents that grow only to the points the tutor showed, an agent born on a
slip is rarely valid again, so it is rarely wrong, and it lives; worse, the slip punishes the agents
that were right there (two wrong steps and an agent of confidence 0.5 is gone). Measured on the rover
with the human-like tutor (a wrong command on about 6% of its steps): ALEX collected 0.72 of the tutor's
own boxes; with the same tutor making no mistakes, 0.99; with its mistakes applied to the arena but
hidden from the learners, 1.06.

A slip is recognised the way Wilson's editing of a nearest-neighbour rule (1972) recognises a noisy
example: its neighbours say otherwise. With ``doubt`` (a number of neighbours ``k``) above 0, when the
tutor acts against a valid or validable agent (a situation the learner knows: a slip happens where
the person has shown what to do, and a new situation needs no such check), the learner asks its memory
of demonstrated situations (:mod:`alex.memory`) for the ``k`` nearest ones with the same signals
present, shown more than :data:`GAP` steps ago (a trajectory's own last points are its nearest, and a
switch of action along it is no mistake). If at most :data:`AGREE` of them carry the tutor's action,
the step is **doubted**: the tutor's action is applied, it goes into the memory marked doubted, and
nothing else learns from it (no agent created, grown, confirmed or blamed; the decision's ``source``
is ``"doubted"``). A tutor who changes their mind for good is followed once the doubted steps, kept in
the memory, are among the neighbours of the next visits.

What was tried and left out (rover, both tutors): the same check where no agent knew the situation
(a guess) doubted 232 of a perfect tutor's 9,900 wheel commands there (seeds 0-3), in exactly the places
it was teaching something new; putting every new agent on trial and destroying it when the neighbours
of its origin contradicted it, a minute later, removed more of the agents born on slips (a third of
them left instead of four fifths) but also a perfect tutor's boundary agents, and on unseen seeds
(20-39) lost boxes with both tutors (human-like 0.80 of the tutor's own instead of 0.93, collector 0.91
instead of 0.985).

Steps, not seconds: the check suits a task whose situations move well apart in :data:`GAP` decisions,
as the rover's do. On a slower one a pass's own points more than GAP steps back are the nearest, and
the first steps after the tutor changes action there are doubted until its new points count; asking
for neighbours from at least two separate passes avoided that, but cost the rover its figures (the
collector's windows at 0.90 of its own over seeds 0-39 instead of 0.985). Hence off by default.

Each check is one pass over the memory (at most ``memory`` points), and only on steps where the
tutor contradicts the learner.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from .cooperation import other_than_action
from .parameters import Parameters
from .perception import Situation
from .state import LearnerState

#: Steps before now whose demonstrated situations do not judge the tutor's action (2 s at the rover's
#: 4 decisions a second; a person's slip lasts 2-4 of them).
GAP = 8
#: At most this many of the ``doubt`` neighbours may carry a doubted action: one neighbour shown late,
#: at the edge of a change of action, does not make a slip right.
AGREE = 1
_LATEST = np.iinfo(np.int64).max


def doubted(state: LearnerState, params: Parameters, situation: Situation, tutor_action: Hashable) -> bool:
    """Whether the tutor's action here is contradicted by the ``params.doubt`` nearest situations it
    showed on earlier visits (see the module docstring); fewer than that many: not doubted."""
    memory = state.memory
    rows = memory.nearest(situation.x, situation.metric, params.doubt, (state.steps - GAP, _LATEST))
    if rows.size < params.doubt:
        return False
    agree = ~other_than_action(state, tutor_action)(rows)
    return int(agree.sum()) <= AGREE
