"""The ALEX learner: an Exploitation mechanism and a self-organising set of Context agents (paper 3).

One :class:`Alex` controls one effector. Each call to :meth:`Alex.step` is one decision cycle:

1. **Perception** (:mod:`alex.perception`): the observations are checked (nothing is changed if they are
   bad) and laid out over the learner's signals; new signals get a column, domains widen.
2. **Proposal** (:mod:`alex.proposal`): the valid Context agents propose, else the validable ones; with
   the tutor idle and none of them, the learner guesses (``autonomy``).
3. **Exploitation** (Algorithm 1, :mod:`alex.exploitation`): the tutor's action if it acts, else the
   proposal; and the feedback good / no good / nothing.
4. **Cooperation** (:mod:`alex.cooperation`) when the tutor acts: the agents resolve the
   non-cooperative situations (contradiction, incompetence) and the mistaken ones destroy themselves.

:meth:`Alex.propose` runs 1 and 2 on the same path without changing anything.

When the tutor is idle and no agent is valid or validable (incompetence without a tutor), ``autonomy``
decides: ``"guess"`` (default) recalls the nearest situation the tutor demonstrated and does what it did
there (:mod:`alex.memory`, :func:`alex.proposal.follow`; distances over each signal's spread and a
relevance the memory learns from the recall's own mistakes), the nearest agent of that action acting it
out; ``"maintain"`` keeps the last action (the paper's Mountain Car); ``"ask"`` keeps the last action and
sets :attr:`Alex.tutor_needed` so the application can call the tutor (the paper's collaborative approach).
The guess is the validable concept carried one step further; on the rover a learner that maintained
its last action instead passed no seed at all. Recalling the demonstrated situation rather than letting
the nearest agents vote is what a learner whose agents are near-points needs where no agent covers the
test situations (LunarLander-v3 after 10 demonstrations, 20 test starts x 2 draws: -174 with the agents'
vote, 28 recalling, a 1-NN of the same labels 148; after 1: -347, -137 and -158).

**Stalls.** A guess that brings the learner back to the situation it was made in, again and again
(``stall_repeats`` times, default 2; 0 turns it off), sets that agent aside there for a few seconds, and
the next nearest guesses (:mod:`alex.stalls`). On rover seeds 0-19 it took the autonomous windows below
half the tutor's count from 6 in 60 to none (collector tutor, 5 supervised minutes) and, with the guess
rule of :mod:`alex.proposal`, from 8 to 2 (human-like tutor).

Without the tutor nothing is learned by default (``learn_in_autonomy=False``): growing or cutting
ranges with no one to confirm made the learnt behaviour drift (rover boxes per window fell from window
to window down to zero). With ``learn_in_autonomy=True`` the paper's literal rules apply in autonomy
too (:func:`alex.cooperation.resolve_conflict_alone`).

**Following a trajectory.** When no agent can take in the tutor's action, the agent that acted at the
previous step grows to include the situation if it has the tutor's action and the same present
signals (``extend_previous``, :func:`alex.cooperation.extend_previous`; with a signal missing for a
step, the latest agent of the trail with these signals, :func:`alex.cooperation.on_trail`); otherwise a
new agent is created. It grows along also where the learner's own guess was right (condensing, below):
the Context agents then carry the demonstrated stretches (Acrobot-v1 after one demonstration: 75% of the
test decisions by valid agents, 83 steps to the goal beside the tree's 78, against 14% and 119 when only
an agent that had itself guessed right grew). Ranges then come from what the tutor distinguishes, not
from how fast the trajectory moved: on the Mountain Car three agents cut at the velocity's sign changes.

**Widths.** A new agent's ranges have half-width ``initial_width`` (0: the point it was made at) of
each signal's observed domain; each bound's tracker starts with the step ``delta_init`` (2%) of the
domain, clamped to ``[delta_min, delta_max]`` (0.1% to 20%) of the domain at each feedback. Ranges grow
from what the tutor shows (extension, validable growth, merging), never over a situation it showed
with another action (:mod:`alex.memory`); the guess gives them the generalisation that wide agents give
a learner that only maintains its last action.

**Condensing** (``condense``): with the tutor acting, the learner first judges its own decision (the
valid or validable agents' proposal, else its guess, else the last action kept): where it was the
tutor's action nothing is created (Hart's condensed nearest neighbour), and agents stay few (the
Mountain Car: 2 after a demonstration of 126 steps). The percepts (:mod:`alex.percepts`) learn from
the decisions that were wrong which signals to weigh in a distance; continuous agents carry a model of
the tutor's actions (:mod:`alex.local_models`).

>>> learner = Alex(seed=0)
>>> learner.step({"velocity": -0.01}, tutor_action=-1)
-1
>>> learner.step({"velocity": 0.01}, tutor_action=1)
1
>>> learner.step({"velocity": -0.012}), learner.step({"velocity": 0.02})
(-1, 1)
>>> len(learner.agents)
2
"""

from __future__ import annotations

import copy
from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import numpy as np

from . import cooperation, doubt, proposal, snapshot
from .actions import check_action
from .context_agents import ContextAgent
from .cooperation import Changes
from .decision import Decision
from .exploitation import exploit
from .feedback import Feedback
from .parameters import NAMES as PARAMETER_NAMES
from .parameters import Parameters
from .perception import Situation
from .stalls import Seen
from .state import LearnerState, clamp_due, follow_domains

_NO_CHANGES = Changes()
_NO_IDS = np.zeros(0, dtype=np.int64)


class Alex:
    """One ALEX instance controlling one effector (see the module docstring).

    Keyword parameters only; each is shown under its own name (read-only) and together they are the
    learner's identity (:meth:`clone` makes a fresh learner with the same ones). ``seed`` makes every
    choice deterministic.

    ========================== ======= ===============================================================
    parameter                  default meaning
    ========================== ======= ===============================================================
    ``alpha``                  0.8     weight of a feedback in the confidence (paper 3.3.4)
    ``initial_confidence``     0.5     a new agent's confidence
    ``death_threshold``        0.1     an agent whose confidence falls below it destroys itself
    ``initial_width``          0       half-width of a new agent's ranges, fraction of each domain
    ``delta_init``             0.02    a new range tracker's step, fraction of the domain
    ``delta_min``, ``delta_max`` 0.001, 0.2 clamps of every tracker's step, fractions of the domain
    ``extend_previous``        True    the previous step's agent grows along a demonstrated trajectory
    ``condense``               True    agents only where the learner's own decision was not the tutor's
    ``autonomy``               guess   tutor idle, no agent valid or validable: guess, maintain, ask
    ``guess_neighbours``       3       without a memory: the nearest agents that vote on a guess (1: the nearest alone)
    ``learn_in_autonomy``      False   the paper's growth and exclusion with the tutor idle
    ``action_tolerance``       0       numeric actions within it are the same action
    ``stall_repeats``          2       returns after which a guess is set aside there (0: off)
    ``relevance_rate``         0.05    how fast each signal's relevance in distances is learnt (0: off)
    ``memory``                 4096    demonstrated situations kept: no range grows over another action's, and the guess recalls them
    ``doubt``                  0       against a knowing agent, a tutor's action that at most 1 of this many
                                       earlier neighbours carries is a slip, not learnt (0: off)
    ``action_resolution``      0.05    Interval: tutor actions this share of it apart confirm an agent
    ``action_model``           linear  Interval: an agent's action is a local linear model, or ``mean``
    ``action_space``           None    allowed actions: a set, or :class:`alex.Interval`
    ``seed``                   None    makes every choice deterministic
    ========================== ======= ===============================================================
    """

    def __init__(
        self,
        *,
        alpha: float = Parameters.alpha,
        initial_confidence: float = Parameters.initial_confidence,
        death_threshold: float = Parameters.death_threshold,
        initial_width: float = Parameters.initial_width,
        delta_init: float = Parameters.delta_init,
        delta_min: float = Parameters.delta_min,
        delta_max: float = Parameters.delta_max,
        extend_previous: bool = Parameters.extend_previous,
        condense: bool = Parameters.condense,
        autonomy: str = Parameters.autonomy,
        guess_neighbours: int = Parameters.guess_neighbours,
        learn_in_autonomy: bool = Parameters.learn_in_autonomy,
        action_tolerance: float = Parameters.action_tolerance,
        stall_repeats: int = Parameters.stall_repeats,
        relevance_rate: float = Parameters.relevance_rate,
        memory: int = Parameters.memory,
        doubt: int = Parameters.doubt,
        action_resolution: float = Parameters.action_resolution,
        action_model: str = Parameters.action_model,
        action_space: Any = Parameters.action_space,
        seed: int | None = Parameters.seed,
    ) -> None:
        self._params = Parameters(
            alpha=alpha, initial_confidence=initial_confidence, death_threshold=death_threshold,
            initial_width=initial_width, delta_init=delta_init, delta_min=delta_min, delta_max=delta_max,
            extend_previous=extend_previous, condense=condense, autonomy=autonomy, guess_neighbours=guess_neighbours,
            learn_in_autonomy=learn_in_autonomy,
            action_tolerance=action_tolerance, stall_repeats=stall_repeats, relevance_rate=relevance_rate,
            memory=memory, doubt=doubt, action_resolution=action_resolution, action_model=action_model,
            action_space=action_space, seed=seed,
        )
        self._state = LearnerState(self._params)
        #: With ``autonomy="ask"``: True when the last step met a situation no agent knows, tutor idle.
        self.tutor_needed = False
        #: The last decision cycle (:class:`alex.decision.Decision`), ``None`` before the first.
        self.last_decision: Decision | None = None

    # -- identity -------------------------------------------------------------------------------------

    @property
    def params(self) -> dict[str, Any]:
        """The constructor arguments (the learner's identity)."""
        return {k: getattr(self._params, k) for k in PARAMETER_NAMES}

    def clone(self) -> Alex:
        """A fresh learner with the same parameters and nothing learned."""
        return Alex(**self.params)

    def clone_state(self) -> Alex:
        """An independent copy of this learner, with everything it learned (unlike :meth:`clone`)."""
        return copy.deepcopy(self)

    def __repr__(self) -> str:
        default = Parameters()
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items() if v != getattr(default, k))
        return f"Alex({args})"

    # -- what it has learned --------------------------------------------------------------------------

    @property
    def agents(self) -> Sequence[ContextAgent]:
        """The living Context agents, oldest first."""
        st = self._state
        names, actions, store = st.signals.names, st.actions.values, st.agents
        return tuple(store.view(r, names, actions) for r in range(store.n))

    @property
    def agent_count(self) -> int:
        """How many Context agents live: ``len(agents)`` without building one object per agent."""
        return self._state.agents.n

    @property
    def signals(self) -> tuple[str, ...]:
        """The names of all signals seen so far."""
        return tuple(self._state.signals.names)

    def domain(self, signal: str) -> tuple[float, float]:
        """The observed ``(min, max)`` of a signal (``KeyError`` if never seen)."""
        return self._state.signals.domain(signal)

    steps = property(lambda self: self._state.steps, doc="Decision cycles run so far.")
    last_action = property(lambda self: self._state.last_action,
                           doc="The action applied at the last step (``None`` before anything was demonstrated).")
    previous_id = property(lambda self: self._state.previous_id,
                           doc="The agent that acted at the last step if the tutor acted then, else ``None``.")
    created_count = property(lambda self: self._state.created_count, doc="Agents created over the learner's life.")
    destroyed_count = property(lambda self: self._state.destroyed_count,
                               doc="Agents destroyed (or merged into a neighbour) over the learner's life.")

    # -- the decision cycle ---------------------------------------------------------------------------

    def step(self, observations: Mapping[str, float], tutor_action: Hashable | None = None, *,
             follow: bool = False) -> Hashable | None:
        """One decision cycle; returns the action to apply (``None`` only before any demonstration).

        ``follow`` (the tutor idle): the world said that what the learners of its effectors would do
        together is no command the tutor gave (the joint command of the rover's two wheels): the learner
        does what the tutor did in the nearest demonstrated situation (a guess, :func:`alex.proposal.follow`),
        as every learner told so does, whatever agent is valid here. The learners stay independent: each
        is told only that the joint command was not right, as the Exploitation mechanism tells each of
        its own."""
        st, p = self._state, self._params
        sit = st.perception.perceive(observations)
        if tutor_action is not None:
            tutor_action = check_action(tutor_action, p.action_space, p.action_tolerance)
        # Inputs are valid: from here on the learner changes.
        sit, added = st.perception.take_in(sit, observations)
        if added:
            st.agents.add_signals(added)
            st.percepts.add_signals(added)
            st.memory.add_signals(added)
        if sit.widens:
            follow_domains(st, p, sit.scale)
        if tutor_action is not None:
            st.percepts.observe(sit.x, sit.present)
            cooperation.reinforce_recall(st, p, sit, tutor_action)
        sit.measure(st.percepts.metric(sit.scale))
        store, stalls = st.agents, st.stalls
        if tutor_action is None:
            now = _seen(st.steps, sit)
            aside = stalls.set_aside(st.steps, now, sit.scale)
        else:
            stalls.clear()
            aside = []
        prop = proposal.NOBODY if follow and tutor_action is None else proposal.propose(store, sit)
        w = prop.winner
        candidates = (store.ids[prop.rows], prop.valid) if prop.rows.size else (_NO_IDS, prop.valid)
        selected = int(store.ids[w]) if w >= 0 else None
        offered = None if w < 0 else self._offer(prop, sit)
        applied, feedback = exploit(tutor_action, offered, st.actions.same)
        self.tutor_needed = False
        changes, source, acted = _NO_CHANGES, "tutor", -1  # acted: the action index of an agent acting alone
        key: int | None = None
        if tutor_action is not None:
            decided, own = (w, offered) if w >= 0 else self._own_guess(sit)
            right = own is not None and st.actions.same(own, tutor_action)
            if not right and w >= 0 and p.doubt and doubt.doubted(st, p, sit, tutor_action):
                # A probable mistake of the tutor: kept in the memory (where, repeated on later visits,
                # it stops being doubted), but nothing else learns from it.
                cooperation.remember(st, sit, tutor_action, doubted=True)
                source = "doubted"
            else:
                changes = cooperation.learn_from_tutor(st, p, sit, prop, tutor_action, feedback, decided, right)
        elif w >= 0:
            acted = int(store.action[w])
            store.selections[w] += 1
            source = prop.source
            if p.learn_in_autonomy:
                changes = cooperation.resolve_conflict_alone(st, p, sit, prop)
        else:
            r, key, guessed = self._guess(sit, aside, follow)
            if key is not None:
                if r >= 0:
                    store.selections[r] += 1
                    selected = int(store.ids[r])
                # What the stall memory compares a guess by: its action (that of the agent acting it out);
                # with ``follow``, the demonstrated situation followed, which is the joint command the tutor
                # gave there, the same for every learner that follows it (never the learner's own part of
                # it, which would tell the learners' stall memories apart).
                acted = key if (follow or r < 0) and key < 0 else int(store.action[r])
                applied, source = guessed, "guess"
            else:
                if p.autonomy == "ask" and st.last_action is not None:
                    self.tutor_needed = True
                applied, source = st.last_action, "maintain" if st.last_action is not None else "none"
        if tutor_action is None:
            if changes.destroyed:
                stalls.forget(changes.destroyed)
            # A guess is known to the stall memory by what it followed: a demonstrated situation, or an agent.
            stalls.record(st.steps, now, key if source == "guess" else selected, acted, source == "guess", sit.scale,
                          self._same_index)
        self.last_decision = Decision(
            st.steps, applied, tutor_action, feedback, source, selected, created=changes.created,
            extended=changes.extended, destroyed=changes.destroyed, set_aside=aside, candidates=candidates,
        )
        # Only a step the tutor showed can be continued by extension (see cooperation.extend_previous).
        if tutor_action is None:
            st.previous_id = None
            st.trail = []
        else:
            acting = self._acting_id(changes, selected, applied)
            # Nothing acted and the tutor kept the last action (a signal missing for a step): the agent
            # that was acting goes on, and can go on growing at the next step.
            kept = acting is None and changes.created is None and st.last_action is not None and \
                st.actions.same(st.last_action, applied)
            st.previous_id = None if source == "doubted" else st.previous_id if kept else acting
            if source == "doubted":
                st.trail = []
            elif acting is not None:
                st.trail = cooperation.join_trail(st, acting)
        st.last_action = applied
        st.steps += 1
        return applied

    def propose(self, observations: Mapping[str, float], *, guess: bool = True, follow: bool = False) -> Hashable | None:
        """What the Context agents would do now with the tutor idle, or ``None``. Changes nothing.

        ``guess=False`` leaves out incompetence (the ``autonomy`` choice): only a valid or validable
        agent's action, else ``None`` (what a policy map draws). ``follow``: what :meth:`step` with
        ``follow`` would do.
        """
        st, p = self._state, self._params
        sit = st.perception.perceive(observations)
        sit.measure(st.percepts.metric(sit.scale))
        validable = None
        if st.agents.n and (sit.new or (sit.widens and clamp_due(st, sit.scale))):
            # The step would first clamp the trackers' steps to the widened domains (state.follow_domains).
            validable = st.agents.validable_with(*p.clamps(sit.scale))
        prop = proposal.NOBODY if follow else proposal.propose(st.agents, sit, validable)
        r = prop.winner
        if r < 0:
            if not guess:
                return None
            # A signal never seen before makes the situation new to the stall memory too.
            aside = [] if sit.new else st.stalls.set_aside(st.steps, _seen(st.steps, sit), sit.scale)
            _, key, guessed = self._guess(sit, aside, follow)
            return st.last_action if key is None else guessed
        return self._offer(prop, sit)

    def learn_one(self, x: Mapping[str, float], y: Hashable | None) -> None:
        """river-style alias: ``step(x, y)`` without a result."""
        self.step(x, y)

    def predict_one(self, x: Mapping[str, float]) -> Hashable | None:
        """river-style alias of :meth:`propose`."""
        return self.propose(x)

    # -- internals ------------------------------------------------------------------------------------

    def _offer(self, prop: proposal.Proposal, sit: Situation) -> Hashable:
        """The action the proposal offers: its winner's; with continuous actions, every valid agent's
        proposal here blended by confidence (:func:`alex.proposal.blend`)."""
        st, p = self._state, self._params
        if p.continuous:
            rows = prop.rows[prop.valid] if prop.source == "valid" else np.array([prop.winner])
            actions = st.proposals(p, rows, sit.x, sit.present, sit.scale)
            return float(actions[0]) if rows.size == 1 else proposal.blend(st.agents.confidence[rows], actions)
        return st.actions.values[st.agents.action[prop.winner]]

    def _action_of(self, r: int, sit: Situation) -> Hashable:
        """Agent ``r``'s action here (a continuous agent's proposal, :mod:`alex.local_models`)."""
        st, p = self._state, self._params
        if p.continuous:
            return float(st.proposals(p, np.array([r]), sit.x, sit.present, sit.scale)[0])
        return st.actions.values[st.agents.action[r]]

    def _own_guess(self, sit: Situation) -> tuple[int, Hashable | None]:
        """With the tutor acting and no agent valid or validable: the row the learner would have guessed
        with (-1: none) and the action it would have applied on its own (the guess's, else the last
        action kept), to judge whether it needed the tutor (condensing)."""
        st = self._state
        r, key, guessed = self._guess(sit, [])
        if key is not None:
            return r, guessed
        return -1, st.last_action

    def _guess(self, sit: Situation, aside: list[int], follow: bool = False) -> tuple[int, int | None, Hashable]:
        """With the tutor idle and no agent valid or validable: the row of the agent that acts on a guess
        (-1: none), the key the stall memory knows the guess by (``None``: no guess) and the action guessed.

        The guess recalls the nearest demonstrated situation of the memory and does what the tutor did
        there (:func:`alex.proposal.follow`; distances by the memory's learnt metric, the tutor's doubted
        slips left out), acted out by the nearest agent of that action; the key is then ``-(row + 1)`` of
        the memory. With ``follow`` (the world said the joint command would be none the tutor gave,
        :meth:`step`) distances are the domains' widths alone, so that the learners of one machine's
        effectors recall the same situation. Only with an empty memory (``memory=0``) do the nearest agents
        vote instead (:func:`alex.proposal.guess`), the key being the guessing agent's id."""
        if self._params.autonomy != "guess" or (not follow and self._keeps(sit)):
            return -1, None, None
        st = self._state
        p = self._params
        metric = None if follow else st.memory.metric(st.percepts.spread(sit.scale))
        recalled = proposal.follow(st.agents, st.memory, st.actions, sit, aside, p.initial_confidence, metric,
                                   doubted=follow)
        if recalled is not None:
            r, key, value = recalled
            if not p.continuous and isinstance(value, float):
                # The memory keeps numbers as values; a discrete action is given back as the tutor gave it.
                value = st.actions.values[int(np.nanargmin(np.abs(st.actions.numeric - value)))]
            return r, key, value
        # Continuous agents each own their action: a vote among them is the nearest agent's.
        r = proposal.guess(st.agents, sit, [k for k in aside if k >= 0], st.stalls, p.initial_confidence,
                           1 if p.continuous else p.guess_neighbours)
        if r < 0:
            return -1, None, None
        return r, int(st.agents.ids[r]), self._action_of(r, sit)

    def _keeps(self, sit: Situation) -> bool:
        """Whether a guess gives way to the last action because a signal is missing: some agent with a
        range on a signal absent now, valid on every signal present, proposes the last action. The
        agents that could tell cannot be asked; what the learner was doing is what they agree with.
        (On the Mountain Car with the velocity missing at one step in five, guessing by the position
        alone pushed against the velocity.)"""
        st = self._state
        store, last = st.agents, st.last_action
        if last is None or store.n == 0 or sit.present.all():
            return False
        n, x, absent = store.n, sit.x, ~sit.present
        lo, hi = store.lo[:n], store.hi[:n]
        knows = (np.isfinite(lo[:, absent])).any(axis=1)
        if not knows.any():
            return False
        cols = sit.layout.columns
        rows = knows.nonzero()[0]
        ok = ((lo[rows][:, cols] <= x[cols]) & (x[cols] <= hi[rows][:, cols])).all(axis=1)
        rows = rows[ok]
        if rows.size == 0:
            return False
        table = st.actions
        return bool(any(table.same(table.values[i], last) for i in np.unique(store.action[rows]).tolist()))

    def _acting_id(self, changes: Changes, selected: int | None, applied: Hashable | None) -> int | None:
        """The agent whose action was applied this step (created, extended or selected), if any."""
        if changes.created is not None:
            return changes.created
        if changes.extended is not None:
            return changes.extended
        if selected is None or applied is None:
            return None
        st = self._state
        r = st.agents.row_of.get(selected)
        if r is None or not st.actions.same(st.actions.values[st.agents.action[r]], applied):
            return None
        return selected

    def _same_index(self, i: int, j: int) -> bool:
        """Whether two indices of the actions table are the same action (negative: none, or the key of a
        demonstrated situation followed, :meth:`_guess`: the same only as itself)."""
        if i < 0 or j < 0:
            return i == j
        values = self._state.actions.values
        return self._state.actions.same(values[i], values[j])

    # -- snapshots ------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable snapshot (when the actions are JSON scalars); see :meth:`from_dict`."""
        return snapshot.to_dict(self._params, self._state)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Alex:
        """Rebuild a learner from :meth:`to_dict`: it proposes and learns exactly as the original.

        ``ValueError`` naming what does not fit if ``d`` is not a whole, coherent snapshot.
        """
        params, state = snapshot.from_dict(d)
        learner = cls.__new__(cls)
        learner._params, learner._state = params, state
        learner.tutor_needed = False
        learner.last_decision = None
        return learner


def _seen(step: int, sit: Situation) -> Seen:
    """The situation as the stall memory keeps it."""
    return Seen(step, sit.x, key=sit.layout.key, cols=sit.layout.colist, values=sit.values)


def _parameter(name: str) -> property:
    return property(lambda self: getattr(self._params, name), doc=f"The ``{name}`` parameter (read-only).")


for _name in PARAMETER_NAMES:
    setattr(Alex, _name, _parameter(_name))
del _name

__all__ = ["Alex", "Decision", "Feedback"]
