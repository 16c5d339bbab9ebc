"""Proposal: which Context agent proposes its action for a situation (paper 3.3.1, 3.3.4, 3.3.6).

In order:

1. **valid** agents (every signal of the situation within their ranges, and the same signals present as
   at their creation, see :mod:`alex.context_agents`) propose; several are the non-cooperative situation
   (a) and the most *confident* wins (ties: the larger seeded tie-break key, drawn at creation);
2. else the **validable** ones (within their ranges widened by each bound's tracker step) propose, the
   nearest winning: they are only nearly valid, and the one that needs the smallest extension is the
   most adequate (a far validable agent with a wide margin would otherwise outvote a near one, which on
   the Mountain Car pushed against the velocity);
3. else, with the tutor idle, the learner may **guess** (:func:`follow`): it recalls the nearest situation
   the tutor demonstrated (the nearest point of its memory with the situation's signals present, by the
   memory's learnt metric, the tutor's doubted slips left out, :mod:`alex.memory`), does what the tutor
   did there, and the nearest agent of that action acts it out. A demonstrated situation whose guesses
   here kept leading back is set aside (:mod:`alex.stalls`). Only a learner without a memory
   (``memory=0``) lets its agents guess (:func:`guess`): the nearest agents vote, among those with the
   situation's presence pattern; not one the tutor contradicted more than it confirmed (confidence below
   its start) while another can.

When the world says that what the learners of its effectors would do together is no command the tutor
gave (``Alex.step``'s ``follow``), the learner recalls the same way, but over the domains' widths alone
and with every point (doubted ones too): the learners of one machine's effectors (the rover's two wheels)
were shown the same situations, so they follow the same one and together give a joint command the tutor
gave, which each one's own learnt metric would not promise: each wheel guessing on its own paired their
actions into commands nobody showed on up to 31% of autonomous steps (the human-like tutor, seeds 0-39,
with the agents' vote: 0.93 of the tutor's own windows, 7 seeds below 0.8; told to follow, 0.998 and 3).

Distances are taken per signal relative to its observed domain, between the situation and each agent's
validity box (zero inside it): :mod:`alex.nearness`.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import NamedTuple

import numpy as np

from . import nearness
from .actions import ActionTable
from .context_agents import ContextAgentStore
from .memory import Demonstrations
from .perception import Situation
from .stalls import StallMemory

_NO_ROWS = np.zeros(0, dtype=np.intp)
_NO_MASK = np.zeros(0, dtype=bool)


class Proposal(NamedTuple):
    """The agents valid or validable for a situation, and the one that proposes."""

    #: Rows of the validable agents (the valid ones included).
    rows: np.ndarray
    #: Which of ``rows`` are valid.
    valid: np.ndarray
    #: The proposing agent's row, -1 if none.
    winner: int
    #: ``"valid"``, ``"validable"`` or ``""`` (none).
    source: str


NOBODY = Proposal(_NO_ROWS, _NO_MASK, -1, "")


def propose(store: ContextAgentStore, situation: Situation, validable: np.ndarray | None = None) -> Proposal:
    """The valid agents' proposal, else the validable agents'. ``validable`` replaces the store's
    validable comparison rows (see :meth:`ContextAgentStore.candidates`)."""
    if store.n == 0:
        return NOBODY
    rows, valid = store.candidates(situation.y, validable)
    if rows.size == 0:
        return Proposal(rows, valid, -1, "")
    if rows.size == 1:
        return Proposal(rows, valid, int(rows[0]), "valid" if valid[0] else "validable")
    if valid.any():
        return Proposal(rows, valid, best(store, rows[valid]), "valid")
    return Proposal(rows, valid, closest(store, rows, situation), "validable")


def best(store: ContextAgentStore, pool: np.ndarray) -> int:
    """The most confident row of ``pool`` (ties: the larger seeded tie-break key): NCS (a) resolved."""
    if pool.size == 1:
        return int(pool[0])
    c = store.confidence[pool]
    top = pool[c == c.max()]
    if top.size > 1:
        top = top[[int(store.tiebreak[top].argmax())]]
    return int(top[0])


def blend(confidence: np.ndarray, actions: np.ndarray) -> float:
    """Continuous actions: the valid agents' proposals weighted by their confidence."""
    total = float(confidence.sum())
    mean = float((confidence * actions).sum() / total) if total > 0 else float(actions.mean())
    return min(max(mean, float(actions.min())), float(actions.max()))  # rounding stays within them


def closest(store: ContextAgentStore, pool: np.ndarray, situation: Situation) -> int:
    """The row of ``pool`` nearest to the situation (ties: the most confident)."""
    if pool.size == 1 or not situation.values:
        return best(store, pool)
    return best(store, nearness.nearest(store, pool, situation))


def follow(store: ContextAgentStore, memory: Demonstrations, actions: ActionTable, situation: Situation,
           aside: list[int], trust: float, metric: np.ndarray | None = None,
           doubted: bool = True) -> tuple[int, int, Hashable] | None:
    """A guess that follows the nearest demonstrated situation (see the module docstring): the row of the
    agent that acts it out (-1: none has its action), the stall key of the situation followed, ``-(row +
    1)`` of the memory, and the tutor's action there, which is what is applied (learners that follow the
    same situation apply the joint command the tutor gave there, exactly); ``None`` if the memory has no
    point to follow. ``aside``: stall keys set aside here (negative: the memory's points; others: agents);
    ``metric`` and ``doubted``: :meth:`Demonstrations.anchor`'s."""
    skip = {-k - 1 for k in aside if k < 0}
    point = memory.anchor(situation.x, situation.scale, skip, StallMemory.NEAR, metric, doubted)
    if point < 0:
        return None
    index = int(memory.action[point])
    value = float(memory.value[point]) if index < 0 else actions.values[index]
    if store.n == 0:
        return -1, -point - 1, value
    pool = store.eligible(situation.present, situation.layout.key)
    mine = pool & actions.same_as(value)[store.action[: store.n]]
    held = [store.row_of[k] for k in aside if k >= 0 and k in store.row_of]
    if held:
        mine[held] = False
    rows = mine.nonzero()[0]
    if rows.size == 0:
        return -1, -point - 1, value
    trusted = rows[store.confidence[rows] >= trust]
    rows = trusted if trusted.size else rows
    if rows.size > 1 and situation.values:
        rows = nearness.nearest(store, rows, situation)
    return best(store, rows), -point - 1, value


def guess(store: ContextAgentStore, situation: Situation, aside: list[int], stalls: StallMemory,
          trust: float, neighbours: int = 1) -> int:
    """The row of the agent that acts on a guess (-1: none has the situation's presence pattern).

    ``aside``: ids set aside here (:meth:`StallMemory.set_aside`); ``trust``: the least confidence of an
    agent that guesses while another can (the agents' start value); ``neighbours``: how many of the
    nearest vote (:func:`vote`; 1: the nearest alone).
    """
    if store.n == 0:
        return -1
    if aside:
        rows = _guessers_but(store, situation, aside, stalls, trust)
        if isinstance(rows, int):
            return rows
    else:
        rows = store.guessers(situation.present, trust, situation.layout.key)
    if rows.size <= 1 or not situation.values:
        return best(store, rows) if rows.size else -1
    if neighbours > 1 and rows.size > neighbours:
        return vote(store, rows, situation, neighbours)
    return best(store, nearness.nearest(store, rows, situation))


def vote(store: ContextAgentStore, rows: np.ndarray, situation: Situation, k: int) -> int:
    """The ``k`` agents of ``rows`` nearest the situation vote, each by the inverse of its distance; the
    nearest agent of the action with the most votes guesses. One agent alone (``k`` 1) carried a
    condensed learner's boundary agents far beyond where the tutor showed them; three, as several
    proposers do for a valid situation, raised CartPole-v1 after 1/3 demonstrations from 350/384 to
    435/482 and LunarLander-v3 after 3 from -226 to -71 (10 starts x 2 draws)."""
    near, d2 = nearness.nearest_k(store, rows, situation, k)
    dist = np.sqrt(d2)
    weight = 1.0 / (dist + 1e-3 * (float(dist.max()) + 1e-12))
    actions = store.action[near]
    score: dict[int, float] = {}
    for a, w in zip(actions.tolist(), weight.tolist()):
        score[a] = score.get(a, 0.0) + w
    top = max(score, key=score.__getitem__)  # ties: the action of the nearer agent (inserted first)
    return int(near[actions == top][0])


def _guessers_but(store: ContextAgentStore, situation: Situation, aside: list[int], stalls: StallMemory,
                  trust: float) -> np.ndarray | int:
    """:meth:`ContextAgentStore.guessers` without the agents set aside; if they were all set aside, the
    row of the one set aside longest ago (it guesses again)."""
    rows = store.guessers(situation.present, trust, situation.layout.key)
    row_of = store.row_of
    held = [row_of[k] for k in aside if k in row_of]
    for r in held:  # a few at most
        rows = rows[rows != r]
    if rows.size or not held:
        return rows
    # The trusted ones (or, with none trusted, all) were set aside: the others with the presence pattern.
    pool = store.eligible(situation.present, situation.layout.key)
    free = pool.copy()
    free[held] = False
    rows = free.nonzero()[0]
    if rows.size:
        return rows
    held_rows = pool.nonzero()[0]
    if held_rows.size:  # every guess here led back: the one set aside longest ago guesses again
        return int(held_rows[stalls.oldest(store.ids[held_rows])])
    return rows
