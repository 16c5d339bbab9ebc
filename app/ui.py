"""The viser teaching UI: pick a world, drive it, toggle autonomy, watch it.

The panel holds the world selector, the mode (autonomy on or off), pause, reset and the simulation
speed, the world's figures (step, boxes, time, each learner's agent count), and the drive page
(``/static/drive.html``) in an iframe: viser's ``add_html`` runs no script, an iframe does, and
``allow="gamepad"`` lets the page read a gamepad. The scene shows the world as its kind declares it
(:mod:`app.ui_scene`: the arena from above, the car on its hill and the pendulum from the side), its
recent trail and a mark where each Context agent was created, with the policy map beside it.

viser calls the callbacks from its own threads, and a refresh thread redraws the scene: both only go
through the worlds' owners (:mod:`app.owner`), never to a learner directly.
"""

from __future__ import annotations

import html
import logging
import threading
import time
from collections import deque
from typing import Any
from urllib.parse import quote

import viser

from .kinds import WORLDS
from .owner import WorldOwner
from .registry import Registry
from .ui_agents import AgentsPanel
from .ui_guard import UIGuard, UnguardedUI
from .ui_scene import SceneDrawer

log = logging.getLogger(__name__)
REFRESH_HZ = 20.0
#: The speed slider's range, within what a world takes (:attr:`WorldOwner.MIN_RATE`, ``MAX_RATE``): the
#: useful speeds to watch a world by.
SPEED = (max(0.5, WorldOwner.MIN_RATE), min(60.0, WorldOwner.MAX_RATE))
PANEL_HZ = 3.0  # the inspector and the policy map
TRAIL = 400


class TeachingUI:
    """The viser server and its panel (see the module docstring)."""

    def __init__(self, registry: Registry, host: str, port: int, api_port: int = 8000, token: str | None = None,
                 origins: tuple[str, ...] = ()) -> None:
        self.registry = registry
        self.api_host = "127.0.0.1" if host in ("0.0.0.0", "::") else host
        self.api_port = api_port
        self.token = token
        self.server = viser.ViserServer(host=host, port=port, label="ALEX", verbose=False)
        try:  # at once: before any browser can connect
            self.guard = UIGuard(self.server, host=host, port=self.server.get_port(), api_port=api_port, token=token,
                                 origins=origins)
        except UnguardedUI:
            self.server.stop()
            raise
        self._lock = threading.Lock()
        self._selected: str | None = None
        self._kind: str | None = None
        self._trail: deque[tuple[float, float]] = deque(maxlen=TRAIL)
        # From above, the world on the left and the policy map on the right.
        self.server.initial_camera.position = (2.2, 1.0, 4.2)
        self.server.initial_camera.look_at = (2.2, 1.0, 0.0)
        self.server.initial_camera.up = (0.0, 1.0, 0.0)
        self._build_panel()
        registry.on_change(self.refresh_worlds)
        self.refresh_worlds()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="alex-ui", daemon=True)
        self._thread.start()

    # -- the panel --------------------------------------------------------------------------------------

    def _build_panel(self) -> None:
        gui = self.server.gui
        self.world_list = gui.add_markdown("")
        self.selector = gui.add_dropdown("World", ("(none)",), initial_value="(none)")
        self.autonomy = gui.add_checkbox("Autonomy", False, hint="on: a tutor at rest is idle and ALEX drives")
        self.pause = gui.add_checkbox("Pause", False)
        self.speed = gui.add_slider("Decisions / s", *SPEED, 0.5, SPEED[0])
        self.reset = gui.add_button("Reset", hint="the world at its start; the learners keep what they learned")
        self.figures = gui.add_markdown("")
        self.drive = gui.add_html("")
        self.agents_panel = AgentsPanel(self.server)
        self._panel_at = 0.0

        self.selector.on_update(lambda _: self.select(self.selector.value))
        self.autonomy.on_update(lambda _: self._command(
            lambda o: o.set_mode("autonomy" if self.autonomy.value else "demonstration")))
        self.pause.on_update(lambda _: self._command(lambda o: o.set_paused(self.pause.value)))
        self.speed.on_update(lambda _: self._command(lambda o: o.set_rate(float(self.speed.value))))
        self.reset.on_click(lambda _: self._command(lambda o: o.reset()))

    def _owner(self) -> WorldOwner | None:
        if self._selected is None:
            return None
        try:
            return self.registry.get(self._selected)
        except KeyError:
            return None

    def _command(self, fn: Any) -> None:
        owner = self._owner()
        if owner is not None:
            try:
                fn(owner)
            except ValueError as e:
                self.figures.content = f"**refused:** {html.escape(str(e))}"

    def refresh_worlds(self) -> None:
        """The selector and the list follow the worlds as they come and go."""
        worlds = self.registry.summary()
        rows = [f"- **{w['id']}** ({w['kind'].replace('_', ' ')}{', real time' if w['realtime'] else ''})"
                for w in worlds]
        self.world_list.content = "### Worlds\n" + ("\n".join(rows) if rows else "_none yet_")
        ids = tuple(w["id"] for w in worlds) or ("(none)",)
        keep = self._selected if self._selected in ids else None
        if keep is None and worlds:  # a real-time world first, the one with the most learners (the rover)
            keep = min(worlds, key=lambda w: (not w["realtime"], -len(WORLDS[w["kind"]].learner_names)))["id"]
        keep = keep or ids[0]
        self.selector.options = ids  # (viser may pick the first option and call the selector back)
        self.selector.value = keep
        if self._selected != keep:
            self.select(keep)

    def select(self, world_id: str) -> None:
        with self._lock:
            self._selected = None if world_id == "(none)" else world_id
            self._kind = None  # the next refresh rebuilds the scene and the panel for this world
            self._trail.clear()
        owner = self._owner()
        if owner is None:
            self.drive.content = ""
            return
        state = owner.state()
        self.autonomy.value = state["mode"] == "autonomy"
        self.pause.value = bool(state["paused"])
        self.speed.value = float(min(max(state["rate"], SPEED[0]), SPEED[1]))
        src = f"http://{self.api_host}:{self.api_port}/static/drive.html?world={world_id}"
        if self.token:  # the frame's page calls the API; only connections the guard let in receive it
            src += f"&token={quote(self.token)}"
        self.drive.content = (f'<iframe src="{html.escape(src)}" allow="gamepad" title="drive" '
                              'style="width:100%;height:640px;border:0"></iframe>')

    # -- the scene --------------------------------------------------------------------------------------

    def _draw(self, owner: WorldOwner, state: dict[str, Any]) -> None:
        if self._kind != state["kind"]:
            self._drawer = SceneDrawer(self.server.scene, WORLDS[state["kind"]].view)
            self._kind = state["kind"]
            self.agents_panel.world_changed(owner)
        now = time.monotonic()
        if now - self._panel_at >= 1.0 / PANEL_HZ:
            self._panel_at = now
            self.agents_panel.update(owner)
        drawer = self._drawer
        drawer.show(state["drawing"])
        place = owner.where()
        if not self._trail or self._trail[-1] != place:
            self._trail.append(place)
        drawer.path("/world/trail", self._trail, (30, 30, 30), 0.004)
        drawer.points("/world/created", owner.marks(), (200, 30, 200))
        agents = ", ".join(f"{n} {k}" for n, k in state["agents"].items())
        self.figures.content = (f"**{state['id']}** — step {state['step']}, {state['mode']}"
                                f"{' (paused)' if state['paused'] else ''}  \n{state['caption']}  \nagents: {agents}")

    def _loop(self) -> None:
        last_step = None
        while not self._stop.wait(1.0 / REFRESH_HZ):
            owner = self._owner()
            if owner is None:
                continue
            try:
                state = owner.live_state()
                moment = (state["id"], state["step"], state.get("time_s"))
                if moment != last_step or self._kind != state["kind"]:
                    with self._lock:
                        self._draw(owner, state)
                    last_step = moment
                elif self.agents_panel.changed.is_set():  # the world is still, the panel's controls moved
                    self.agents_panel.changed.clear()
                    with self._lock:
                        self.agents_panel.update(owner)
            except Exception:  # never let the refresh thread die; say what went wrong
                log.exception("could not draw world %s", self._selected)
                last_step = None

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.server.stop()
