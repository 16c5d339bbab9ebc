"""The UI's agent inspector and policy map (paper Figures 10, 4 and 6), redrawn a few times a second.

The inspector lists a learner's Context agents (id, action, confidence, how often selected), sortable,
marking the one acting with the tutor idle, the ones valid or validable right now, and any set aside
(its guesses kept leading back to the same situation, :mod:`alex.stalls`); for the selected agent it
draws each signal's validity range (filled) and validable range (light) with the signal's current
value as a marker. The policy map draws, in the 3-D scene beside the world, the agents of two chosen
signals as rectangles coloured by action (the ones valid or validable now stand out), with the current
situation and the recent trajectory on top; clicking a rectangle selects that agent in the inspector.
Everything is read through the world's owner, as copies.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Any

import numpy as np
import viser

from .owner import WorldOwner

PALETTE = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
MAP_ORIGIN = (2.4, 0.0)  # the policy map's lower-left corner in the scene (metres), beside the arena
MAP_SIZE = 2.0
MAX_RECTANGLES = 300
UNLIT, LIT = 0.3, 0.9  # the opacity of an agent's rectangle, and of one valid or validable now
SORT_KEYS = ("selections", "confidence", "id", "action")


def snapshot(owner: WorldOwner, learner: str) -> dict[str, Any]:
    """Copies of what the panel shows, taken under the owner's lock."""
    with owner.lock:
        alex = owner.learner(learner)
        decision = alex.last_decision
        return {
            "agents": list(alex.agents),
            "valid": set(decision.valid) if decision else set(),
            "validable": set(decision.validable) if decision else set(),
            "acting": decision.selected if decision and decision.tutor_action is None else None,
            "set_aside": set(decision.set_aside) if decision else set(),
            "observations": dict(owner.world.observations),
            "signals": list(alex.signals),
            "domains": {s: alex.domain(s) for s in alex.signals},
        }


def ranges_image(agent: Any, observations: dict[str, float], domains: dict[str, tuple[float, float]]) -> np.ndarray:
    """Figure 10 for one agent, as an RGB array."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    signals = sorted(agent.ranges)
    fig = Figure(figsize=(4.2, 0.55 * max(1, len(signals)) + 0.5), dpi=90)
    ax = fig.add_subplot()
    for row, s in enumerate(signals):
        r = agent.ranges[s]
        lo, hi = domains.get(s, (r.validable_lo, r.validable_hi))
        span = (hi - lo) or 1.0
        norm = lambda v, lo=lo, span=span: (v - lo) / span  # noqa: E731
        ax.barh(row, norm(r.validable_hi) - norm(r.validable_lo), left=norm(r.validable_lo), height=0.6,
                color="#9ecae1", hatch="///", edgecolor="#3182bd")
        ax.barh(row, norm(r.hi) - norm(r.lo), left=norm(r.lo), height=0.6, color="#3182bd")
        if s in observations:
            ax.plot([norm(observations[s])], [row], marker="s", color="white", markeredgecolor="black", markersize=8)
    ax.set_yticks(range(len(signals)), signals, fontsize=8)
    ax.set_xlim(-0.05, 1.05)
    ax.set_xticks([0, 1], ["domain min", "max"], fontsize=7)
    ax.set_title(f"agent {agent.id}: action {agent.action}, confidence {agent.confidence:.2f}", fontsize=9)
    fig.tight_layout()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


class AgentsPanel:
    """The inspector and the policy map of one viser server."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        gui = server.gui
        with gui.add_folder("Agents"):
            self.learner = gui.add_dropdown("Learner", ("-",))
            self.sort = gui.add_dropdown("Sort by", SORT_KEYS, initial_value="selections")
            self.agent_id = gui.add_number("Agent id", -1, min=-1, step=1, hint="-1: the most selected")
            self.table = gui.add_markdown("")
            self.ranges = gui.add_image(np.full((10, 10, 3), 255, dtype=np.uint8), label="ranges")
            self.caption = gui.add_markdown("")  # whose ranges the image draws
        with gui.add_folder("Policy map"):
            self.x = gui.add_dropdown("x", ("-",))
            self.y = gui.add_dropdown("y", ("-",))
            self.legend = gui.add_markdown("")
        self._lock = threading.Lock()
        self._drawn_key: Any = None
        self._rectangles: dict[int, Any] = {}
        self._lit: set[int] = set()
        self._trajectory: deque[tuple[float, float]] = deque(maxlen=200)
        self._actions: dict[Any, tuple[int, int, int]] = {}
        self._kind: str | None = None
        #: Set when a control of the panel changed: the UI redraws it even if the world did not move (a
        #: paused world's agents are inspected by clicking them).
        self.changed = threading.Event()
        for control in (self.x, self.y):
            control.on_update(lambda _: self._forget())
        self.learner.on_update(lambda _: self._forget(reset_signals=True))
        for control in (self.sort, self.agent_id):
            control.on_update(lambda _: self.changed.set())

    def _forget(self, reset_signals: bool = False) -> None:
        self.changed.set()
        with self._lock:
            self._drawn_key = None
            self._trajectory.clear()
            if reset_signals:
                self._kind = None

    def colour(self, action: Any) -> tuple[int, int, int]:
        if action not in self._actions:
            self._actions[action] = PALETTE[len(self._actions) % len(PALETTE)]
        return self._actions[action]

    # -- called by the UI's refresh thread ---------------------------------------------------------------

    def world_changed(self, owner: WorldOwner) -> None:
        """A new world: its learners, and default signals for the map."""
        names = tuple(owner.world.learner_names)
        self.learner.options = names
        self.learner.value = names[0]
        self._kind = None
        self._actions = {}
        # The scene was reset for the new world (app.ui_scene): the old rectangles are gone with it, and
        # removing them again made viser warn once per agent.
        self._rectangles = {}
        self._lit = set()
        self._forget()

    def update(self, owner: WorldOwner) -> None:
        data = snapshot(owner, self.learner.value)
        self._update_signals(owner, data)
        self._update_table(data)
        self._update_map(data)

    def _update_signals(self, owner: WorldOwner, data: dict[str, Any]) -> None:
        signals = tuple(data["signals"])
        if not signals or tuple(self.x.options) == signals:
            return
        self.x.options = signals
        self.y.options = signals
        kind = owner.world.kind
        want = owner.world.policy_axes
        x, y = (want if all(w in signals for w in want) else (signals[0], signals[-1]))
        self.x.value, self.y.value = x, y
        self._kind = kind

    def _update_table(self, data: dict[str, Any]) -> None:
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
            mark = ", ".join(marks)
            rows.append(f"| {a.id} | {a.action} | {a.confidence:.2f} | {a.selections} | {mark} |")
        more = f"\n\n{len(agents)} agents; {len(now)} valid or validable now" if agents else "\n\nno agent yet"
        self.table.content = "\n".join(rows) + more
        wanted = int(self.agent_id.value)
        chosen = next((a for a in agents if a.id == wanted), None) if wanted >= 0 else (agents[0] if agents else None)
        if chosen is not None and chosen.ranges:
            self.ranges.image = ranges_image(chosen, data["observations"], data["domains"])
            caption = (f"Ranges of agent **{chosen.id}** (action {chosen.action}): valid filled, validable "
                       "striped, the situation now a white square")
            if self.caption.content != caption:
                self.caption.content = caption

    def _scene_xy(self, vx: float, vy: float, dx: tuple[float, float], dy: tuple[float, float]) -> tuple[float, float]:
        sx = (vx - dx[0]) / ((dx[1] - dx[0]) or 1.0)
        sy = (vy - dy[0]) / ((dy[1] - dy[0]) or 1.0)
        return (MAP_ORIGIN[0] + MAP_SIZE * float(np.clip(sx, -0.05, 1.05)),
                MAP_ORIGIN[1] + MAP_SIZE * float(np.clip(sy, -0.05, 1.05)))

    def _update_map(self, data: dict[str, Any]) -> None:
        x, y = self.x.value, self.y.value
        if x not in data["domains"] or y not in data["domains"] or x == y:
            return
        dx, dy = data["domains"][x], data["domains"][y]
        obs = data["observations"]
        scene = self.server.scene
        agents = [a for a in data["agents"] if x in a.ranges and y in a.ranges]
        agents = sorted(agents, key=lambda a: -a.selections)[:MAX_RECTANGLES]
        key = (x, y, dx, dy, tuple((a.id, a.ranges[x], a.ranges[y]) for a in agents))
        if key != self._drawn_key:
            for handle in self._rectangles.values():
                handle.remove()
            self._rectangles = {}
            self._lit = set()
            scene.add_box("/policy/frame", (250, 250, 250), (MAP_SIZE, MAP_SIZE, 0.002),
                          position=(MAP_ORIGIN[0] + MAP_SIZE / 2, MAP_ORIGIN[1] + MAP_SIZE / 2, -0.002))
            for a in agents:
                x0, y0 = self._scene_xy(a.ranges[x].lo, a.ranges[y].lo, dx, dy)
                x1, y1 = self._scene_xy(a.ranges[x].hi, a.ranges[y].hi, dx, dy)
                h = scene.add_box(f"/policy/agent/{a.id}", self.colour(a.action),
                                  (max(x1 - x0, 0.004), max(y1 - y0, 0.004), 0.004), opacity=UNLIT,
                                  position=((x0 + x1) / 2, (y0 + y1) / 2, 0.002 + 0.0001 * (a.id % 50)))
                h.on_click(lambda _, agent_id=a.id: setattr(self.agent_id, "value", agent_id))
                self._rectangles[a.id] = h
            self.legend.content = (f"{len(agents)} agents on **{x}** (across) x **{y}** (up); "
                                   + ", ".join(f"{k}: rgb{c}" for k, c in self._actions.items())
                                   + ". Click a rectangle to inspect it.")
            self._drawn_key = key
        # The agents valid or validable right now stand out (only the changes are sent).
        lit = (data["valid"] | data["validable"]) & set(self._rectangles)
        for agent_id in lit ^ self._lit:
            self._rectangles[agent_id].opacity = LIT if agent_id in lit else UNLIT
        self._lit = lit
        if x in obs and y in obs:
            px, py = self._scene_xy(obs[x], obs[y], dx, dy)
            self._trajectory.append((px, py))
            scene.add_icosphere("/policy/now", 0.03, (0, 0, 0), position=(px, py, 0.02))
            if len(self._trajectory) >= 2:
                pts = np.array(self._trajectory)
                z = np.full(len(pts) - 1, 0.015)
                segs = np.stack([np.c_[pts[:-1], z], np.c_[pts[1:], z]], 1)
                scene.add_line_segments("/policy/trajectory", segs, (20, 20, 20), thickness=0.006)
