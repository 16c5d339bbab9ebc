"""The UI's agent inspector and policy map (paper Figures 10, 4 and 6), redrawn a few times a second.

The inspector says where the learner's current decision came from (the tutor, a valid or a validable
agent, a guess recalling the nearest demonstrated situation, the last action kept), then lists its
Context agents (id, action, confidence, how often selected), sortable,
marking the one acting with the tutor idle, the ones valid or validable right now, and any set aside
(its guesses kept leading back to the same situation, :mod:`alex.stalls`); for the selected agent it
draws each signal's validity range (filled), validable range (hatched) and current value, with numbers on
hover (:func:`app.ui.plots.ranges_chart`). The policy map draws every learner's agents on two chosen
signals, coloured by action, with axes, units and a legend (:func:`app.ui.plots.policy_map`).
Everything is read through the world's owner, as copies; one panel per browser tab.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Any

import viser

from ..ownership.owner import WorldOwner
from .plots import policy_map, ranges_chart

MAX_RECTANGLES = 300
SORT_KEYS = ("selections", "confidence", "id", "action")


def snapshot(owner: WorldOwner, learner: str) -> dict[str, Any]:
    """Copies of what the panel shows of one learner, taken under the owner's lock."""
    return owner.read(lambda world: _copy(world, learner))


def _copy(world: Any, learner: str) -> dict[str, Any]:
    alex = world.learners[learner]
    decision = alex.last_decision
    return {
        "agents": list(alex.agents),
        "valid": set(decision.valid) if decision else set(),
        "validable": set(decision.validable) if decision else set(),
        "acting": decision.selected if decision and decision.tutor_action is None else None,
        "source": decision.source if decision else None,
        "selected": decision.selected if decision else None,
        "set_aside": set(decision.set_aside) if decision else set(),
        "observations": dict(world.observations),
        "signals": list(alex.signals),
        "domains": {s: alex.domain(s) for s in alex.signals},
    }


#: What the inspector says of the current decision, by :attr:`alex.Decision.source`.
SAYS = {
    "tutor": "the tutor's action (learnt)",
    "doubted": "the tutor's action, doubted as a slip: kept in the memory, learnt by no agent",
    "valid": "agent {id}, valid here",
    "validable": "agent {id}, validable here (nearly valid)",
    "guess": "a guess: what the tutor did in the nearest demonstrated situation (no agent valid or validable)",
    "maintain": "the last action kept (no agent valid or validable, nothing to recall)",
    "none": "nothing yet: no demonstration",
}


def decision_line(data: dict[str, Any]) -> str:
    """One line on where the learner's current decision came from (valid, validable, a guess, ...)."""
    source = data.get("source")
    if source is None:
        return "Now: no decision yet"
    said = SAYS.get(source, source).format(id=data.get("selected"))
    if source == "guess" and data.get("selected") is not None:
        said += f", acted out by agent {data['selected']}"
    return f"Now: **{source}**, {said}"


class AgentsPanel:
    """The inspector (in one tab of the panel) and the policy map (in another) of one browser tab."""

    def __init__(self, gui: viser.GuiApi, inspector: Any, policy: Any) -> None:
        with inspector:
            self.learner = gui.add_dropdown("Learner", ("-",))
            self.sort = gui.add_dropdown("Sort by", SORT_KEYS, initial_value="selections")
            self.agent_id = gui.add_number("Agent id", -1, min=-1, step=1, hint="-1: the most selected")
            self.ranges = gui.add_plotly(ranges_chart_placeholder(), aspect=1.0)
            self.table = gui.add_markdown("")
        with policy:
            self.x = gui.add_dropdown("x", ("-",))
            self.y = gui.add_dropdown("y", ("-",))
            self.map = gui.add_plotly(ranges_chart_placeholder(), aspect=0.9)
            self.legend = gui.add_markdown("")
        self._lock = threading.Lock()
        self._drawn_key: Any = None
        self._ranges_key: Any = None
        self._trajectory: deque[tuple[float, float]] = deque(maxlen=200)
        self._signals: tuple[str, ...] = ()
        self._world = ""
        #: Set when a control of the panel changed: the UI redraws it even if the world did not move.
        self.changed = threading.Event()
        for control in (self.x, self.y):
            control.on_update(lambda _: self._forget())
        for control in (self.sort, self.agent_id, self.learner):
            control.on_update(lambda _: self.changed.set())

    def _forget(self) -> None:
        self.changed.set()
        with self._lock:
            self._drawn_key = None
            self._trajectory.clear()

    # -- called by the UI's refresh thread ---------------------------------------------------------------

    def world_changed(self, owner: WorldOwner) -> None:
        """A new world: its learners, and default signals for the map."""
        names = tuple(owner.world.learner_names)
        self._world = owner.world.id
        self.learner.options = names
        self.learner.value = names[0]
        self._signals = ()
        self._ranges_key = None
        self._forget()

    def update(self, owner: WorldOwner, still: Any = lambda: True) -> None:
        """The inspector and the map of ``owner``'s world (in the tab's panels thread); ``still()``: whether
        the tab still shows it, asked before each part is shown (a world chosen meanwhile wins)."""
        world = owner.world
        if not still() or world.id != self._world:
            return
        datas = {n: snapshot(owner, n) for n in world.learner_names}
        name = self.learner.value if self.learner.value in datas else world.learner_names[0]
        if not still():
            return
        self._update_signals(owner, datas)
        self._update_table(datas[name], world.units)
        if still():
            self._update_map(owner, datas, still)

    def _update_signals(self, owner: WorldOwner, datas: dict[str, dict[str, Any]]) -> None:
        signals = tuple(dict.fromkeys(s for d in datas.values() for s in d["signals"]))
        if not signals or signals == self._signals:
            return
        self._signals = signals
        self.x.options = signals
        self.y.options = signals
        want = owner.world.policy_axes
        x, y = (want if all(w in signals for w in want) else (signals[0], signals[-1]))
        self.x.value, self.y.value = x, y

    def _update_table(self, data: dict[str, Any], units: dict[str, str]) -> None:
        agents = data["agents"]
        key = self.sort.value
        agents = sorted(agents, key=lambda a: (getattr(a, key) if key != "action" else str(a.action)),
                        reverse=key in ("selections", "confidence"))
        now = data["valid"] | data["validable"]
        rows = ["| id | action | confidence | selected | now |", "|---:|---:|---:|---:|:---|"]
        for a in agents[:25]:
            marks = ["**acts**"] if a.id == data["acting"] else []
            marks += ["valid"] if a.id in data["valid"] else (["validable"] if a.id in data["validable"] else [])
            marks += ["set aside"] if a.id in data["set_aside"] else []  # its guesses led back here (alex.stalls)
            rows.append(f"| {a.id} | {a.action} | {a.confidence:.2f} | {a.selections} | {', '.join(marks)} |")
        more = f"\n\n{len(agents)} agents; {len(now)} valid or validable now" if agents else "\n\nno agent yet"
        self.table.content = decision_line(data) + "\n\n" + "\n".join(rows) + more
        wanted = int(self.agent_id.value)
        chosen = next((a for a in agents if a.id == wanted), None) if wanted >= 0 else (agents[0] if agents else None)
        if chosen is None or not chosen.ranges:  # say so, rather than leave another world's agent drawn
            if self._ranges_key != ("none", self._world):
                self._ranges_key = ("none", self._world)
                self.ranges.figure = ranges_chart_placeholder(f"{self._world}: no agent yet")
        else:
            key = (self._world, chosen.id, chosen.confidence, tuple(sorted((s, r) for s, r in chosen.ranges.items())),
                   tuple(sorted((s, round(v, 4)) for s, v in data["observations"].items() if s in chosen.ranges)))
            if key != self._ranges_key:
                self._ranges_key = key
                fig = ranges_chart(chosen, data["observations"], data["domains"], units)
                self.ranges.figure = fig

    def _update_map(self, owner: WorldOwner, datas: dict[str, dict[str, Any]], still: Any = lambda: True) -> None:
        x, y = self.x.value, self.y.value
        world = owner.world
        if x == y or not all(x in d["domains"] and y in d["domains"] for d in datas.values()):
            if self._drawn_key != ("none", world.id):  # nothing to draw yet: say so, of this world
                self._drawn_key = ("none", world.id)
                self.map.figure = ranges_chart_placeholder(f"Policy map of {world.id}: no agent yet")
                self.legend.content = ""
            return
        obs = next(iter(datas.values()))["observations"]
        now = (obs[x], obs[y]) if x in obs and y in obs else None
        if now is not None:
            self._trajectory.append(now)
        panels, keys = [], []
        for name, d in datas.items():
            on_map = sorted((a for a in d["agents"] if x in a.ranges and y in a.ranges), key=lambda a: -a.selections)
            agents = on_map[:MAX_RECTANGLES]
            lit = (d["valid"] | d["validable"]) & {a.id for a in agents}
            panels.append({"learner": name, "agents": agents, "lit": lit, "domains": d["domains"], "now": now,
                           "of": len(on_map)})
            keys.append((tuple((a.id, a.ranges[x], a.ranges[y]) for a in agents), tuple(sorted(lit))))
        key = (world.id, x, y, tuple(keys), now)
        if key == self._drawn_key:
            return
        figure = policy_map(panels, world.controls, x, y, world.units, list(self._trajectory)[-60:], world=world.id)
        if not still():
            return
        self._drawn_key = key
        self.map.figure = figure
        counts = ", ".join(f"{p['learner']} {len(p['agents'])}" if len(p["agents"]) == p["of"] else
                           f"{p['learner']} **{len(p['agents'])} of {p['of']}** (the most selected: a map of "
                           f"more would be too slow to draw)" for p in panels)
        self.legend.content = (f"Agents on **{x}** (across) x **{y}** (up): {counts}. Outlined: valid or "
                               "validable now; x: the situation now. Hover an agent for its numbers.")


def ranges_chart_placeholder(said: str = "no agent yet") -> Any:
    """A small figure saying ``said``, where a chart has nothing to draw yet."""
    import plotly.graph_objects as go

    fig = go.Figure()
    fig.update_layout(height=200, annotations=[{"text": said, "showarrow": False, "x": 0.5, "y": 0.5,
                                                "xref": "paper", "yref": "paper"}],
                      xaxis={"visible": False}, yaxis={"visible": False})
    return fig
