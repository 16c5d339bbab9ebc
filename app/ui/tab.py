"""One browser tab of the viser UI: its own world, its own panel, its own scene.

Every tab picks its world by itself (one tab choosing the car leaves another on the rover). The panel is
in tabs of its own:

- **Teach**: the world, its figures (who tutors, whether it waits for its tutor, whether ALEX does not
  know what to do), autonomy, pause, speed and reset (following the server: a change made elsewhere,
  on a drive page or over REST, shows here), the drive page (``/static/drive.html``, in an iframe: viser's
  ``add_html`` runs no script, an iframe does, and ``allow="gamepad"`` lets it read a gamepad), and the
  episodes: their list, *discard* (the learners rebuilt from the rest) and *forget* (fresh learners).
- **Agents** and **Policy map**: :mod:`app.ui.agents`.
- **Charts**: :func:`app.ui.plots.teaching_chart` (episode by episode, then minute by minute).
- **Worlds**: every world; a new one of any kind, deleting the one shown (asked twice), and exporting its
  record as a Minari dataset.

The scene shows the world as its kind declares it (:mod:`app.ui.scene`: the arena from above, the car on
its hill and the pendulum from the side), with its recent trail and a mark where each Context agent was
created (both kept with the world: a page opened anew or a server restarted finds them again), the camera
fitted to it. Every change goes through the worlds' owners.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from typing import Any, Protocol
from urllib.parse import quote

import viser

from ..kinds import FIRST, KINDS, WORLDS
from ..ownership.owner import WorldOwner
from ..datasets import DatasetError
from ..ownership.registry import Registry, TooManyWorlds
from ..ownership.views import Views
from .agents import AgentsPanel
from .plots import TeachingChart, teaching_chart
from .scene import SIZE, SceneDrawer

log = logging.getLogger(__name__)


class Host(Protocol):
    """What a tab needs of the UI it is part of (:class:`app.ui.server.TeachingUI` is one): the worlds,
    the lock its tabs are drawn under, where the API is (for the drive page's frame), and the viser server."""

    registry: Registry
    lock: Any
    api_host: str
    api_port: int
    token: str | None
    server: viser.ViserServer
    views: Views

#: The speed slider's range, within what a world takes (:attr:`WorldOwner.MIN_RATE`, ``MAX_RATE``).
SPEED = (max(0.5, WorldOwner.MIN_RATE), min(60.0, WorldOwner.MAX_RATE))
PANEL_HZ = 3.0  # the inspector and the policy map
#: The Teach tab's figures (step, caption, agents, who tutors): text changing 20 times a second cannot be
#: read, and every change is a layout and a paint of the panel.
FIGURES_HZ = 4.0
CHART_S = 2.0  # the charts and the episodes
#: How long after the camera is placed the drive page's frame is put in (see :meth:`Tab.select`).
FRAME_AFTER_S = 0.2
#: After a new world's scene: its charts at once (the Charts tab may be the one open), the inspector and
#: the policy map later. Each Plotly figure holds a browser without a GPU for a few hundred milliseconds;
#: one after the other, every view has the new world within a second (``bench/ui_switch.py``).
CHART_AFTER_S = 0.0
PANELS_AFTER_S = 0.6
NONE = "(none)"


def known(camera: Any, name: str) -> float | None:
    """A client camera's ``aspect`` (its canvas's width over height) or ``fov``, or ``None`` before the
    browser said it (viser's handle asserts it has heard from the client)."""
    try:
        value = float(getattr(camera, name))
    except (AssertionError, AttributeError, ZeroDivisionError, TypeError):
        return None
    return value if math.isfinite(value) and value > 0 else None


class Heavy:
    """A tab's heavy panels (the inspector, the policy map, the charts and the episodes), worked out in a
    thread of their own. The refresh thread only asks for them (the latest ask of each kind replaces an
    older one still waiting) and goes on drawing the scene and following the chosen world: with a taught
    rover (hundreds of agents, a thousand marks) one update of them took seconds, the refresh thread held
    the UI's lock meanwhile, and a world chosen in the selector waited behind them (9 of 12 choices not
    followed within 15 s). Each job checks, before it shows anything, that the tab still shows its world."""

    def __init__(self, name: str) -> None:
        self._jobs: dict[str, Any] = {}
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def ask(self, kind: str, job: Any) -> None:
        with self._cv:
            self._jobs[kind] = job
            self._cv.notify()

    def _loop(self) -> None:
        while True:
            with self._cv:
                while not self._jobs and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                kind = next(iter(self._jobs))
                job = self._jobs.pop(kind)
            try:
                job()
            except Exception:  # a panel that cannot be drawn must not end the others'; say why
                log.exception("could not draw the %s", kind)

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify()


class Tab:
    """The panel and scene of one browser tab (``gui``, ``scene``: a client's; or the server's, for all)."""

    def __init__(self, ui: Host, gui: viser.GuiApi, scene: viser.SceneApi, camera: Any = None) -> None:
        self.ui = ui
        #: The viser client it is drawn for (``None``: the server's own handles, every client's).
        self.client_id: int | None = None
        self.registry = ui.registry
        self.gui, self.scene, self.camera = gui, scene, camera
        self.selected: str | None = None
        self.kind: str | None = None
        self.drawer: SceneDrawer | None = None
        self._panel_at = self._chart_at = 0.0
        self._last_moment: Any = None
        #: Set on the refresh thread while it puts the server's values in the controls: their callbacks
        #: (called by viser on any assignment) then do nothing. And when a person last moved each control:
        #: for a moment, the control is theirs and the server's older value is not put back in it.
        self._following = threading.local()
        self._touched: dict[str, float] = {}
        #: The drive page's frame, made once (the first world shown) and then told each world chosen
        #: through this tab's view: see :meth:`select`.
        self.view = ui.views.open()
        self._charts = TeachingChart()
        self._frame: str | None = None
        self._frame_at = 0.0
        self._figures_at = 0.0
        self._drawn_world: str | None = None
        self._fitted_aspect: float | None = None
        self.heavy = Heavy(f"alex-ui-panels-{self.view[:6]}")
        if camera is not None and hasattr(camera, "on_update"):
            camera.on_update(self._camera_moved)
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.main_panel.dock_right()  # the panel beside the scene, not over it: the scene fills the rest
        gui.main_panel.set_width(640)  # room for legible plots
        self._build()
        self.refresh_worlds()

    # -- the panel --------------------------------------------------------------------------------------

    def _build(self) -> None:
        gui = self.gui
        # Above the tabs: every tab of the panel shows this world, and it can be changed from any of them.
        self.selector = gui.add_dropdown("World", (NONE,), initial_value=NONE)
        tabs = gui.add_tab_group()
        teach, agents, policy, charts, worlds = (tabs.add_tab(t) for t in
                                                 ("Teach", "Agents", "Policy map", "Charts", "Worlds"))
        with teach:
            self.figures = gui.add_markdown("")
            self.autonomy = gui.add_checkbox("Autonomy", False, hint="on: ALEX drives, and holding a control corrects it")
            self.pause = gui.add_checkbox("Pause", False, hint="a pause ends the episode")
            self.speed = gui.add_slider("Decisions / s", *SPEED, 0.5, SPEED[0])
            self.reset = gui.add_button("Reset", hint="the world at its start (a new episode); the learners keep "
                                                      "what they learned")
            self.drive = gui.add_html("")
            with gui.add_folder("Episodes"):
                self.episodes = gui.add_markdown("")
                self.episode = gui.add_number("Episode", 0, min=0, step=1)
                self.discard = gui.add_button("Discard episode", hint="remove it from the record; the learners are "
                                                                      "rebuilt from the rest", color="red")
                self.forget = gui.add_button("Forget everything learned", hint="fresh learners; the record stays "
                                                                               "(a replay brings it back)")
                self.replay = gui.add_button("Replay the record", hint="fresh learners taught the whole record again")
                self.said = gui.add_markdown("")
        self.agents_panel = AgentsPanel(gui, agents, policy)
        with charts:
            self.chart = gui.add_plotly(teaching_chart([], ()), aspect=1.0)
        with worlds:
            self.world_list = gui.add_markdown("")
            self.new_kind = gui.add_dropdown("Kind", KINDS, initial_value=FIRST)
            self.new_realtime = gui.add_checkbox("Real time", True)
            # Only where the server has a broker (alex-server --broker): its learners as alex-device processes.
            self.new_devices = gui.add_checkbox("Learners on devices (MQTT)", False, disabled=self.registry.broker is None,
                                                hint="each learner an alex-device process on the server's broker")
            self.create = gui.add_button("New world")
            self.delete = gui.add_button("Delete this world", color="red")
            with gui.add_folder("Export as dataset"):
                self.dataset_id = gui.add_text("Dataset id", "", hint="Minari's (namespace/)name-v(version), under "
                                               "the server's MINARI_DATASETS_PATH; empty: alex/<world>-v0")
                self.export = gui.add_button("Export as dataset", hint="the shown world's recorded episodes as a "
                                             "Minari dataset (alex-dataset teach takes it back)")
                self.exported = gui.add_markdown("")

        self.selector.on_update(lambda _: self.select(self.selector.value))
        self.autonomy.on_update(self._moved("autonomy", lambda o: o.set_mode(
            "autonomy" if self.autonomy.value else "demonstration")))
        self.pause.on_update(self._moved("pause", lambda o: o.set_paused(self.pause.value)))
        self.speed.on_update(self._moved("speed", lambda o: o.set_rate(float(self.speed.value))))
        self.reset.on_click(lambda _: self._command(lambda o: o.reset()))
        self.discard.on_click(lambda _: self._command(lambda o: o.discard(int(self.episode.value)),
                                                      said=f"episode {int(self.episode.value)} discarded"))
        self.forget.on_click(lambda _: self._command(lambda o: o.forget(), said="the learners start afresh"))
        self.replay.on_click(lambda _: self._command(lambda o: o.replay(), said="the record replayed"))
        self.create.on_click(lambda _: self._create())
        self.delete.on_click(lambda _: self._ask_delete())
        self.export.on_click(lambda _: self._export())

    def _moved(self, name: str, fn: Any) -> Any:
        def moved(_: Any) -> None:
            if getattr(self._following, "on", False):
                return
            self._touched[name] = time.monotonic()
            self._command(fn)

        return moved

    def _owner(self) -> WorldOwner | None:
        if self.selected is None:
            return None
        try:
            return self.registry.get(self.selected)
        except KeyError:
            return None

    def _command(self, fn: Any, said: str = "") -> None:
        owner = self._owner()
        if owner is None:
            return
        try:
            fn(owner)
        except (ValueError, KeyError) as e:
            self.said.content = f"**refused:** {html.escape(str(e.args[0] if e.args else e))}"
            return
        self.said.content = said
        self._chart_at = 0.0  # the episodes and charts now

    def _create(self) -> None:
        try:
            owner = self.registry.create(self.new_kind.value, realtime=bool(self.new_realtime.value),
                                         devices=bool(self.new_devices.value))
        except (ValueError, TooManyWorlds, ConnectionError, TimeoutError) as e:
            self.world_list.content += f"\n\n**refused:** {html.escape(str(e))}"
            return
        self.select(owner.world.id)

    def _export(self) -> None:
        """The shown world's record as a Minari dataset; what was written, or why nothing was, said below."""
        owner = self._owner()
        if owner is None:
            return
        dataset_id = self.dataset_id.value.strip() or f"alex/{owner.world.id}-v0"
        try:
            out = owner.export_dataset(dataset_id)
        except (DatasetError, KeyError) as e:
            self.exported.content = f"**refused:** {html.escape(str(e.args[0] if e.args else e))}"
            return
        self.exported.content = (f"**{html.escape(out.dataset_id)}**: {out.episodes} episodes, {out.steps} steps, "
                                 f"in `{html.escape(out.path)}`")

    def _ask_delete(self) -> None:
        owner = self._owner()
        if owner is None:
            return
        world_id = owner.world.id
        with self.gui.add_modal(f"Delete {world_id}?") as modal:
            self.gui.add_markdown("Its learners and its whole record go for good.")
            yes = self.gui.add_button(f"Delete {world_id}", color="red")
            no = self.gui.add_button("Keep it")

            def delete(_: Any) -> None:
                modal.close()
                try:
                    self.registry.delete(world_id)
                except KeyError:
                    pass

            yes.on_click(delete)
            no.on_click(lambda _: modal.close())

    def refresh_worlds(self) -> None:
        """The selector and the list follow the worlds as they come and go (this tab's choice is kept)."""
        worlds = self.registry.summary()
        rows = [f"- **{w['id']}** ({w['kind'].replace('_', ' ')}{', real time' if w['realtime'] else ''}"
                f"{', learners on devices' if w.get('devices') else ''})" for w in worlds]
        self.world_list.content = "### Worlds\n" + ("\n".join(rows) if rows else "_none yet_")
        ids = tuple(w["id"] for w in worlds) or (NONE,)
        keep = self.selected if self.selected in ids else None
        if keep is None and worlds:  # the kind a newcomer meets first (app.kinds.FIRST), a real-time one first
            keep = min(worlds, key=lambda w: (w["kind"] != FIRST, not w["realtime"]))["id"]
        keep = keep or ids[0]
        self.selector.options = ids
        self.selector.value = keep
        if self.selected != keep or keep == NONE:
            self.select(keep)

    def select(self, world_id: str) -> None:
        with self.ui.lock:
            self.selected = None if world_id == NONE else world_id
            self.kind = None  # the next refresh rebuilds the scene and the panel for this world
        self.ui.views.show(self.view, self.selected)  # the drive page in the frame follows at once
        owner = self._owner()
        if owner is None:
            self.drive.content = ""
            self._frame = None
            return
        self._follow(owner.state())
        if self.drive.content or self._frame is not None:
            return  # the frame is there (or about to be): it moves to the world itself, told by the view
        # One frame for the tab's life: a new page per world took seconds to load without a GPU, and the
        # keys meanwhile drove the world it was made for. It listens to the tab's view instead.
        src = (f"http://{self.ui.api_host}:{self.ui.api_port}/static/drive.html?world={quote(world_id)}"
               f"&view={quote(self.view)}&embedded=1")
        if self.ui.token:  # the frame's page calls the API; only connections the guard let in receive it
            src += f"&token={quote(self.ui.token)}"
        # Put in the panel by a refresh, a moment after the world's scene is built and its camera placed:
        # a frame loading while the client moved its camera was aborted (Chromium: ERR_ABORTED, a dead page).
        self._frame = (f'<iframe src="{html.escape(src)}" allow="gamepad" title="drive" '
                       'style="width:100%;height:900px;border:0"></iframe>')

    def close(self) -> None:
        """The tab is gone: its view closes (the drive page in its frame is told), its panels' thread ends."""
        self.ui.views.close(self.view)
        self.heavy.close()

    def shows(self, world_id: str) -> bool:
        """Whether the tab still shows ``world_id`` (what a heavy panel's job checks before it shows anything)."""
        return self.selected == world_id and self.kind is not None

    #: How long a control a person moved is left alone by :meth:`_follow`.
    TOUCHED_S = 1.0

    def _follow(self, state: dict[str, Any]) -> None:
        """The panel's controls as the server has them (changed from anywhere: a drive page, REST)."""
        now = time.monotonic()
        speed = float(min(max(state["rate"], SPEED[0]), SPEED[1]))
        self._following.on = True
        try:
            for name, handle, value in (("autonomy", self.autonomy, state["mode"] == "autonomy"),
                                        ("pause", self.pause, bool(state["paused"])), ("speed", self.speed, speed)):
                if handle.value != value and now - self._touched.get(name, -1e9) >= self.TOUCHED_S:
                    handle.value = value
        finally:
            self._following.on = False

    # -- the scene --------------------------------------------------------------------------------------

    def _fit_camera(self, kind: str) -> None:
        """The camera square on the world's drawing, close enough for it to fill the view (all of it: the
        camera's aspect is the canvas's, left of the panel, once the browser has told it)."""
        x0, y0, x1, y1 = WORLDS[kind].view.bounds
        scale = SIZE / max(x1 - x0, y1 - y0)
        w, h = (x1 - x0) * scale, (y1 - y0) * scale
        camera = self.camera if self.camera is not None else self.ui.server.initial_camera
        fov = known(camera, "fov") or math.radians(50)
        aspect = known(camera, "aspect")
        self._fitted_aspect = aspect
        distance = 1.08 * max(h / 2, w / 2 / (aspect or 1.5)) / math.tan(fov / 2)
        setattr(camera, "up_direction" if hasattr(camera, "up_direction") else "up", (0.0, 1.0, 0.0))
        camera.position = (w / 2, h / 2, distance)  # then where it looks (a client's camera moves its look_at along)
        camera.look_at = (w / 2, h / 2, 0.0)

    def _camera_moved(self, camera: Any) -> None:
        """A client's camera reported (its first report, a move, a resize of its canvas): framed again when its
        aspect is other than the one the world was framed for. The first framing came before the browser
        told the canvas's size, for a wide one, and missed half of the car's hill."""
        aspect = known(camera, "aspect")
        if aspect is None or self.kind is None:
            return
        if self._fitted_aspect is None or abs(aspect - self._fitted_aspect) > 0.02 * self._fitted_aspect:
            with self.ui.lock:
                if self.kind is not None:
                    self._fit_camera(self.kind)

    def _draw(self, owner: WorldOwner, state: dict[str, Any]) -> None:
        fresh = self.kind != state["kind"] or state["id"] != self._drawn_world
        self._drawn_world = state["id"]
        if self.kind != state["kind"]:
            self.drawer = SceneDrawer(self.scene, WORLDS[state["kind"]].view)
            self.kind = state["kind"]
            self._fit_camera(self.kind)
            now = time.monotonic()
            self._frame_at = now + FRAME_AFTER_S
            self.agents_panel.world_changed(owner)
            # The charts, then the inspector and the policy map, a moment after the scene and the caption:
            # a Plotly figure is the heaviest thing a browser draws, and sent with them it held them back.
            self._panel_at = now - 1.0 / PANEL_HZ + PANELS_AFTER_S
            self._chart_at = now - CHART_S + CHART_AFTER_S
        drawer = self.drawer
        assert drawer is not None
        drawer.show(state["drawing"])
        drawer.path("/world/trail", owner.trail(), (30, 30, 30), 0.004)
        drawer.points("/world/created", owner.marks(), (200, 30, 200))
        self._show_figures(state, fresh)

    def _show_figures(self, state: dict[str, Any], fresh: bool = False) -> None:
        """The Teach tab's figures, at most :data:`FIGURES_HZ` times a second (at once for a new world); the
        latest state always shows in the end (each refresh calls this)."""
        text = self._figures_text(state)
        now = time.monotonic()
        if text != self.figures.content and (fresh or now - self._figures_at >= 1.0 / FIGURES_HZ):
            self._figures_at = now
            self.figures.content = text

    def _figures_text(self, state: dict[str, Any]) -> str:
        agents = ", ".join(f"{n} {k}" for n, k in state["agents"].items())
        return f"**{state['id']}**: step {state['step']}, {state['caption']}  \nagents: {agents}  \n{self._tutoring(state)}"

    @staticmethod
    def _tutoring(state: dict[str, Any]) -> str:
        t = state.get("tutor")
        lines = [f"tutored by **{t['by']}** ({t['source'] or 'input'}{'' if t['holding'] else ', hands off'})"
                 if t else "nobody is tutoring"]
        if state.get("waiting"):
            lines.append("**waiting for the tutor**: hold a control to demonstrate, or switch autonomy on")
        if state["mode"] == "autonomy" and state.get("unsure"):
            lines.append(f"**ALEX does not know what to do here** ({', '.join(state['unsure'])}): show it")
        if state.get("paused_after_restart"):
            lines.append("**paused after restart** (it was left in autonomy): untick *Pause* to go on")
        elif state["paused"]:
            lines.append("paused")
        d = state.get("devices")
        if d:
            online = ", ".join(f"{n} {'online' if up else '**offline**'}" for n, up in d["online"].items())
            late = ", ".join(f"{n} {k}" for n, k in d["late"].items())
            lines.append(f"devices on {d['broker']}{'' if d['connected'] else ' (**not connected**)'}: {online}; "
                         f"late decisions {late}")
        return "  \n".join(lines)

    def _episodes(self, owner: WorldOwner) -> list[dict[str, Any]]:
        """The Episodes folder's table; the episodes, for the charts."""
        episodes = owner.episodes()
        tallies = sorted({k for e in episodes for k in e["tally"]})
        head = "| episode | decisions | s | demonstrated | corrected |" + "".join(f" {k} |" for k in tallies)
        rows = [head, "|" + "---:|" * (5 + len(tallies))]
        for e in episodes[-12:]:
            seconds = "" if e["seconds"] is None else f"{e['seconds']:.0f}"
            mark = " (now)" if e["current"] else ""
            rows.append(f"| {e['episode']}{mark} | {e['steps']} | {seconds} | {e['demonstrated']} | {e['corrected']} |"
                        + "".join(f" {e['tally'].get(k, 0)} |" for k in tallies))
        self.episodes.content = "\n".join(rows) if episodes else "_nothing recorded yet_"
        return episodes

    def refresh(self) -> None:
        """Called by the UI's refresh thread: the scene when the world moved, the panels now and then."""
        owner = self._owner()
        if owner is None:
            return
        state = owner.live_state()
        moment = (state["id"], state["step"], state.get("time_s"), state["waiting"], str(state.get("tutor")))
        now = time.monotonic()
        with self.ui.lock:
            if moment != self._last_moment or self.kind != state["kind"]:
                self._draw(owner, state)
                self._last_moment = moment
            else:
                self._show_figures(state)
            self._follow(state)
            world_id = state["id"]
            if now - self._panel_at >= 1.0 / PANEL_HZ or self.agents_panel.changed.is_set():
                self._panel_at = now
                self.agents_panel.changed.clear()
                self.heavy.ask("agents", lambda: self.agents_panel.update(owner, lambda: self.shows(world_id)))
            if now - self._chart_at >= CHART_S:
                self._chart_at = now
                self.heavy.ask("charts", lambda: self._show_charts(owner, world_id))
            elif self._frame is not None and now >= self._frame_at:  # the drive page, after the camera (select)
                if self.drive.content != self._frame:
                    self.drive.content = self._frame
                self._frame = None

    def _show_charts(self, owner: WorldOwner, world_id: str) -> None:
        """The episodes and the charts of ``world_id`` (in the tab's panels thread), unless the tab has
        moved on to another world meanwhile."""
        if not self.shows(world_id):
            return
        episodes = self._episodes(owner)
        figure = self._charts.figure(owner.history_rows(), owner.world.learner_names, owner.world.id, episodes)
        if self.shows(world_id):
            self.chart.figure = figure
