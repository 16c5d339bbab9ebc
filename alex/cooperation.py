"""The Context agents' cooperative behaviour: how they resolve the non-cooperative situations (paper 3.3.3).

With the tutor acting (:func:`learn_from_tutor`), in this order:

* **agreement** (the nominal behaviour, :func:`reward_agreement`): a valid agent proposing the tutor's
  action gets F = 1 (its confidence rises) and its trackers a "good";
* **(b) contradiction** (:func:`resolve_contradiction`): a valid agent whose action is not the tutor's
  gets F = 0 and cuts one bound to exclude the situation; a validable agent that won with another
  action gets F = 0;
* **(c) incompetence** (:func:`resolve_incompetence`), when no valid agent proposed the tutor's action:
  the selected validable agent grows to include the situation if it proposed the tutor's action, else
  the nearest validable agent with that action; else the agent that acted at the previous step grows
  to include it, if it has the tutor's action and ranges on exactly the present signals (the tutor is
  going on with what it just showed, ``extend_previous``); else a new agent is created around the
  situation with the tutor's action;
* **self-destruction** (:func:`self_destroy`): an agent whose confidence fell below the death threshold,
  or whose range inverted, destroys itself.

**(a) several proposers** is resolved by confidence when the proposal is made
(:func:`alex.proposal.best`); with the tutor acting it is settled by judging every valid agent as
above. Without the tutor nothing is learned by default; with ``learn_in_autonomy`` the paper's rules
apply in autonomy too (:func:`resolve_conflict_alone`). Incompetence with the tutor idle is the
learner's ``autonomy`` choice (guess, maintain, ask; :mod:`alex.proposal`).
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np

from . import confidence
from .feedback import Feedback
from .context_agents import ContextAgentStore
from .parameters import Parameters
from .perception import Situation
from .proposal import Proposal, closest
from .state import LearnerState


@dataclass
class Changes:
    """What the self-organisation of one decision cycle did (agent ids)."""

    created: int | None = None
    #: The previous step's agent, extended to include the situation instead of creating one.
    extended: int | None = None
    destroyed: tuple[int, ...] = ()


def learn_from_tutor(state: LearnerState, params: Parameters, situation: Situation, proposal: Proposal,
                     tutor_action: Hashable, feedback: Feedback) -> Changes:
    """Self-organise on the tutor's action (see the module docstring)."""
    store, x = state.agents, situation.x
    same = state.actions.same_as(tutor_action)
    widths = state.widths(params, situation.scale)
    _, _, dmin, dmax = widths
    changes = Changes()
    touched: list[np.ndarray] = []
    helpless = np.zeros(0, dtype=np.intp)
    competent = False
    valid_rows = proposal.rows[proposal.valid]
    if valid_rows.size:
        store.open_to_ranges(valid_rows, x, widths[0], widths[1])
        agree = same[store.action[valid_rows]]
        good, bad = valid_rows[agree], valid_rows[~agree]
        if good.size:
            competent = True
            reward_agreement(store, good, x, params.alpha, dmin, dmax)
        if bad.size:
            helpless = resolve_contradiction(store, bad, x, params.alpha, dmin, dmax)
            touched.append(bad)
    w = proposal.winner
    winner_validable = w >= 0 and proposal.source == "validable"
    if winner_validable and feedback is Feedback.NO_GOOD:  # (b) for a validable proposal
        store.judge(w, 0.0, params.alpha)
        touched.append(np.array([w]))
    if feedback is Feedback.GOOD and w >= 0:
        store.selections[w] += 1
    if not competent:
        resolve_incompetence(state, params, situation, proposal, tutor_action, feedback, same, widths, changes)
    changes.destroyed = self_destroy(state, params, touched, helpless)
    return changes


def reward_agreement(store: ContextAgentStore, rows: np.ndarray, x: np.ndarray, alpha: float, dmin: np.ndarray,
                     dmax: np.ndarray) -> None:
    """Valid agents that proposed the tutor's action: F = 1, and a "good" to their trackers."""
    store.judge(rows, 1.0, alpha)
    store.confirm(rows, x, dmin, dmax)


def resolve_contradiction(store: ContextAgentStore, rows: np.ndarray, x: np.ndarray, alpha: float, dmin: np.ndarray,
                          dmax: np.ndarray) -> np.ndarray:
    """NCS (b): valid agents whose action is not the tutor's get F = 0 and exclude the situation.

    Returns the rows that cannot exclude it (no range at all): they destroy themselves.
    """
    store.judge(rows, 0.0, alpha)
    return store.exclude(rows, x, dmin, dmax)


def resolve_incompetence(state: LearnerState, params: Parameters, situation: Situation, proposal: Proposal,
                         tutor_action: Hashable, feedback: Feedback, same: np.ndarray,
                         widths: tuple[np.ndarray, ...], changes: Changes) -> None:
    """NCS (c), no valid agent proposing the tutor's action: grow a validable agent, extend the previous
    step's agent, or create one. ``same``: which entries of the actions table are the tutor's action;
    ``widths``: :meth:`Parameters.widths` now."""
    store, x = state.agents, situation.x
    half, delta0, dmin, dmax = widths
    validable = proposal.rows[~proposal.valid]
    grow = validable[same[store.action[validable]]] if validable.size else validable
    if grow.size:
        w = proposal.winner
        selected = proposal.source == "validable" and feedback is Feedback.GOOD
        k = w if selected else closest(store, grow, situation)
        store.include(k, x, dmin, dmax)
        if k == w:
            store.judge(k, 1.0, params.alpha)
    elif not extend_previous(state, params, situation, tutor_action, dmin, dmax, changes):
        changes.created = create(state, params, situation, tutor_action, half, delta0)


def extend_previous(state: LearnerState, params: Parameters, situation: Situation, tutor_action: Hashable,
                    dmin: np.ndarray, dmax: np.ndarray, changes: Changes) -> bool:
    """Incompetence along a demonstrated trajectory: the previous step's agent grows to include it.

    The paper has the previously selected Context agent create the new one. When that agent has the
    tutor's action and ranges on exactly the signals present, the tutor is continuing what it just
    showed there, and the agent's ranges grow along the trajectory (its trackers accelerating on
    repeated growth) instead of leaving a new agent at every step. The tutor's changes of action cut
    the ranges back (NCS b), so the ranges come from what the tutor distinguishes: on the Mountain
    Car a handful of agents whose velocity ranges are cut at the velocity's sign changes, against
    one new agent per step without it. ``extend_previous=False`` always creates.
    """
    store = state.agents
    if not params.extend_previous or state.previous_id is None:
        return False
    r = store.row_of.get(state.previous_id)
    if r is None or not state.actions.same(state.actions.values[store.action[r]], tutor_action):
        return False
    ranged = np.isfinite(store.lo[r]) & np.isfinite(store.hi[r])
    if not np.array_equal(ranged, situation.present):
        return False
    store.include(r, situation.x, dmin, dmax)
    changes.extended = int(store.ids[r])
    return True


def create(state: LearnerState, params: Parameters, situation: Situation, action: Hashable, half: np.ndarray,
           delta0: np.ndarray) -> int:
    """A new Context agent around the situation with ``action``; returns its id."""
    agent_id = state.new_id()
    state.agents.create(situation.x, half, delta0, state.actions.index(action), agent_id, state.steps,
                        float(state.rng.random()), params.initial_confidence)
    state.created_count += 1
    return agent_id


def resolve_conflict_alone(state: LearnerState, params: Parameters, situation: Situation,
                           proposal: Proposal) -> Changes:
    """``learn_in_autonomy``: the selected validable agent grows to include the situation; valid agents
    outvoted by another action exclude it (paper 3.3.4: an agent less confident than another "has to
    self-organize its context description to exclude the current situation")."""
    store, x, w = state.agents, situation.x, proposal.winner
    _, _, dmin, dmax = state.widths(params, situation.scale)
    if proposal.source == "validable":
        store.include(w, x, dmin, dmax)
        return Changes()
    valid_rows = proposal.rows[proposal.valid]
    losers = valid_rows[store.action[valid_rows] != store.action[w]]
    helpless = store.exclude(losers, x, dmin, dmax)
    return Changes(destroyed=self_destroy(state, params, [losers], helpless))


def self_destroy(state: LearnerState, params: Parameters, touched: list[np.ndarray],
                 helpless: np.ndarray) -> tuple[int, ...]:
    """Agents whose confidence fell below the threshold, or whose ranges crossed, destroy themselves."""
    if not touched:
        return ()
    store = state.agents
    rows = np.unique(np.concatenate(touched))
    dead = rows[confidence.is_dead(store.confidence[rows], params.death_threshold) | store.inverted(rows)]
    dead = np.union1d(dead, helpless).astype(np.intp)
    if not dead.size:
        return ()
    ids = tuple(store.ids[dead].tolist())
    store.remove(dead)
    state.destroyed_count += dead.size
    return ids
