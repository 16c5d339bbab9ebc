"""What one ALEX has learned and remembers, as plain data.

The modules named after the paper's concepts (:mod:`alex.perception`, :mod:`alex.proposal`,
:mod:`alex.cooperation`, :mod:`alex.stalls`) read and change a :class:`LearnerState`; :class:`alex.Alex`
holds one and runs the decision cycle over it; :mod:`alex.snapshot` writes and reads it.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from . import local_models
from .actions import ActionTable
from .context_agents import ContextAgentStore
from .memory import Demonstrations
from .parameters import Parameters
from .perception import Perception
from .percepts import Percepts
from .signals import Signals
from .stalls import StallMemory


class LearnerState:
    """The Context agents, the signals and actions they are made of, and the memory of past decisions."""

    def __init__(self, params: Parameters) -> None:
        self.signals = Signals()
        self.perception = Perception(self.signals)
        self.agents = ContextAgentStore(models=params.continuous and params.action_model == "linear")
        self.actions = ActionTable(params.same_tolerance)
        #: Each signal's spread and relevance (:mod:`alex.percepts`).
        self.percepts = Percepts(params.relevance_rate)
        #: What the tutor showed, bounded: no agent grows over another action's (:mod:`alex.memory`).
        self.memory = Demonstrations(params.memory)
        self.stalls = StallMemory(params.stall_repeats)
        self.rng = np.random.default_rng(params.seed)
        #: The next Context agent id (ids are unique for the learner's life).
        self.next_id = 0
        #: Decision cycles run so far.
        self.steps = 0
        #: The action applied at the last step (``None`` before anything was demonstrated).
        self.last_action: Hashable | None = None
        #: The agent whose action was applied at the last step, if the tutor acted then (created,
        #: extended or selected): the one that may extend along a demonstrated trajectory.
        self.previous_id: int | None = None
        #: Since the tutor last went idle, the latest agent that acted for each set of signals present, the
        #: latest last (:func:`alex.cooperation.on_trail`).
        self.trail: list[int] = []
        #: Context agents created and destroyed over the learner's life.
        self.created_count = 0
        self.destroyed_count = 0
        #: The domain widths the trackers' steps were last clamped to (:func:`follow_domains`).
        self.clamped_scale = np.empty(0)
        self._widths: tuple[np.ndarray | None, tuple[np.ndarray, ...]] = (None, ())

    def proposals(self, params: Parameters, rows: np.ndarray, x: np.ndarray, present: np.ndarray,
                  scale: np.ndarray) -> np.ndarray:
        """Continuous actions: what each agent of ``rows`` proposes at ``x`` (``present``: its signals;
        ``scale``: the domains' widths), within the action space (:mod:`alex.local_models`)."""
        store, space = self.agents, params.action_space
        # A running mean of actions within the interval can land a rounding beyond its end.
        values = np.clip(self.actions.numeric[store.action[rows]], space.low, space.high)
        if not store.models or rows.size == 0:
            return values
        coef = local_models.fit(store.gram, store.moment, rows, self.percepts.spread(scale))
        out = local_models.predict(coef, x, store.origin[rows], present)
        span = store.span[rows]
        # An agent only ever shown one value proposes it, exactly (a fit would give it to the last bits).
        return np.where(span[:, 0] == span[:, 1], values, np.clip(out, space.low, space.high))

    def new_id(self) -> int:
        """A fresh agent id."""
        i = self.next_id
        self.next_id += 1
        return i

    def widths(self, params: Parameters, scale: np.ndarray) -> tuple[np.ndarray, ...]:
        """:meth:`Parameters.widths` for ``scale``, kept while the domains stay as they are."""
        if self._widths[0] is not scale:
            self._widths = (scale, params.widths(scale))
        return self._widths[1]

    def set_signals(self, signals: Signals) -> None:
        """Replace the signals (a snapshot being read)."""
        self.signals = signals
        self.perception = Perception(signals)


#: Relative growth of a domain after which every tracker step is clamped again; small enough to follow
#: the domains, large enough to be rare.
DOMAIN_GROWTH = 0.05


def clamp_due(state: LearnerState, scale: np.ndarray) -> bool:
    """Whether domains of width ``scale`` call for the trackers' steps to be clamped again."""
    ref = state.clamped_scale
    return ref.size != scale.size or bool((scale > ref * (1.0 + DOMAIN_GROWTH)).any())


def follow_domains(state: LearnerState, params: Parameters, scale: np.ndarray) -> None:
    """Keep every tracker's step within its clamps as the domains widen (see
    :meth:`ContextAgentStore.clamp_deltas`)."""
    if clamp_due(state, scale):
        state.agents.clamp_deltas(*params.clamps(scale))
        state.clamped_scale = scale
