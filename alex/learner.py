"""The ALEX learner: an Exploitation mechanism and a self-organising set of Context agents (paper 3).

One :class:`Alex` controls one effector. Each call to :meth:`Alex.step` is one decision cycle:

1. **Perception.** The observations are checked (nothing is changed if they are bad), new signals get
   a column, each signal's observed domain widens (:mod:`alex.signals`).
2. **Proposal.** The Context agents valid for the observations propose their actions; if none is valid,
   the *validable* ones do (paper 3.3.6). Several proposers are the non-cooperative situation (a): the
   most confident wins (ties: the agent with the larger seeded tie-break key, drawn at its creation).
3. **Exploitation** (Algorithm 1, :mod:`alex.exploitation`): the tutor's action if it acts, else the
   proposal; and the feedback good / no good / nothing.
4. **Self-organisation** (:mod:`alex.cooperation`) when the tutor acts: every valid agent is judged by
   the tutor's action; the others' cooperative behaviour resolves incompetence.

When the tutor is idle and no agent is valid or validable (incompetence without a tutor), ``autonomy``
decides: ``"nearest"`` (default) lets the agent nearest to the current situation act, a distance taken
per signal relative to its observed domain; ``"maintain"`` keeps the last action (the paper's Mountain
Car); ``"ask"`` keeps the last action and sets :attr:`Alex.tutor_needed` so the application can call
the tutor (the paper's collaborative approach). The nearest agent is the validable concept carried
one step further; experiments found it necessary on the rover (NOTES.md, "When no agent is valid").
A guess is not taken from an agent the tutor contradicted more than it confirmed (confidence below its
start) while another agent can guess: on the rover most of those were born on the human-like tutor's
slips, and keeping them from guessing raised ALEX's mean ratio to that tutor from 0.88 to 0.93 (seeds
0-19).

**Stalls.** A nearest-agent guess that brings the learner back to the situation it was made in, again
and again (``stall_repeats`` times, default 2; 0 turns it off), sets that agent aside there for a few
seconds, and the next nearest acts (:mod:`alex.stalls`; NOTES.md, pitfall 6). On rover seeds 0-19 it
took the autonomous windows below half the tutor's count from 6 in 60 to none (collector tutor, 5
supervised minutes) and, with the rule above, from 8 to 2 (human-like tutor).

Without the tutor nothing is learned by default (``learn_in_autonomy=False``): growing or cutting
ranges with no one to confirm made the learnt behaviour drift (NOTES.md, pitfall 5). With
``learn_in_autonomy=True`` the paper's literal rules apply in autonomy too: a selected validable agent
grows to include the situation, and outvoted valid agents with another action exclude it.

**Following a trajectory.** When no agent can take in the tutor's action, the agent that acted at the
previous step grows to include the situation if it has the tutor's action and the same present
signals (``extend_previous``, :meth:`alex.cooperation.Cooperation._extend_previous`); otherwise a new
agent is created. Ranges then come from what the tutor distinguishes, not from how fast the
trajectory moved: on the Mountain Car three agents cut at the velocity's sign changes.

**Widths.** A new agent's ranges have half-width ``initial_width`` (2%) of each signal's observed
domain; each bound's tracker starts with the step ``delta_init`` (2%) of the domain, clamped to
``[delta_min, delta_max]`` (0.1% to 20%) of the domain at each feedback. Small agents are what made
the rover work and the nearest-agent rule gives them the generalisation that wide agents give a learner
that only maintains its last action (NOTES.md, pitfall 1 and "Width of a new agent").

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
import inspect
import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import confidence as conf_rule
from .actions import ActionTable, check_action, make_action_space, space_from_json, space_to_json
from .context_agents import ContextAgent, ContextAgentStore
from .cooperation import Cooperation
from .exploitation import exploit
from .feedback import Feedback
from .signals import Signals
from .stalls import StallMemory

AUTONOMY_MODES = ("nearest", "maintain", "ask")
SNAPSHOT_VERSION = 1


@dataclass(frozen=True)
class Decision:
    """What happened in the last decision cycle, for inspection (ids are Context agent ids)."""

    step: int
    action: Hashable | None
    tutor_action: Hashable | None
    feedback: Feedback
    #: Where the applied action came from: ``tutor``, ``valid``, ``validable``, ``nearest``,
    #: ``maintain`` (last action kept) or ``none``.
    source: str
    selected: int | None = None
    valid: tuple[int, ...] = ()
    validable: tuple[int, ...] = ()
    created: int | None = None
    #: The previous step's agent, extended to include the situation instead of creating one.
    extended: int | None = None
    destroyed: tuple[int, ...] = field(default_factory=tuple)
    #: Agents that could not guess in this decision: their guesses near here kept leading back
    #: (:mod:`alex.stalls`); they still act where valid or validable.
    set_aside: tuple[int, ...] = ()


class Alex:
    """One ALEX instance controlling one effector (see the module docstring).

    Keyword parameters only; each is stored under its own name and together they are the learner's
    identity (:meth:`clone` makes a fresh learner with the same ones). ``seed`` makes every choice
    deterministic.
    """

    def __init__(
        self,
        *,
        alpha: float = conf_rule.ALPHA,
        initial_confidence: float = conf_rule.INITIAL,
        death_threshold: float = conf_rule.DEATH_THRESHOLD,
        initial_width: float = 0.02,
        delta_init: float = 0.02,
        delta_min: float = 0.001,
        delta_max: float = 0.2,
        extend_previous: bool = True,
        autonomy: str = "nearest",
        learn_in_autonomy: bool = False,
        action_tolerance: float = 0.0,
        stall_repeats: int = 2,
        action_space: Any = None,
        seed: int | None = None,
    ) -> None:
        for name, v, lo, hi in (
            ("alpha", alpha, 0.0, 1.0),
            ("initial_confidence", initial_confidence, 0.0, 1.0),
            ("death_threshold", death_threshold, 0.0, 1.0),
            ("initial_width", initial_width, 0.0, np.inf),
            ("delta_init", delta_init, 0.0, np.inf),
            ("delta_min", delta_min, 0.0, np.inf),
            ("delta_max", delta_max, 0.0, np.inf),
            ("action_tolerance", action_tolerance, 0.0, np.inf),
        ):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi or math.isnan(v):
                raise ValueError(f"{name} must be a number in [{lo}, {hi}], not {v!r}")
        if delta_min > delta_max:
            raise ValueError(f"delta_min {delta_min} must not exceed delta_max {delta_max}")
        if isinstance(stall_repeats, bool) or not isinstance(stall_repeats, int) or stall_repeats < 0:
            raise ValueError(f"stall_repeats must be a non-negative int (0: off), not {stall_repeats!r}")
        if autonomy not in AUTONOMY_MODES:
            raise ValueError(f"autonomy must be one of {AUTONOMY_MODES}, not {autonomy!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"seed must be a non-negative int or None, not {seed!r}")
        self.alpha = float(alpha)
        self.initial_confidence = float(initial_confidence)
        self.death_threshold = float(death_threshold)
        self.initial_width = float(initial_width)
        self.delta_init = float(delta_init)
        self.delta_min = float(delta_min)
        self.delta_max = float(delta_max)
        self.extend_previous = bool(extend_previous)
        self.autonomy = autonomy
        self.learn_in_autonomy = bool(learn_in_autonomy)
        self.action_tolerance = float(action_tolerance)
        self.stall_repeats = stall_repeats
        self.action_space = make_action_space(action_space)
        self.seed = seed

        self._rng = np.random.default_rng(seed)
        self._signals = Signals()
        self._store = ContextAgentStore()
        self._actions = ActionTable(self.action_tolerance)
        self._next_id = 0
        self._stalls = StallMemory(stall_repeats)
        #: Decision cycles run so far.
        self.steps = 0
        #: The action applied at the last step (``None`` before anything was demonstrated).
        self.last_action: Hashable | None = None
        #: With ``autonomy="ask"``: True when the last step met a situation no agent knows, tutor idle.
        self.tutor_needed = False
        #: Context agents created and destroyed over the learner's life.
        self.created_count = 0
        self.destroyed_count = 0
        self.last_decision: Decision | None = None
        self._clamped_scale = np.empty(0)
        #: Id of the agent whose action was applied at the last step (created, extended or selected).
        self.previous_id: int | None = None

    # -- identity -------------------------------------------------------------------------------------

    _PARAMS = ("alpha", "initial_confidence", "death_threshold", "initial_width", "delta_init", "delta_min",
               "delta_max", "extend_previous", "autonomy", "learn_in_autonomy", "action_tolerance", "stall_repeats",
               "action_space", "seed")

    @property
    def params(self) -> dict[str, Any]:
        """The constructor arguments (the learner's identity)."""
        return {k: getattr(self, k) for k in self._PARAMS}

    def clone(self) -> Alex:
        """A fresh learner with the same parameters and nothing learned."""
        return Alex(**self.params)

    def clone_state(self) -> Alex:
        """An independent copy of this learner, with everything it learned (unlike :meth:`clone`)."""
        return copy.deepcopy(self)

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.params.items() if v != _DEFAULTS.get(k)}
        args = ", ".join(f"{k}={v!r}" for k, v in changed.items())
        return f"Alex({args})"

    # -- public API -----------------------------------------------------------------------------------

    @property
    def agents(self) -> Sequence[ContextAgent]:
        """The living Context agents, oldest first."""
        names, actions = self._signals.names, self._actions.values
        return tuple(self._store.view(r, names, actions) for r in range(self._store.n))

    @property
    def signals(self) -> tuple[str, ...]:
        """The names of all signals seen so far."""
        return tuple(self._signals.names)

    def domain(self, signal: str) -> tuple[float, float]:
        """The observed ``(min, max)`` of a signal (``KeyError`` if never seen)."""
        return self._signals.domain(signal)

    def step(self, observations: Mapping[str, float], tutor_action: Hashable | None = None) -> Hashable | None:
        """One decision cycle; returns the action to apply (``None`` only before any demonstration)."""
        names, values = self._signals.read(observations)
        if tutor_action is not None:
            tutor_action = check_action(tutor_action, self.action_space, self.action_tolerance)
        # Inputs are valid: from here on the learner changes.
        sig = self._signals
        cols = sig.columns(names)
        if cols is None:
            self._store.add_signals(len(sig.add(names)))
            cols = sig.columns(names)
        if sig.observe(cols, values):
            self._follow_domains()
        x = np.full(len(sig), -np.inf)
        x[cols] = values
        y = np.concatenate((-x, x))
        stalls = self._stalls
        if tutor_action is None:
            scale = sig.scale()  # only an idle step is watched for stalls
            aside = stalls.set_aside(self.steps, x, scale)
        else:
            stalls.clear()
            aside = np.zeros(0, dtype=np.int64)
        rows, valid, winner = self._propose_rows(y, cols, values)
        store = self._store
        proposal = None if winner < 0 else self._actions.values[store.action[winner]]
        applied, feedback = exploit(tutor_action, proposal, self._actions.same)
        self.tutor_needed = False
        coop = Cooperation(self, x, rows, valid, winner)
        acted = -1  # the action index of the agent that acted with the tutor idle
        if tutor_action is not None:
            coop.learn(tutor_action, feedback)
            source = "tutor"
        elif winner >= 0:
            acted = int(store.action[winner])
            store.selections[winner] += 1
            source = "valid" if valid.any() else "validable"
            if self.learn_in_autonomy:
                coop.adapt_without_tutor()
        else:
            applied, source, r = self._incompetent(x, cols, aside)
            if r >= 0:
                acted = int(store.action[r])
                coop.selected_id = int(store.ids[r])
        if tutor_action is None:
            stalls.forget(coop.destroyed_ids)
            stalls.record(self.steps, x, coop.selected_id, acted, source == "nearest", scale, self._same_index)
        decision = Decision(
            step=self.steps, action=applied, tutor_action=tutor_action, feedback=feedback, source=source,
            selected=coop.selected_id, extended=coop.extended_id,
            valid=coop.valid_ids, validable=coop.validable_ids, created=coop.created_id,
            destroyed=coop.destroyed_ids, set_aside=tuple(aside.tolist()),
        )
        self.last_decision = decision
        # Only a step the tutor showed can be continued by extension (see Cooperation._extend_previous).
        self.previous_id = coop.acting_id(applied) if tutor_action is not None else None
        self.last_action = applied
        self.steps += 1
        return applied

    def propose(self, observations: Mapping[str, float], *, fallback: bool = True) -> Hashable | None:
        """What the Context agents would do now with the tutor idle, or ``None``. Changes nothing.

        ``fallback=False`` leaves out incompetence (the ``autonomy`` choice): only a valid or validable
        agent's action, else ``None`` (what a policy map draws).
        """
        names, values = self._signals.read(observations)
        sig = self._signals
        known = [i for i, n in enumerate(names) if n in sig.column]
        cols = np.array([sig.column[names[i]] for i in known], dtype=np.intp)
        vals = values[known]
        x = np.full(len(sig), -np.inf)
        x[cols] = vals
        _, _, winner = self._propose_rows(np.concatenate((-x, x)), cols, vals)
        if winner < 0 and not fallback:
            return None
        if winner < 0:
            scale = sig.scale()
            scale[cols] = sig.scale(cols, vals)  # as step() sees it once the values are observed
            # A signal never seen before makes the situation new to the memory too.
            new = len(known) < len(names)
            aside = np.zeros(0, dtype=np.int64) if new else self._stalls.set_aside(self.steps, x, scale)
            winner = self._fallback_row(x, cols, vals, aside)
        return self.last_action if winner < 0 else self._actions.values[self._store.action[winner]]

    def learn_one(self, x: Mapping[str, float], y: Hashable | None) -> None:
        """river-style alias: ``step(x, y)`` without a result."""
        self.step(x, y)

    def predict_one(self, x: Mapping[str, float]) -> Hashable | None:
        """river-style alias of :meth:`propose`."""
        return self.propose(x)

    # -- internals ------------------------------------------------------------------------------------

    def _propose_rows(self, y: np.ndarray, cols: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Validable rows, which are valid, and the winning proposer's row (-1 if none)."""
        rows, valid = self._store.candidates(y)
        if rows.size == 0:
            return rows, valid, -1
        if valid.any():
            return rows, valid, self.best(rows[valid])
        return rows, valid, self.closest(rows, y[len(y) // 2:], cols, values)

    def closest(self, rows: np.ndarray, x: np.ndarray, cols: np.ndarray, values: np.ndarray) -> int:
        """The row of ``rows`` nearest to ``x`` (ties: the most confident), domains as if ``values`` seen.

        Validable agents are only *nearly* valid; the one that needs the smallest extension is the most
        adequate, so among them nearness ranks before confidence (a far validable agent with a wide
        margin would otherwise outvote a near one, which on the Mountain Car pushed against the velocity).
        """
        if rows.size == 1 or cols.size == 0:
            return self.best(rows)
        scale = self._signals.scale()
        scale[cols] = self._signals.scale(cols, values)
        d = self._store.nearest(rows, x, cols, scale)
        return self.best(rows[d == d.min()])

    def best(self, pool: np.ndarray) -> int:
        """The most confident row of ``pool`` (ties: the larger seeded tie-break key)."""
        c = self._store.confidence[pool]
        top = pool[c == c.max()] if pool.size > 1 else pool
        if top.size > 1:
            top = top[[int(self._store.tiebreak[top].argmax())]]
        return int(top[0])

    def _nearest_row(self, x: np.ndarray, cols: np.ndarray, values: np.ndarray, aside: np.ndarray) -> int:
        """The eligible agent nearest to ``x`` (-1 if no agent has the present signals' pattern)."""
        rows = self._store.eligible(np.isfinite(x))
        if aside.size and rows.size:
            free = rows[~np.isin(self._store.ids[rows], aside)]
            if free.size == 0:  # every guess here led back: the one set aside longest ago guesses again
                return int(rows[self._stalls.oldest(self._store.ids[rows])])
            rows = free
        # A guess carries an agent beyond where the tutor showed it: not one the tutor contradicted more
        # than it confirmed, when another can guess (on the rover most such agents were born on the
        # human-like tutor's slips).
        trusted = rows[self._store.confidence[rows] >= self.initial_confidence]
        if trusted.size:
            rows = trusted
        if rows.size == 0:
            return -1
        return self.closest(rows, x, cols, values)

    def _fallback_row(self, x: np.ndarray, cols: np.ndarray, values: np.ndarray, aside: np.ndarray) -> int:
        """No agent valid or validable, tutor idle: the row that acts under ``autonomy`` (-1: none)."""
        return self._nearest_row(x, cols, values, aside) if self.autonomy == "nearest" else -1

    def _incompetent(self, x: np.ndarray, cols: np.ndarray, aside: np.ndarray) -> tuple[Hashable | None, str, int]:
        """Incompetence with the tutor idle: the nearest agent, the last action, or ask the tutor."""
        r = self._fallback_row(x, cols, x[cols], aside)
        if r >= 0:
            self._store.selections[r] += 1
            return self._actions.values[self._store.action[r]], "nearest", r
        if self.autonomy == "ask" and self.last_action is not None:
            self.tutor_needed = True
        return self.last_action, "maintain" if self.last_action is not None else "none", -1

    #: Relative growth of a domain after which every tracker step is clamped again (see
    #: :meth:`ContextAgentStore.clamp_deltas`); small enough to follow, large enough to be rare.
    DOMAIN_GROWTH = 0.05

    def _follow_domains(self) -> None:
        scale = self._signals.scale()
        ref = self._clamped_scale
        if ref.size != scale.size or (scale > ref * (1.0 + self.DOMAIN_GROWTH)).any():
            self._store.clamp_deltas(self.delta_min * scale, self.delta_max * scale)
            self._clamped_scale = scale

    def _same_index(self, i: int, j: int) -> bool:
        """Whether two indices of the actions table are the same action (-1: none)."""
        if i < 0 or j < 0:
            return i == j
        values = self._actions.values
        return self._actions.same(values[i], values[j])

    def new_id(self) -> int:
        """A fresh agent id (unique for the learner's life)."""
        i = self._next_id
        self._next_id += 1
        return i

    # -- snapshots ------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable snapshot (when the actions are JSON scalars); see :meth:`from_dict`."""
        params = self.params
        params["action_space"] = space_to_json(self.action_space)
        names = self._signals.names
        return {
            "version": SNAPSHOT_VERSION,
            "params": params,
            "signals": self._signals.to_dict(),
            "actions": list(self._actions.values),
            "agents": [self._store.row_to_dict(r, names) for r in range(self._store.n)],
            "next_id": self._next_id,
            "steps": self.steps,
            "last_action": self.last_action,
            "created_count": self.created_count,
            "destroyed_count": self.destroyed_count,
            "rng": copy.deepcopy(self._rng.bit_generator.state),
            "clamped_scale": [float(v) if math.isfinite(v) else None for v in self._clamped_scale],
            "previous_id": self.previous_id,
            "stalls": self._stalls.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Alex:
        """Rebuild a learner from :meth:`to_dict`: it proposes and learns exactly as the original."""
        try:
            if d.get("version") != SNAPSHOT_VERSION:
                raise ValueError(f"unsupported snapshot version {d.get('version')!r}")
            params = dict(d["params"])
            params["action_space"] = space_from_json(params["action_space"])
            learner = cls(**params)
            learner._signals = Signals.from_dict(d["signals"])
            for a in d["actions"]:
                learner._actions.index(a)
            learner._store = ContextAgentStore.from_rows(d["agents"], learner._signals.names)
            learner._next_id = int(d["next_id"])
            learner.steps = int(d["steps"])
            learner.last_action = d["last_action"]
            learner.created_count = int(d["created_count"])
            learner.destroyed_count = int(d["destroyed_count"])
            learner._rng.bit_generator.state = copy.deepcopy(d["rng"])
            learner._clamped_scale = np.array([np.nan if v is None else v for v in d["clamped_scale"]], dtype=float)
            prev = d["previous_id"]
            learner.previous_id = None if prev is None else int(prev)
            if "stalls" in d:  # snapshots written before stalls were watched have none
                learner._stalls = StallMemory.from_dict(d["stalls"], learner.stall_repeats)
                learner._stalls.check(len(learner._signals.names), learner.steps, learner._next_id,
                                      len(learner._actions.values))
            learner._check_snapshot()
        except (KeyError, TypeError, IndexError, OverflowError, AttributeError) as e:
            raise ValueError(f"not an ALEX snapshot: {type(e).__name__}: {e}") from None
        return learner

    def _check_snapshot(self) -> None:
        """Refuse a snapshot whose parts do not fit together (``ValueError`` naming the first misfit)."""
        store, sig, n = self._store, self._signals, self._store.n
        if len(sig.low) != len(sig.names) or len(sig.high) != len(sig.names):
            raise ValueError("signals: low, high and names differ in length")
        if np.isnan(sig.low).any() or np.isnan(sig.high).any():
            raise ValueError("signals: a domain bound is not a number")
        actions = store.action[:n]
        if n and (actions.min() < 0 or actions.max() >= len(self._actions.values)):
            raise ValueError("agents: an action index is outside the actions table")
        ids = store.ids[:n]
        if n and (ids.min() < 0 or len(np.unique(ids)) != n or ids.max() >= self._next_id):
            raise ValueError("agents: ids must be distinct, non-negative and below next_id")
        conf = store.confidence[:n]
        if not (np.isfinite(conf) & (conf >= 0) & (conf <= 1)).all():
            raise ValueError("agents: a confidence is outside [0, 1]")
        lo, hi = store.lo[:n], store.hi[:n]
        ranged = np.isfinite(lo)
        if np.isnan(lo).any() or np.isnan(hi).any() or (ranged & ~(np.isfinite(hi) & (lo <= hi))).any():
            raise ValueError("agents: a validity range is not an ordered pair of numbers")
        if not (np.isfinite(store.dlo[:n]).all() and np.isfinite(store.dhi[:n]).all()
                and (store.dlo[:n] >= 0).all() and (store.dhi[:n] >= 0).all()):
            raise ValueError("agents: a tracker step is not a non-negative number")
        observed = np.isfinite(sig.low) & np.isfinite(sig.high) & (sig.low <= sig.high)
        if not observed.all():
            raise ValueError(f"signals: {sig.names[int(np.flatnonzero(~observed)[0])]!r} has no observed domain")
        for name, v in (("next_id", self._next_id), ("steps", self.steps), ("created_count", self.created_count),
                        ("destroyed_count", self.destroyed_count)):
            if not 0 <= v < 2**62:
                raise ValueError(f"{name} {v} is out of range")
        if self.last_action is not None:
            check_action(self.last_action, self.action_space, self.action_tolerance)


_DEFAULTS = {k: v.default for k, v in inspect.signature(Alex.__init__).parameters.items() if k != "self"}
