"""Snapshots: a learner's parameters and state as JSON-ready data, and back, checked.

A restored learner proposes exactly what the original proposes and goes on learning the same way
(the random generator's state is kept too). A snapshot is outside data (the server takes them over
HTTP and keeps them in its database), so reading one checks that its parts fit together and refuses
with a ``ValueError`` naming the first misfit, before anything is used.

**Versions.** Version 2 added what the learner keeps besides its agents: the percepts (each signal's
spread and relevance, :mod:`alex.percepts`), the bounded memory of demonstrated situations
(:mod:`alex.memory`) and each agent's support (how many tutor actions it was created or confirmed
on); continuous agents each own their action's entry. A version 1 snapshot is converted
(:func:`upgrade`): its agents, ranges and confidences are kept as they were (and its guess by the nearest
agent alone, ``guess_neighbours=1``), the memory starts from
the agents' creation points and their actions (each was a situation the tutor labelled), the percepts
start unknown (distances then use the domains' widths, as version 1 did, until the tutor labels
again). Any other version is refused with an error naming it. Within version 2, later keys are read
when present and defaulted when not: the memory's relevance (``memory.weight``, every signal alike) and
the trail of the trajectory under way (``trail``, the previous step's agent alone).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from .actions import check_action, is_number, space_from_json, space_to_json
from .context_agents import ContextAgentStore
from .cooperation import TRAIL
from .memory import Demonstrations
from .parameters import Parameters
from .percepts import Percepts
from .signals import Signals
from .stalls import StallMemory
from .state import LearnerState

VERSION = 2
#: Versions this module reads: the current one, and those :func:`upgrade` converts.
READS = (1, 2)
#: Parameter values renamed since snapshots were first written.
_RENAMED = {("autonomy", "nearest"): "guess"}


def to_dict(params: Parameters, state: LearnerState) -> dict[str, Any]:
    """The snapshot of a learner (JSON-serialisable when its actions are JSON scalars)."""
    p = asdict(params)
    p["action_space"] = space_to_json(params.action_space)
    names, store = state.signals.names, state.agents
    return {
        "version": VERSION,
        "params": p,
        "signals": state.signals.to_dict(),
        "actions": list(state.actions.values),
        "agents": [store.row_to_dict(r, names) for r in range(store.n)],
        "next_id": state.next_id,
        "steps": state.steps,
        "last_action": state.last_action,
        "created_count": state.created_count,
        "destroyed_count": state.destroyed_count,
        "rng": copy.deepcopy(state.rng.bit_generator.state),
        "clamped_scale": [float(v) if math.isfinite(v) else None for v in state.clamped_scale],
        "previous_id": state.previous_id,
        "trail": list(state.trail),
        "stalls": state.stalls.to_dict(),
        "percepts": state.percepts.to_dict(),
        "memory": state.memory.to_dict(),
    }


def _rng_state(d: Any) -> dict[str, Any]:
    """The random generator's state as numpy writes it (PCG64: two integers and a buffered word), rebuilt
    from its fields alone: whatever else a snapshot holds there is refused, not copied."""
    if not isinstance(d, Mapping) or not isinstance(d.get("state"), Mapping):
        raise ValueError("not an ALEX snapshot: rng must be a generator state {bit_generator, state, ...}")
    inner = d["state"]
    ints = {"state": inner.get("state"), "inc": inner.get("inc"), "has_uint32": d.get("has_uint32"),
            "uinteger": d.get("uinteger")}
    for name, v in ints.items():
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError(f"not an ALEX snapshot: rng {name} must be an integer, not {type(v).__name__}")
    return {"bit_generator": d.get("bit_generator"), "state": {"state": ints["state"], "inc": ints["inc"]},
            "has_uint32": ints["has_uint32"], "uinteger": ints["uinteger"]}


def from_dict(d: Mapping[str, Any]) -> tuple[Parameters, LearnerState]:
    """The parameters and state of :func:`to_dict`; ``ValueError`` if ``d`` is not a whole snapshot."""
    version = d.get("version") if isinstance(d, Mapping) else None
    if version not in READS or isinstance(version, bool):
        raise ValueError(f"unsupported snapshot version {version!r}: this ALEX reads versions "
                         f"{', '.join(map(str, READS))} (1 is converted)")
    try:
        if version == 1:
            d = upgrade(d)
        raw = dict(d["params"])
        for (name, old), new in _RENAMED.items():
            if raw.get(name) == old:
                raw[name] = new
        raw["action_space"] = space_from_json(raw["action_space"])
        params = Parameters(**raw)
        state = LearnerState(params)
        state.set_signals(Signals.from_dict(d["signals"]))
        for a in d["actions"]:
            if params.continuous:
                state.actions.add(float(a))
            else:
                state.actions.index(a)
        if not params.continuous and len(state.actions.values) != len(d["actions"]):
            raise ValueError("actions: an action is listed twice")
        state.agents = ContextAgentStore.from_rows(d["agents"], state.signals.names, state.agents.models)
        s = len(state.signals.names)
        state.percepts = Percepts.from_dict(d["percepts"], params.relevance_rate, s)
        state.memory = Demonstrations.from_dict(d["memory"], s, len(state.actions.values))
        if state.memory.capacity != params.memory:
            raise ValueError(f"memory: capacity {state.memory.capacity} is not the memory parameter {params.memory}")
        state.next_id = int(d["next_id"])
        state.steps = int(d["steps"])
        state.last_action = d["last_action"]
        state.created_count = int(d["created_count"])
        state.destroyed_count = int(d["destroyed_count"])
        state.rng.bit_generator.state = _rng_state(d["rng"])
        state.clamped_scale = np.array([np.nan if v is None else v for v in d["clamped_scale"]], dtype=float)
        prev = d["previous_id"]
        state.previous_id = None if prev is None else int(prev)
        trail = d.get("trail", [] if prev is None else [int(prev)])
        if not isinstance(trail, list) or len(trail) > TRAIL or any(isinstance(k, bool) or not isinstance(k, int)
                                                                     for k in trail):
            raise ValueError(f"trail must be a list of at most {TRAIL} agent ids")
        state.trail = trail
        if "stalls" in d:  # snapshots written before stalls were watched have none
            state.stalls = StallMemory.from_dict(d["stalls"], params.stall_repeats)
            state.stalls.check(len(state.signals.names), state.steps, state.next_id, len(state.actions.values),
                               state.memory.capacity)
        check(params, state)
    except (KeyError, TypeError, IndexError, OverflowError, AttributeError) as e:
        raise ValueError(f"not an ALEX snapshot: {type(e).__name__}: {e}") from None
    except RecursionError:
        raise ValueError("not an ALEX snapshot: nested too deeply") from None
    return params, state


def upgrade(d: Mapping[str, Any]) -> dict[str, Any]:
    """A version 1 snapshot as version 2 (see the module docstring); what it holds is checked after, as
    any snapshot's."""
    out = dict(d)
    out["version"] = VERSION
    # Version 1 guessed with the nearest agent alone: it goes on deciding as it did.
    out["params"] = {**d["params"], "guess_neighbours": 1}
    names = list(d["signals"]["names"])
    actions = list(d["actions"])
    agents = [dict(a) for a in d["agents"]]
    interval = isinstance(d["params"].get("action_space"), Mapping) and "interval" in d["params"]["action_space"]
    if interval:  # each continuous agent owns its entry
        out["actions"] = [actions[a["action"]] for a in agents]
        for i, a in enumerate(agents):
            a["action"] = i
    k = len(names) + 1
    linear = interval and d["params"].get("action_model", Parameters.action_model) == "linear"
    for a in agents:
        a["support"] = 1 + int(a.get("selections", 0))
        if linear:  # a model that proposes the agent's action everywhere, as version 1 did
            value = float(out["actions"][a["action"]])
            gram = np.zeros((k, k))
            gram[0, 0] = a["support"]
            a["model"] = [gram.ravel().tolist(), [value * a["support"]] + [0.0] * (k - 1), [value, value]]
    out["agents"] = agents
    s = len(names)
    out["percepts"] = {"count": [0.0] * s, "mean": [0.0] * s, "m2": [0.0] * s, "weight": [1.0] * s}
    capacity = d["params"].get("memory", Parameters.memory)
    points = [a for a in agents if a.get("origin")][:capacity]
    numeric = [is_number(out["actions"][a["action"]]) for a in points]
    out["memory"] = {
        "capacity": capacity, "seen": len(points),
        "x": [[a["origin"].get(n) for n in names] for a in points],
        "action": [-1 if num else a["action"] for a, num in zip(points, numeric)],
        "value": [float(out["actions"][a["action"]]) if num else None for a, num in zip(points, numeric)],
    }
    return out


def check(params: Parameters, state: LearnerState) -> None:
    """Refuse a state whose parts do not fit together (``ValueError`` naming the first misfit)."""
    store, sig, n = state.agents, state.signals, state.agents.n
    if len(sig.low) != len(sig.names) or len(sig.high) != len(sig.names):
        raise ValueError("signals: low, high and names differ in length")
    if np.isnan(sig.low).any() or np.isnan(sig.high).any():
        raise ValueError("signals: a domain bound is not a number")
    actions = store.action[:n]
    if n and (actions.min() < 0 or actions.max() >= len(state.actions.values)):
        raise ValueError("agents: an action index is outside the actions table")
    ids = store.ids[:n]
    if n and (ids.min() < 0 or len(np.unique(ids)) != n or ids.max() >= state.next_id):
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
    with np.errstate(over="ignore", invalid="ignore"):
        wide = ~np.isfinite(sig.high - sig.low)
        unbounded = ranged & ~(np.isfinite(lo - store.dlo[:n]) & np.isfinite(hi + store.dhi[:n]))
    if wide.any():
        raise ValueError(f"signals: {sig.names[int(np.flatnonzero(wide)[0])]!r} has a domain wider than a double "
                         "holds (every width, distance and map is relative to it)")
    if unbounded.any():
        raise ValueError("agents: a validable range (a bound and its tracker's step) reaches beyond the doubles")
    for name, v in (("next_id", state.next_id), ("steps", state.steps), ("created_count", state.created_count),
                    ("destroyed_count", state.destroyed_count)):
        if not 0 <= v < 2**62:
            raise ValueError(f"{name} {v} is out of range")
    tb = store.tiebreak[:n]
    if not (np.isfinite(tb) & (tb >= 0) & (tb < 1)).all():
        raise ValueError("agents: a tiebreak is not a number in [0, 1)")
    if n and (store.selections[:n].min() < 0 or store.created_at[:n].min() < 0):
        raise ValueError("agents: selections and created_at must be non-negative")
    if store.models and n:
        gram, moment, span = store.gram[:n], store.moment[:n], store.span[:n]
        if not (np.isfinite(gram).all() and np.isfinite(moment).all() and np.isfinite(span).all()):
            raise ValueError("agents: a local model holds a number that is not finite")
        if (gram[:, 0, 0] < 1).any() or (span[:, 0] > span[:, 1]).any():
            raise ValueError("agents: a local model has no point, or its actions' span is reversed")
    if state.clamped_scale.ndim != 1:
        raise ValueError("clamped_scale: must be a list of numbers (or nulls), one per signal")
    if state.clamped_scale.size not in (0, len(sig.names)) or np.isinf(state.clamped_scale).any():
        raise ValueError(f"clamped_scale: {state.clamped_scale.size} widths for {len(sig.names)} signals")
    if state.previous_id is not None and state.previous_id not in store.row_of:
        raise ValueError(f"previous_id {state.previous_id} is no living agent")
    for k in state.trail:
        if k not in store.row_of:
            raise ValueError(f"trail: agent {k} is no living agent")
    for a in state.actions.values:
        check_action(a, params.action_space, params.action_tolerance)
    if state.last_action is not None:
        check_action(state.last_action, params.action_space, params.action_tolerance)
