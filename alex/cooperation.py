"""The Context agents' cooperative behaviour: how they resolve the non-cooperative situations (paper 3.3.3).

With the tutor acting (:func:`learn_from_tutor`), in this order:

* **agreement** (the nominal behaviour, :func:`reward_agreement`): a valid agent proposing the tutor's
  action gets F = 1 (its confidence rises) and its trackers a "good"; a continuous agent's action takes
  the tutor's in (:func:`follow_tutor`, :mod:`alex.local_models`);
* **(b) contradiction** (:func:`resolve_contradiction`): a valid agent whose action is not the tutor's
  gets F = 0 and cuts one bound to exclude the situation (the signal cut gains relevance,
  :mod:`alex.percepts`); a validable agent that won with another action narrows its margin there;
* **the learner's own decision** (the proposal, else its guess, else the last action kept) was not the
  tutor's: the percepts learn which signal should have told the agents apart
  (:func:`reinforce_percepts`). Where it *was* the tutor's and no agent was valid or validable, nothing is
  created (**condensing**, ``condense``); the previous step's agent grows along (``extend_previous``);
* **(c) incompetence** (:func:`resolve_incompetence`), otherwise, when no valid agent proposed the
  tutor's action: the selected validable agent grows to include the situation if it proposed the
  tutor's action, else the nearest validable agent with that action; else the agent that acted at the
  previous step grows to include it, if it has the tutor's action and ranges on exactly the present
  signals (``extend_previous``); else a new agent is created at the situation with the tutor's action.
  No range ever grows, and no agent is made wide, over a situation the tutor showed with another action
  (:func:`grow`, :func:`clear_of_others`, :mod:`alex.memory`); a grown agent may absorb its nearest
  neighbour of the same action (:func:`absorb`);
* **self-destruction** (:func:`self_destroy`): an agent whose confidence fell below the death threshold,
  or whose range inverted, destroys itself.

**(a) several proposers** is resolved by confidence when the proposal is made
(:func:`alex.proposal.best`); with the tutor acting it is settled by judging every valid agent as
above. Without the tutor nothing is learned by default; with ``learn_in_autonomy`` the paper's rules
apply in autonomy too (:func:`resolve_conflict_alone`). Incompetence with the tutor idle is the
learner's ``autonomy`` choice (guess, maintain, ask; :mod:`alex.proposal`).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass

import numpy as np

from . import avrt, confidence, local_models
from .actions import is_number
from .feedback import Feedback
from .memory import RATE_FACTOR, RECENT
from .context_agents import ContextAgentStore
from .parameters import Parameters
from .perception import Situation
from .nearness import nearest
from .proposal import Proposal, closest
from .state import LearnerState


#: The most agents the trail keeps (:func:`join_trail`): one per set of signals seen along a trajectory.
TRAIL = 8


@dataclass
class Changes:
    """What the self-organisation of one decision cycle did (agent ids)."""

    created: int | None = None
    #: The previous step's agent, extended to include the situation instead of creating one.
    extended: int | None = None
    destroyed: tuple[int, ...] = ()
    #: An agent grown (a validable one, or the previous step's) whose neighbour of the same action may
    #: now merge into it (:func:`absorb`).
    grown: int | None = None


def learn_from_tutor(state: LearnerState, params: Parameters, situation: Situation, proposal: Proposal,
                     tutor_action: Hashable, feedback: Feedback, decided: int = -1, right: bool = False) -> Changes:
    """Self-organise on the tutor's action (see the module docstring). ``decided``: the row whose action
    the learner would have applied on its own (the proposal's winner, else its guess; -1: none);
    ``right``: whether that action was the tutor's."""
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
        agree = agrees(state, params, valid_rows, situation, tutor_action, same)
        good, bad = valid_rows[agree], valid_rows[~agree]
        if good.size:
            competent = True
            reward_agreement(state, params, good, situation, tutor_action, dmin, dmax)
        if bad.size:
            before_lo, before_hi = store.lo[bad].copy(), store.hi[bad].copy()
            helpless = resolve_contradiction(store, bad, x, params.alpha, dmin, dmax)
            touched.append(bad)
            cut = (store.lo[bad] != before_lo) | (store.hi[bad] != before_hi)
            state.percepts.credit(np.nonzero(cut)[1])
    w = proposal.winner
    winner_validable = w >= 0 and proposal.source == "validable"
    if winner_validable and feedback is Feedback.NO_GOOD:  # (b) for a validable proposal
        # Wrong beyond its ranges, within its margin: the margin was too wide there. Taking confidence
        # instead killed agents at the edge of every ramp of a continuous action (two such steps and the
        # agent is gone, with what it had learnt inside its ranges).
        store.narrow(w, x, dmin, dmax)
    if feedback is Feedback.GOOD and w >= 0:
        store.selections[w] += 1
    if decided >= 0 and not right:
        reinforce_percepts(state, params, situation, decided, tutor_action, same)
    if right and proposal.source == "" and params.condense:
        # Condensing: a guess that gives the tutor's action needs no new agent (Hart's condensed nearest
        # neighbour; RISE keeps a rule only where it is needed). The tutor going on with what it just
        # showed is a trajectory: the previous step's agent grows along if it has the action
        # (extend_previous), whoever guessed (see alex.learner, "Following a trajectory").
        if params.extend_previous:
            extend_previous(state, params, situation, tutor_action, dmin, dmax, changes)
        if params.continuous and decided >= 0 and changes.extended is None:
            follow_tutor(state, np.array([decided]), tutor_action, situation)  # the guess was confirmed
    elif not competent:
        resolve_incompetence(state, params, situation, proposal, tutor_action, feedback, same, widths, changes)
    remember(state, situation, tutor_action)
    changes.destroyed = self_destroy(state, params, touched, helpless)
    if changes.grown is not None:
        merged = absorb(state, params, changes.grown, situation)
        if merged is not None:
            changes.destroyed += (merged,)
    return changes


def agrees(state: LearnerState, params: Parameters, rows: np.ndarray, situation: Situation, tutor_action: Hashable,
           same: np.ndarray) -> np.ndarray:
    """Which agents of ``rows`` propose the tutor's action here (``same``: over the actions table; a
    continuous agent's proposal is its model's at the situation, :mod:`alex.local_models`)."""
    store = state.agents
    if not params.continuous:
        return same[store.action[rows]]
    p = state.proposals(params, rows, situation.x, situation.present, situation.scale)
    return np.abs(p - float(tutor_action)) <= state.actions.tolerance  # type: ignore[arg-type]


def reward_agreement(state: LearnerState, params: Parameters, rows: np.ndarray, situation: Situation,
                     tutor_action: Hashable, dmin: np.ndarray, dmax: np.ndarray) -> None:
    """Valid agents that proposed the tutor's action: F = 1, and a "good" to their trackers; a continuous
    agent's action takes the tutor's in (:func:`follow_tutor`)."""
    store = state.agents
    store.judge(rows, 1.0, params.alpha)
    store.confirm(rows, situation.x, dmin, dmax)
    if params.continuous:
        follow_tutor(state, rows, tutor_action, situation)


def follow_tutor(state: LearnerState, rows: np.ndarray, tutor_action: Hashable, situation: Situation) -> None:
    """Continuous actions: ``rows`` were confirmed on ``tutor_action`` here. Each agent's action is the
    running mean of the tutor's actions it was created or confirmed on, and with local models the
    point goes into its fit (:mod:`alex.local_models`)."""
    store, table = state.agents, state.actions
    a = float(tutor_action)  # type: ignore[arg-type]
    for r in np.atleast_1d(rows).tolist():
        store.support[r] += 1
        i = int(store.action[r])
        v = float(table.values[i])
        # Between the two, as a mean is: rounding must not carry it past an end of the interval.
        table.set(i, min(max(v + (a - v) / float(store.support[r]), min(v, a)), max(v, a)))
        if store.models:
            local_models.learn(store.gram, store.moment, r, situation.x, store.origin[r], situation.present, a,
                               store.span)


def reinforce_percepts(state: LearnerState, params: Parameters, situation: Situation, decided: int,
                       tutor_action: Hashable, same: np.ndarray) -> None:
    """A decision that was not the tutor's: the percepts learn which signal should have told the wrong
    agent from the nearest agent with the tutor's action (:meth:`alex.percepts.Percepts.reinforce`)."""
    store = state.agents
    rows = store.eligible(situation.present, situation.layout.key).nonzero()[0]
    if rows.size == 0 or not situation.values:
        return
    rows = rows[agrees(state, params, rows, situation, tutor_action, same)]
    if rows.size == 0:
        return
    right = int(nearest(store, rows, situation)[0])
    spread = state.percepts.spread(situation.scale)
    state.percepts.reinforce(_gaps(store, decided, situation, spread), _gaps(store, right, situation, spread))


def _gaps(store: ContextAgentStore, r: int, situation: Situation, spread: np.ndarray) -> np.ndarray:
    """Per signal, the gap between the situation and agent ``r``'s box over ``spread`` (0 where absent)."""
    x, p = situation.x, situation.present
    with np.errstate(invalid="ignore"):
        gap = np.maximum(np.maximum(store.lo[r] - x, x - store.hi[r]), 0.0) / spread
    return np.where(p & np.isfinite(gap), gap, 0.0)


def reinforce_recall(state: LearnerState, params: Parameters, situation: Situation, tutor_action: Hashable) -> None:
    """Before the labelled situation is kept: the memory's relevance learns from what recalling the nearest
    demonstrated situation of an earlier visit would have done here (:meth:`alex.memory.Demonstrations.reinforce`)."""
    memory = state.memory
    if memory.n < 2 or not situation.values:
        return
    other = other_than_action(state, tutor_action)
    memory.reinforce(situation.x, state.percepts.spread(situation.scale), lambda rows: ~other(rows),
                     state.steps - RECENT, params.relevance_rate * RATE_FACTOR)


def remember(state: LearnerState, situation: Situation, tutor_action: Hashable, doubted: bool = False) -> None:
    """The labelled situation into the bounded memory (:mod:`alex.memory`; ``doubted``: a step taken
    for a slip of the tutor, :mod:`alex.doubt`)."""
    table = state.actions
    value = float(tutor_action) if is_number(tutor_action) else np.nan  # type: ignore[arg-type]
    index = -1 if is_number(tutor_action) else table.index(tutor_action)  # numbers are compared by value
    state.memory.add(situation.x, index, value, state.rng, state.steps, doubted)


def other_than(state: LearnerState, params: Parameters, r: int, scale: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """For rows of the memory: which were labelled with another action than agent ``r`` proposes there
    (with local models, the model's proposal at each point; ``scale``: the domains' widths)."""
    table, store, memory = state.actions, state.agents, state.memory
    mine = table.values[int(store.action[r])]
    tol = table.tolerance
    if store.models:
        coef = local_models.fit(store.gram, store.moment, np.array([r]), state.percepts.spread(scale))
        origin, space = store.origin[r], params.action_space

        def other_model(rows: np.ndarray) -> np.ndarray:
            x = memory.x[rows]
            p = local_models.predict(np.repeat(coef, rows.size, axis=0), x, origin[None], np.isfinite(x))
            return ~(np.abs(memory.value[rows] - np.clip(p, space.low, space.high)) <= tol)

        return other_model
    return other_than_action(state, mine)


def other_than_action(state: LearnerState, action: Hashable) -> Callable[[np.ndarray], np.ndarray]:
    """For rows of the memory: which were labelled with another action than ``action`` (numbers compared by
    value, within the tolerance, as the memory keeps them)."""
    memory = state.memory
    if is_number(action):
        v, tol = float(action), state.actions.tolerance  # type: ignore[arg-type]
        return lambda rows: ~(np.abs(memory.value[rows] - v) <= tol)
    same = state.actions.same_as(action)
    return lambda rows: ~same[memory.action[rows]]


def grow(state: LearnerState, params: Parameters, r: int, situation: Situation, dmin: np.ndarray,
         dmax: np.ndarray) -> bool:
    """Agent ``r`` grows to include ``x`` unless its grown ranges would take in a situation the tutor
    labelled with another action (:mod:`alex.memory`); whether it grew.

    A bound moves exactly to ``x``, not a tracker's step beyond (:func:`alex.avrt.grow` without
    overshoot): a step past the last demonstrated value claims situations nobody showed, and on the
    Mountain Car it carried "push left" over the velocity's sign."""
    store = state.agents
    rows = np.array([r])
    b = avrt.include(store.bounds(rows), situation.x, dmin, dmax, overshoot=False)
    if state.memory.contradicts(b.lo[0], b.hi[0], other_than(state, params, r, situation.scale)):
        return False
    store.set_bounds(rows, b)
    return True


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
    step's agent, or create one; no agent grows over what the tutor showed with another action.
    ``same``: which entries of the actions table are the tutor's action; ``widths``:
    :meth:`Parameters.widths` now."""
    store = state.agents
    half, delta0, dmin, dmax = widths
    validable = proposal.rows[~proposal.valid]
    pool = validable[agrees(state, params, validable, situation, tutor_action, same)] if validable.size else validable
    if pool.size:
        w = proposal.winner
        selected = proposal.source == "validable" and feedback is Feedback.GOOD
        k = w if selected else closest(store, pool, situation)
        if grow(state, params, k, situation, dmin, dmax):
            changes.grown = int(store.ids[k])
            if k == w:
                store.judge(k, 1.0, params.alpha)
            if params.continuous:
                follow_tutor(state, np.array([k]), tutor_action, situation)
            return
    if extend_previous(state, params, situation, tutor_action, dmin, dmax, changes):
        return
    changes.created = create(state, params, situation, tutor_action, half, delta0)


def extend_previous(state: LearnerState, params: Parameters, situation: Situation, tutor_action: Hashable,
                    dmin: np.ndarray, dmax: np.ndarray, changes: Changes) -> bool:
    """Incompetence along a demonstrated trajectory: the previous step's agent grows to include it.

    The paper has the previously selected Context agent create the new one. When that agent has the
    tutor's action and ranges on exactly the signals present, the tutor is continuing what it just
    showed there, and the agent's ranges grow along the trajectory (its trackers accelerating on
    repeated growth) instead of leaving a new agent at every step, as long as they take in no
    situation the tutor showed with another action (:func:`grow`). The tutor's changes of action cut
    the ranges back (NCS b), so the ranges come from what the tutor distinguishes: on the Mountain
    Car two or three agents whose velocity ranges are cut at the velocity's sign changes, against
    one new agent per step without it. ``extend_previous=False`` always creates.
    """
    store = state.agents
    if not params.extend_previous:
        return False
    r = on_trail(state, situation.present)
    if r is None:
        return False
    if not agrees(state, params, np.array([r]), situation, tutor_action, state.actions.same_as(tutor_action))[0]:
        return False
    if not grow(state, params, r, situation, dmin, dmax):
        return False
    if params.continuous:
        follow_tutor(state, np.array([r]), tutor_action, situation)
    changes.extended = changes.grown = int(store.ids[r])
    return True


def on_trail(state: LearnerState, present: np.ndarray) -> int | None:
    """The row of the agent the trajectory under way continues with these signals present: the previous
    step's agent if its ranges are on exactly these signals, else the latest agent of the trail with them
    (``state.trail``: since the tutor last went idle, the latest agent that acted for each set of signals).
    A signal missing for a step is a hole in the trajectory, not the start of another: on MountainCar-v0
    with the velocity absent at one step in five, the agent made at such a step took the trajectory over
    and the one pushing left stopped growing after two steps (136 steps to the goal after a demonstration,
    20 test starts x 2 draws, against 122 when the trail kept it; a 1-NN of the same labels, 128)."""
    store = state.agents
    for agent_id in ([state.previous_id] if state.previous_id is not None else []) + state.trail[::-1]:
        r = store.row_of.get(agent_id)
        if r is not None and np.array_equal(np.isfinite(store.lo[r]) & np.isfinite(store.hi[r]), present):
            return r
    return None


def join_trail(state: LearnerState, acting: int) -> list[int]:
    """The trail (:func:`on_trail`) with agent ``acting`` the latest, in place of any agent with ranges on
    the same signals; agents no longer living are dropped, and a few sets of signals are kept at most."""
    store = state.agents

    def ranged(agent_id: int) -> bytes | None:
        r = store.row_of.get(agent_id)
        return None if r is None else (np.isfinite(store.lo[r]) & np.isfinite(store.hi[r])).tobytes()

    mine = ranged(acting)
    kept = [k for k in state.trail if k != acting and ranged(k) not in (None, mine)]
    return kept[-(TRAIL - 1):] + [acting]


def absorb(state: LearnerState, params: Parameters, agent_id: int, situation: Situation) -> int | None:
    """After agent ``agent_id`` grew: the nearest agent with the same action and presence pattern merges
    into it if the box holding both takes in no situation the tutor showed with another action (RISE's
    generalisation of a rule by its nearest example, Domingos 1996; agents merging within the tolerance).
    Without it, two agents of one action left on either side of a trajectory stay apart and the gap
    between them is guessed by distance. Returns the id of the agent merged away, if any (it counts as
    destroyed)."""
    store = state.agents
    k = store.row_of.get(agent_id)
    if k is None or store.n < 2:
        return None
    pool = store.eligible(situation.present, situation.layout.key).copy()
    pool[k] = False
    rows = pool.nonzero()[0]
    if rows.size == 0:
        return None
    table = state.actions
    mine = table.values[int(store.action[k])]
    if params.continuous:
        near = np.abs(table.numeric[store.action[rows]] - float(mine)) <= table.tolerance  # type: ignore[arg-type]
    else:
        near = table.same_as(mine)[store.action[rows]]
    rows = rows[near]
    if rows.size == 0:
        return None
    metric, cols = situation.metric, situation.layout.columns
    with np.errstate(invalid="ignore"):
        gap = np.maximum(np.maximum(store.lo[rows] - store.hi[k], store.lo[k] - store.hi[rows]), 0.0) / metric
    gap = np.where(np.isfinite(gap), gap, 0.0)
    # Only neighbours that already share ground: ranges meeting on every present signal but at most one.
    # Boxes apart on several signals (the near-points of an 8-signal lander) would merge over empty space
    # no demonstration covers, and the memory's sample could not tell (Pendulum and LunarLander lost to it).
    touching = (gap[:, cols] > 0.0).sum(axis=1) <= 1
    rows, gap = rows[touching], gap[touching]
    if rows.size == 0:
        return None
    j = int(rows[int(np.argmin((gap * gap).sum(axis=1)))])
    lo, hi = np.minimum(store.lo[k], store.lo[j]), np.maximum(store.hi[k], store.hi[j])
    if state.memory.contradicts(lo, hi, other_than(state, params, k, situation.scale)) or (
            store.models and state.memory.contradicts(lo, hi, other_than(state, params, j, situation.scale))):
        return None
    merge(state, k, j, lo, hi, params.continuous)
    gone = int(store.ids[j])
    store.remove(np.array([j]))
    state.destroyed_count += 1
    if state.previous_id == gone:
        state.previous_id = agent_id
    state.trail = [agent_id if k == gone else k for k in state.trail]
    return gone


def merge(state: LearnerState, k: int, j: int, lo: np.ndarray, hi: np.ndarray, continuous: bool) -> None:
    """Agent ``j``'s ranges, support and action merged into agent ``k`` (``j`` is then removed)."""
    store, table = state.agents, state.actions
    rows = np.array([k])
    b = store.bounds(rows)
    store.set_bounds(rows, avrt.Bounds(lo[None], hi[None], np.maximum(b.dlo, store.dlo[j]),
                                       np.maximum(b.dhi, store.dhi[j]), b.last_lo, b.last_hi))
    nk, nj = float(store.support[k]), float(store.support[j])
    if store.models:  # j's statistics re-centred on k's origin: [1, x - o_j] = [1, x - o_k] + [0, o_k - o_j]
        with np.errstate(invalid="ignore"):
            shift = store.origin[k] - store.origin[j]
        shift = np.where(np.isfinite(shift), shift, 0.0)
        t = np.eye(shift.size + 1)
        t[1:, 0] = -shift
        store.gram[k] += t @ store.gram[j] @ t.T
        store.moment[k] += t @ store.moment[j]
        store.span[k] = (min(store.span[k, 0], store.span[j, 0]), max(store.span[k, 1], store.span[j, 1]))
    if continuous:  # each agent owns its entry: the running means are pooled
        i = int(store.action[k])
        v, w = float(table.values[i]), float(table.values[int(store.action[j])])  # type: ignore[arg-type]
        table.set(i, min(max((v * nk + w * nj) / (nk + nj), min(v, w)), max(v, w)))
    store.support[k] += store.support[j]
    store.selections[k] += store.selections[j]
    store.confidence[k] = max(store.confidence[k], store.confidence[j])


def create(state: LearnerState, params: Parameters, situation: Situation, action: Hashable, half: np.ndarray,
           delta0: np.ndarray) -> int:
    """A new Context agent around the situation with ``action``; returns its id. Its ranges are cut back
    so that they take in no situation the tutor showed with another action (:func:`clear_of_others`);
    a continuous action gets its own entry in the actions table, which then follows the tutor."""
    agent_id = state.new_id()
    table = state.actions
    index = table.add(float(action)) if params.continuous else table.index(action)  # type: ignore[arg-type]
    store = state.agents
    r = store.create(situation.x, half, delta0, index, agent_id, state.steps, float(state.rng.random()),
                     params.initial_confidence)
    if store.models:
        local_models.learn(store.gram, store.moment, r, situation.x, store.origin[r], situation.present,
                           float(action), store.span)  # type: ignore[arg-type]
    clear_of_others(state, params, r, situation)
    state.created_count += 1
    return agent_id


def clear_of_others(state: LearnerState, params: Parameters, r: int, situation: Situation) -> None:
    """Cut a new agent's ranges until they hold no kept situation labelled with another action: for each
    such point, the range of the signal on which it is farthest from the agent's origin (over the metric)
    stops half-way to it. The origin itself always stays valid."""
    store, memory = state.agents, state.memory
    if memory.n == 0 or not situation.values:
        return
    lo, hi = store.lo[r].copy(), store.hi[r].copy()
    x = memory.x[: memory.n]
    k = memory.inside(lo, hi)
    if k.size == 0:
        return
    k = k[other_than(state, params, r, situation.scale)(k)]
    if k.size == 0:
        return
    origin, present, metric = situation.x, situation.present, situation.metric
    for q in x[k]:
        if not ((q >= lo) & (q <= hi)).all():
            continue  # an earlier cut already left it out
        with np.errstate(invalid="ignore"):
            far = np.where(present, np.abs(q - origin) / metric, -1.0)
        c = int(np.argmax(far))
        if far[c] <= 0.0:
            continue  # the same situation shown with two actions: nothing tells them apart
        mid = 0.5 * (q[c] + origin[c])
        if q[c] > origin[c]:
            hi[c] = min(hi[c], mid)
        else:
            lo[c] = max(lo[c], mid)
    if not (np.array_equal(lo, store.lo[r]) and np.array_equal(hi, store.hi[r])):
        rows = np.array([r])
        b = store.bounds(rows)
        store.set_bounds(rows, avrt.Bounds(lo[None], hi[None], *b[2:]))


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
