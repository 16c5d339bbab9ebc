"""The viser teaching UI: pick a world, drive it, toggle autonomy, watch it.

The panel holds the world selector, the mode (autonomy on or off), pause, reset and the simulation
speed, the world's figures (step, boxes, time, each learner's agent count), and the drive page
(``/static/drive.html``) in an iframe: viser's ``add_html`` runs no script, an iframe does, and
``allow="gamepad"`` lets the page read a gamepad. The 3-D scene shows the arena from above (walls, blue
area, green box, the rover with its whiskers and the camera's field of view, its recent trail, a mark
where each Context agent was created) or the Mountain Car's track with the car.

viser calls the callbacks from its own threads, and a refresh thread redraws the scene: both only go
through the worlds' owners (:mod:`app.owner`), never to a learner directly.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from collections import deque
from typing import Any
from urllib.parse import quote

import numpy as np
import viser

from sim.arena import Arena
from sim.mountain_car import MountainCar

from .owner import RATES, WorldOwner
from .registry import Registry
from .ui_agents import AgentsPanel
from .ui_guard import UIGuard, UnguardedUI

log = logging.getLogger(__name__)
REFRESH_HZ = 20.0
#: The speed slider's range, within what a world takes (:attr:`WorldOwner.MIN_RATE`, ``MAX_RATE``): the
#: useful speeds to watch a world by.
SPEED = (max(0.5, WorldOwner.MIN_RATE), min(60.0, WorldOwner.MAX_RATE))
PANEL_HZ = 3.0  # the inspector and the policy map
TRAIL = 400


def yaw(heading: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a rotation by ``heading`` about the vertical axis."""
    return (math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2))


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
        self.speed = gui.add_slider("Decisions / s", *SPEED, 0.5, RATES["arena"])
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
        if keep is None:
            arenas = sorted((w for w in worlds if w["kind"] == "arena"), key=lambda w: not w["realtime"])
            keep = arenas[0]["id"] if arenas else ids[0]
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

    def _build_arena(self) -> None:
        scene = self.server.scene
        scene.reset()
        s = Arena.SIZE
        scene.add_box("/arena/floor", (238, 238, 232), (s, s, 0.01), position=(s / 2, s / 2, -0.005))
        for name, dims, pos in (("south", (s, 0.02, 0.06), (s / 2, -0.01, 0.03)),
                                ("north", (s, 0.02, 0.06), (s / 2, s + 0.01, 0.03)),
                                ("west", (0.02, s, 0.06), (-0.01, s / 2, 0.03)),
                                ("east", (0.02, s, 0.06), (s + 0.01, s / 2, 0.03))):
            scene.add_box(f"/arena/wall/{name}", (120, 120, 120), dims, position=pos)
        x0, y0, x1, y1 = Arena.BLUE
        scene.add_box("/arena/blue", (60, 110, 220), (x1 - x0, y1 - y0, 0.004),
                      position=((x0 + x1) / 2, (y0 + y1) / 2, 0.002))
        b = Arena.BOX_SIZE
        self.box = scene.add_box("/arena/box", (40, 170, 60), (b, b, b), position=(1.0, 1.0, b / 2))
        self.rover = scene.add_frame("/arena/rover", show_axes=False)
        L, W = Arena.ROVER_LENGTH, Arena.ROVER_WIDTH
        scene.add_box("/arena/rover/chassis", (200, 80, 40), (L, W, 0.05), position=(0.0, 0.0, 0.03))
        tip = L / 2 + Arena.WHISKER_LENGTH
        whiskers = np.array([[[L / 2, side * W / 2, 0.02], [tip, side * (W / 2 + Arena.WHISKER_FLARE), 0.02]]
                             for side in (-1, 1)])
        scene.add_line_segments("/arena/rover/whiskers", whiskers, (40, 40, 40), thickness=0.006)
        scene.add_line_segments("/arena/rover/heading", np.array([[[0, 0, 0.06], [0.12, 0, 0.06]]]), (220, 30, 30),
                                thickness=0.01)
        r = 0.35  # the camera sees the half-plane in front; drawn as a half-disc of this radius
        arc = [(r * math.cos(a), r * math.sin(a)) for a in np.linspace(-math.pi / 2, math.pi / 2, 19)]
        fov = [[[0, 0, 0.01], [arc[0][0], arc[0][1], 0.01]], [[0, 0, 0.01], [arc[-1][0], arc[-1][1], 0.01]]]
        fov += [[[p[0], p[1], 0.01], [q[0], q[1], 0.01]] for p, q in zip(arc, arc[1:])]
        scene.add_line_segments("/arena/rover/field_of_view", np.array(fov), (250, 190, 40), thickness=0.004)
        self.trail = None
        self.marks = None

    def _build_car(self) -> None:
        scene = self.server.scene
        scene.reset()
        xs = np.linspace(MountainCar.min_position, MountainCar.max_position, 120)
        track = np.stack([xs, np.zeros_like(xs), [MountainCar.height(x) for x in xs]], axis=1)
        scene.add_spline_catmull_rom("/car/track", track, color=(60, 60, 60), thickness=0.01)
        g = MountainCar.goal_position
        h = MountainCar.height(g)
        scene.add_line_segments("/car/goal", np.array([[[g, 0, h], [g, 0, h + 0.2]]]), (40, 170, 60), thickness=0.01)
        self.car = scene.add_icosphere("/car/car", 0.04, (200, 80, 40))
        self.marks = None

    def _draw(self, owner: WorldOwner, state: dict[str, Any]) -> None:
        if self._kind != state["kind"]:
            self._build_arena() if state["kind"] == "arena" else self._build_car()
            self._kind = state["kind"]
            self.agents_panel.world_changed(owner)
        now = time.monotonic()
        if now - self._panel_at >= 1.0 / PANEL_HZ:
            self._panel_at = now
            self.agents_panel.update(owner)
        marks = owner.marks()
        if state["kind"] == "arena":
            rv, bx = state["rover"], state["box"]
            self.rover.position = (rv["x"], rv["y"], 0.0)
            self.rover.wxyz = yaw(rv["heading"])
            self.box.position = (bx["x"], bx["y"], Arena.BOX_SIZE / 2)
            if not self._trail or self._trail[-1] != (rv["x"], rv["y"]):
                self._trail.append((rv["x"], rv["y"]))
            if len(self._trail) >= 2:
                pts = np.array(self._trail)
                segs = np.stack([np.c_[pts[:-1], np.full(len(pts) - 1, 0.005)],
                                 np.c_[pts[1:], np.full(len(pts) - 1, 0.005)]], axis=1)
                self.trail = self.server.scene.add_line_segments("/arena/trail", segs, (30, 30, 30), thickness=0.004)
            if marks:
                m = np.array(marks)
                self.marks = self.server.scene.add_point_cloud("/arena/created", np.c_[m, np.full(len(m), 0.01)],
                                                               (200, 30, 200), point_size=0.02, point_shape="circle")
        else:
            p = state["position"]
            self.car.position = (p, 0.0, MountainCar.height(p) + 0.04)
            if marks:
                m = np.array(marks)
                self.marks = self.server.scene.add_point_cloud(
                    "/car/created", np.c_[m[:, 0], np.full(len(m), -0.02), m[:, 1]], (200, 30, 200), point_size=0.02,
                    point_shape="circle")
        agents = ", ".join(f"{n} {k}" for n, k in state["agents"].items())
        what = (f"boxes **{state['boxes']}**, time {state['time_s']:.1f} s" if state["kind"] == "arena"
                else f"position {state['position']:.3f}, velocity {state['velocity']:.4f}"
                     + (" — **goal** (reset to go on)" if state["done"] else ""))
        self.figures.content = (f"**{state['id']}** — step {state['step']}, {state['mode']}"
                                f"{' (paused)' if state['paused'] else ''}  \n{what}  \nagents: {agents}")

    def _loop(self) -> None:
        last_step = None
        while not self._stop.wait(1.0 / REFRESH_HZ):
            owner = self._owner()
            if owner is None:
                continue
            try:
                state = owner.state()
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
