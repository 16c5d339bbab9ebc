"""What a snapshot put into a world may hold: bounded by what it costs the server, checked before anything
is built.

A learner's cost is its Context agents times the signals they range over (every decision compares the
situation with each agent's bounds, every save writes them), plus its table of distinct actions and its
memory of stalls. A crafted snapshot of 3,000 signals x 300 agents (86 KB of JSON) made every listing of
the worlds take seconds, and 300,000 distinct actions took 85 s to read; and it stayed in the database,
so a restart brought it back. The bounds below leave ample room for what teaching makes (the rover's
learners hold a few thousand agents after hours of demonstration, on 8 signals) and refuse the rest with
a 422 that names the bound, before :meth:`alex.Alex.from_dict` builds anything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

#: Context agents one learner of a world may hold.
MAX_AGENTS = 50_000
#: Agent-signal cells (agents times the learner's signals) one learner may hold.
MAX_CELLS = 1_000_000
#: Distinct actions in one learner's table.
MAX_ACTIONS = 100_000


def check_snapshot_size(snapshot: Mapping[str, Any], signals: Sequence[str]) -> None:
    """``ValueError`` naming the bound if ``snapshot`` holds more than a world with ``signals`` may take.

    Only sizes are read here (a snapshot that is not even shaped like one is left to ``from_dict``, which
    names what is wrong); the signals must be the world's own: a learner never sees any other.
    """
    names = _list(_mapping(snapshot.get("signals")).get("names"))
    agents = _list(snapshot.get("agents"))
    actions = _list(snapshot.get("actions"))
    stalls = _mapping(snapshot.get("stalls"))
    foreign = [n for n in names[: len(signals) + 5] if n not in signals]
    if len(names) > len(signals) or foreign:
        raise ValueError(f"the snapshot's signals {[str(n)[:40] for n in names[:5]]}{'...' if len(names) > 5 else ''}"
                         f" are not this world's: its learners see {list(signals)}")
    if len(agents) > MAX_AGENTS:
        raise ValueError(f"the snapshot holds {len(agents)} Context agents; a learner here holds at most {MAX_AGENTS}")
    if len(agents) * max(len(names), 1) > MAX_CELLS:
        raise ValueError(f"the snapshot holds {len(agents)} agents on {len(names)} signals; at most {MAX_CELLS} "
                         "agent-signal cells")
    if len(actions) > MAX_ACTIONS:
        raise ValueError(f"the snapshot holds {len(actions)} distinct actions; at most {MAX_ACTIONS}")
    listed = set(names)
    for a in agents:
        ranges = _mapping(_mapping(a).get("ranges"))
        if len(ranges) > len(names):
            extra = [str(k)[:40] for k in list(ranges)[: len(names) + 5] if k not in listed][:5]
            raise ValueError(f"a Context agent of the snapshot ranges over {len(ranges)} signals, {extra} among "
                             f"them, where the snapshot lists {len(names)}")
    for part in ("aside", "returns"):
        if len(_list(stalls.get(part))) > MAX_AGENTS:
            raise ValueError(f"the snapshot's stalls.{part} lists more than {MAX_AGENTS} agents")


def _list(v: Any) -> list[Any]:
    return v if isinstance(v, list) else []


def _mapping(v: Any) -> Mapping[str, Any]:
    return v if isinstance(v, Mapping) else {}
