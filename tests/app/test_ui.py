"""The viser UI goes through the worlds' owners: its controls change the world, its scene follows it.

Each browser tab has a :class:`app.ui.tab.Tab` of its own; here tabs are opened on the server's own
handles (there is no browser: ``tests/browser/test_viser_ui.py`` has the real tabs).
"""

from __future__ import annotations

import pytest

pytest.importorskip("viser")

from app.kinds import FIRST, WORLDS  # noqa: E402
from app.ownership.registry import Registry  # noqa: E402
from app.ui import TeachingUI  # noqa: E402
from tests.net import free_port  # noqa: E402
from tests.net import wait_until as wait_for  # noqa: E402


@pytest.fixture
def server():
    registry = Registry(store=None)
    registry.create("mountain_car", seed=0)
    registry.create("arena", seed=0)
    server = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    yield server
    server.stop()


@pytest.fixture
def ui(server):
    """One tab, on the rover."""
    tab = server.open_tab(server.server.gui, server.server.scene)
    tab.selector.value = "arena-2"
    return tab


def test_a_new_tab_shows_the_mountain_car_first():
    """Chosen on purpose (``app.kinds.FIRST``: one learner, three buttons), not by the order of the list;
    the new-world form offers the same kind."""
    registry = Registry(store=None)
    registry.create("arena", seed=0, realtime=True)
    registry.create("mountain_car", seed=0, realtime=False)
    registry.create("mountain_car", seed=0, realtime=True)
    ui = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    try:
        tab = ui.open_tab(ui.server.gui, ui.server.scene)
        assert tab.selector.value == "mountain-car-3" and tab.new_kind.value == FIRST == "mountain_car"
        assert wait_for(lambda: tab.kind == "mountain_car")
    finally:
        ui.stop()
        registry.stop()


def test_lists_the_worlds_and_shows_the_one_chosen(ui):
    assert "mountain-car-1" in ui.world_list.content and "arena-2" in ui.world_list.content
    assert ui.selector.value == "arena-2"
    assert wait_for(lambda: ui.kind == "arena" and "arena-2" in ui.figures.content)
    # The drive page's frame comes a moment after the scene (app.ui.tab.FRAME_AFTER_S), made for the first
    # world the tab showed and listening to the tab's view, which shows the world chosen since.
    assert wait_for(lambda: 'allow="gamepad"' in ui.drive.content and "world=mountain-car-1" in ui.drive.content)
    assert "embedded=1" in ui.drive.content and f"view={ui.view}" in ui.drive.content
    assert ui.ui.views.world(ui.view) == "arena-2"


def test_the_drive_page_is_one_frame_that_follows_the_view_and_goes_with_the_tab(server):
    """A frame per world chosen took seconds to load in a browser without a GPU, the keys meanwhile on
    the world left: the frame stays and is told each world through the tab's view."""
    tab = server.open_tab(server.server.gui, server.server.scene)
    assert wait_for(lambda: "drive.html" in tab.drive.content)
    frame = tab.drive.content
    for world, kind in (("arena-2", "arena"), ("mountain-car-1", "mountain_car"), ("arena-2", "arena")):
        tab.selector.value = world
        assert wait_for(lambda kind=kind: tab.kind == kind)
        assert server.views.world(tab.view) == world and tab.drive.content == frame
    tab.close()
    assert not server.views.is_open(tab.view)


def centre(ui, node: str) -> tuple[float, float]:
    """Where a polygon of the scene is: its vertices' mean, in the world's own units."""
    vertices = ui.drawer.handles[node].vertices
    (x0, y0), k = ui.drawer.origin, ui.drawer.scale
    return float(vertices[:, 0].mean()) / k + x0, float(vertices[:, 1].mean()) / k + y0


def test_the_scene_follows_the_world(ui):
    owner = ui.registry.get("arena-2")
    assert wait_for(lambda: ui.kind == "arena")
    owner.step(8, {"left": 100.0, "right": 100.0})
    x, y = owner.state()["rover"]["x"], owner.state()["rover"]["y"]
    rover = "/world/moving/2"  # the arena's drawing: field of view, box, rover, ...
    assert wait_for(lambda: max(abs(a - b) for a, b in zip(centre(ui, rover), (x, y))) < 1e-5)
    assert wait_for(lambda: "/world/created" in ui.drawer.handles)  # the agents created by that demonstration


def test_a_moving_shape_keeps_its_node_and_an_unchanged_one_is_not_sent_again(ui):
    """Each refresh gives a node only what changed: a shape that moved gets its new points (its node
    kept), one that did not is left alone, and the trail and the creation marks likewise; making every
    node anew 20 times a second kept a browser without a GPU seconds behind (switching worlds took 8 s)."""
    owner = ui.registry.get("arena-2")
    assert wait_for(lambda: ui.kind == "arena" and "/world/moving/2" in ui.drawer.handles)
    # Ahead until the trail is drawn (two places seen by the tab: its first refresh of the arena may come
    # after the first steps).
    assert any(owner.step(1, {"left": 100.0, "right": 100.0}) and
               wait_for(lambda: "/world/trail" in ui.drawer.handles and "/world/created" in ui.drawer.handles, 0.5)
               for _ in range(10))
    nodes = dict(ui.drawer.handles)
    where = lambda: (owner.state()["rover"]["x"], owner.state()["rover"]["y"])  # noqa: E731
    before = where()
    owner.step(4, {"left": 100.0, "right": 100.0})  # the rover moves ahead
    assert where() != before
    assert wait_for(lambda: max(abs(a - b) for a, b in zip(centre(ui, "/world/moving/2"), where())) < 1e-5)
    assert ui.drawer.handles["/world/moving/2"] is nodes["/world/moving/2"]  # the rover's node, moved
    assert ui.drawer.handles["/world/trail"] is nodes["/world/trail"]  # the trail's, longer
    kept = [n for n in nodes if n.startswith("/world/scenery/")]
    assert kept and all(ui.drawer.handles[n] is nodes[n] for n in kept)


def test_the_controls_go_through_the_owner(ui):
    owner = ui.registry.get("arena-2")
    ui.autonomy.value = True
    assert wait_for(lambda: owner.state()["mode"] == "autonomy")
    ui.pause.value = True
    assert wait_for(lambda: owner.state()["paused"])
    ui.speed.value = 10.0
    assert wait_for(lambda: owner.state()["rate"] == 10.0)


def test_switching_to_the_car(ui):
    ui.selector.value = "mountain-car-1"
    assert wait_for(lambda: ui.kind == "mountain_car" and "position" in ui.figures.content)
    ui.registry.get("mountain-car-1").step(5, {"motor": 1})
    p = ui.registry.get("mountain-car-1").state()["position"]
    # The car's body sits on the track over its position (nudged along the slope's normal, so not exactly).
    assert wait_for(lambda: abs(centre(ui, "/world/moving/0")[0] - p) < 0.05)
    assert "/world/moving/0" in ui.drawer.handles and ui.drawer.viewpoint == "side"


def test_the_pendulum_is_drawn_from_its_own_declaration():
    """The third kind has no code of its own in the UI: its scene comes from its module alone."""
    registry = Registry(store=None)
    owner = registry.create("pendulum", seed=0, realtime=False)
    server = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    ui = server.open_tab(server.server.gui, server.server.scene)
    try:
        assert wait_for(lambda: ui.kind == "pendulum" and "from upright" in ui.figures.content)
        owner.step(3, {"torque": 2.0})
        bob = owner.world.where()
        assert wait_for(lambda: max(abs(a - b) for a, b in zip(centre(ui, "/world/moving/1"), bob)) < 1e-3)
        assert wait_for(lambda: "pendulum-1" in ui.drive.content and server.views.world(ui.view) == "pendulum-1")
    finally:
        server.stop()


@pytest.mark.parametrize("kind", sorted(WORLDS))
def test_every_kind_is_made_taught_and_drawn_from_the_panel(ui, kind):
    """A world of each kind made in the Worlds tab is selected, drawn from its declaration, and taught by
    the steps its scripted tutor gives through the owner the panel drives."""
    ui.new_kind.value = kind
    ui.new_realtime.value = False
    ui._create()
    world_id = f"{kind.replace('_', '-')}-3"
    assert wait_for(lambda: ui.selected == world_id and ui.kind == kind)
    owner = ui.registry.get(world_id)
    tutor = WORLDS[kind].scripted_tutor()
    for _ in range(5):
        owner.step(1, tutor(owner.state()["observations"]))
    assert sum(owner.state()["agents"].values()) > 0
    caption = owner.state()["caption"]
    assert wait_for(lambda: caption in ui.figures.content and ui.ui.views.world(ui.view) == world_id)
    assert wait_for(lambda: "/world/moving/0" in ui.drawer.handles)


def taught_car(ui, steps: int):
    """The car selected in the UI and demonstrated ``steps`` steps of the paper's tutor; its owner."""
    ui.selector.value = "mountain-car-1"
    owner = ui.registry.get("mountain-car-1")
    for _ in range(steps):
        v = owner.state()["velocity"]
        owner.step(1, {"motor": -1 if v < 0 else 1})
    return owner


def test_a_policy_map_of_more_agents_than_it_draws_says_how_many_it_shows(ui, monkeypatch):
    """The map draws the most selected agents only (a map of thousands is too slow to draw): it says so."""
    import app.ui.agents

    monkeypatch.setattr(app.ui.agents, "MAX_RECTANGLES", 1)
    owner = taught_car(ui, 60)
    n = owner.state()["agents"]["motor"]
    assert n > 1
    assert wait_for(lambda: f"motor **1 of {n}**" in ui.agents_panel.legend.content)
    assert len(ui.agents_panel.map.figure.layout.shapes) == 1


def test_the_inspector_and_the_policy_map_follow_the_learners(ui):
    owner = taught_car(ui, 60)
    panel = ui.agents_panel
    assert wait_for(lambda: panel.x.value == "position" and panel.y.value == "velocity")
    n = owner.state()["agents"]["motor"]
    assert n > 0
    assert wait_for(lambda: f"{n} agents" in panel.table.content)
    # The map: a rectangle per agent, axes named with their units, a swatch per action named by its label.
    assert wait_for(lambda: len(panel.map.figure.layout.shapes) == n)
    layout = panel.map.figure.layout
    assert layout.xaxis.title.text == "position (m)" and layout.yaxis.title.text == "velocity (m per step)"
    swatches = [t.name for t in panel.map.figure.data if t.name and "(" in t.name]
    assert swatches == ["← left (-1)", "neutral (0)", "right → (1)"]
    now = owner.learner("motor").last_decision
    lit = set(now.valid) | set(now.validable)
    assert wait_for(lambda: sum(s.line.width == 2 for s in panel.map.figure.layout.shapes) == len(lit))
    # The selected agent's ranges: validable, valid and the value now, on each signal's own axis.
    assert wait_for(lambda: panel.ranges.figure.layout.title.text.startswith("agent "))
    names = {t.name for t in panel.ranges.figure.data}
    assert {"validable", "valid", "value now"} <= names
    target = owner.learner("motor").agents[-1].id
    panel.agent_id.value = target
    assert wait_for(lambda: panel.ranges.figure.layout.title.text.startswith(f"agent {target}:"))


def test_an_amounts_colours_are_a_diverging_scale_fixed_per_value(server):
    from app.kinds.arena import ArenaWorld
    from app.ui.plots import action_colour

    wheel = ArenaWorld.controls["left"]
    low, rest, high = (action_colour(wheel, v) for v in (-100, 0, 100))
    assert low != high and rest.replace(" ", "") in ("rgb(247,247,247)", "rgb(248,248,248)")
    assert action_colour(wheel, 40) == action_colour(ArenaWorld.controls["right"], 40)  # both wheels alike


def test_the_inspector_marks_the_agent_acting_with_the_tutor_idle(ui):
    owner = taught_car(ui, 30)
    owner.step(1, {"motor": None})
    acting = owner.learner("motor").last_decision.selected
    assert acting is not None
    panel = ui.agents_panel
    assert wait_for(lambda: f"| {acting} |" in panel.table.content and "**acts**" in panel.table.content)
    row = next(r for r in panel.table.content.splitlines() if r.startswith(f"| {acting} |"))
    assert "**acts**" in row


def test_the_inspector_says_where_the_current_decision_came_from(ui):
    owner = taught_car(ui, 30)
    owner.step(1, {"motor": None})
    decision = owner.learner("motor").last_decision
    panel = ui.agents_panel
    assert wait_for(lambda: panel.table.content.startswith(f"Now: **{decision.source}**"))
    owner.step(1, {"motor": 1})
    assert wait_for(lambda: panel.table.content.startswith("Now: **tutor**, the tutor's action"))


def test_the_decision_line_names_the_agent_or_the_recall():
    from app.ui.agents import decision_line

    assert decision_line({"source": "valid", "selected": 7}) == "Now: **valid**, agent 7, valid here"
    said = decision_line({"source": "guess", "selected": 3})
    assert "nearest demonstrated situation" in said and said.endswith("acted out by agent 3")
    assert decision_line({"source": None}) == "Now: no decision yet"


def test_switching_worlds_removes_nothing_twice(ui, recwarn):
    """Scene nodes went with the scene's reset and were removed again after it: viser warned once per
    node (390 of 399 lines of a server's log)."""
    taught_car(ui, 40)
    ui.registry.get("arena-2").step(20, {"left": 80.0, "right": 40.0})
    for world, kind in (("arena-2", "arena"), ("mountain-car-1", "mountain_car"), ("arena-2", "arena")):
        ui.selector.value = world
        assert wait_for(lambda kind=kind: ui.kind == kind and "/world/created" in ui.drawer.handles)
    removed_twice = [w for w in recwarn if "already removed" in str(w.message)]
    assert not removed_twice, removed_twice[:3]


def test_each_tab_keeps_its_own_world(server):
    first = server.open_tab(server.server.gui, server.server.scene)
    second = server.open_tab(server.server.gui, server.server.scene)
    second.selector.value = "arena-2"
    assert wait_for(lambda: first.kind == "mountain_car")
    assert second.selected == "arena-2" and wait_for(lambda: second.kind == "arena")
    server.registry.create("pendulum", seed=0)  # a new world is listed in both, and changes neither's choice
    assert wait_for(lambda: "pendulum-3" in first.world_list.content and "pendulum-3" in second.world_list.content)
    assert (first.selected, second.selected) == ("mountain-car-1", "arena-2")


def test_the_panel_follows_changes_made_elsewhere(ui):
    owner = ui.registry.get("arena-2")
    assert wait_for(lambda: ui.kind == "arena")
    owner.set_mode("autonomy")  # as a drive page or a REST tutor does
    assert wait_for(lambda: ui.autonomy.value is True)
    owner.set_paused(True)
    assert wait_for(lambda: ui.pause.value is True)
    assert owner.state()["mode"] == "autonomy"  # following did not send the old values back


def test_new_world_discard_forget_and_delete_from_the_panel(ui):
    ui.new_kind.value = "pendulum"
    ui.new_realtime.value = False
    ui._create()
    assert wait_for(lambda: ui.selected == "pendulum-3" and ui.kind == "pendulum")
    owner = ui.registry.get("pendulum-3")
    owner.step(5, {"torque": 1.0})
    assert owner.state()["agents"]["torque"] > 0
    ui._command(lambda o: o.forget(), said="fresh")
    assert owner.state()["agents"]["torque"] == 0
    ui._command(lambda o: o.discard(7))  # no record here (no database): refused, and said so
    assert "refused" in ui.said.content
    ui.registry.delete("pendulum-3")
    assert wait_for(lambda: ui.selected == "mountain-car-1")  # its world gone, the tab shows the first kind


def test_a_device_world_made_in_the_panel_is_shown_like_any_other(broker, tmp_path):
    registry = Registry(store=None, broker=broker.broker(), devices_folder=tmp_path / "devices")
    server = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    try:
        tab = server.open_tab(server.server.gui, server.server.scene)
        assert not tab.new_devices.disabled  # the server has a broker
        tab.new_kind.value, tab.new_realtime.value, tab.new_devices.value = "mountain_car", False, True
        tab._create()
        assert wait_for(lambda: tab.selected == "mountain-car-1" and tab.kind == "mountain_car")
        owner = registry.get("mountain-car-1")
        assert owner.world.devices is not None and (tmp_path / "devices" / "mountain-car-1" / "motor.json").exists()
        for i in range(60):
            owner.step(1, {"motor": 1 if i % 20 < 10 else -1})
        n = owner.state()["agents"]["motor"]
        assert n > 0
        # The device's agents, in the inspector and the map, as for a learner in the server.
        panel = tab.agents_panel
        assert wait_for(lambda: f"{n} agents" in panel.table.content, timeout=15)
        assert wait_for(lambda: len(panel.map.figure.layout.shapes) == n, timeout=15)
        assert wait_for(lambda: "devices on mqtt://127.0.0.1" in tab.figures.content
                        and "motor online" in tab.figures.content)
    finally:
        server.stop()
        registry.stop()


def test_without_a_broker_the_device_choice_is_off():
    registry = Registry(store=None)
    server = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    try:
        assert server.open_tab(server.server.gui, server.server.scene).new_devices.disabled
    finally:
        server.stop()


def test_a_tab_opened_anew_draws_the_trail_and_the_marks_its_world_kept(server):
    """The trail and the creation marks are the world's, not the tab's: a page reloaded finds them."""
    owner = server.registry.get("arena-2")
    owner.step(8, {"left": 100.0, "right": 60.0})
    tab = server.open_tab(server.server.gui, server.server.scene)
    tab.selector.value = "arena-2"
    assert wait_for(lambda: tab.kind == "arena" and "/world/trail" in tab.drawer.handles)
    assert len(tab.drawer.handles["/world/trail"].points) >= 8  # a segment per step at least
    assert wait_for(lambda: "/world/created" in tab.drawer.handles)


def test_a_reset_starts_the_trail_anew_and_keeps_the_marks(server):
    owner = server.registry.get("arena-2")
    owner.step(6, {"left": 100.0, "right": 60.0})
    marks = owner.marks()
    owner.reset()
    assert owner.trail() == [owner.where()] and owner.marks() == marks


def test_the_worlds_tab_exports_the_shown_worlds_record_as_a_dataset(tmp_path, monkeypatch):
    pytest.importorskip("minari")
    from app.store import Store

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    store = Store(str(tmp_path / "t.db"))
    registry = Registry(store=store)
    registry.create("mountain_car", seed=0)
    server = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    try:
        tab = server.open_tab(server.server.gui, server.server.scene)
        assert wait_for(lambda: tab.selected == "mountain-car-1")
        tab._export()
        assert "refused" in tab.exported.content and "no recorded episode" in tab.exported.content
        registry.get("mountain-car-1").step(12, {"motor": 1})
        tab._export()
        assert "alex/mountain-car-1-v0" in tab.exported.content and "12 steps" in tab.exported.content
        assert (tmp_path / "minari" / "alex" / "mountain-car-1-v0").is_dir()
        tab._export()  # the same id again: Minari never overwrites a dataset
        assert "already" in tab.exported.content
    finally:
        server.stop()
        store.close()


def test_a_thousand_creation_marks_are_drawn_one_per_cell_the_denser_the_darker(server):
    """~1,000 marks of a taught rover covered the arena, rover and box included: they are drawn one per
    small cell of the view, darker where more agents were made, under the moving shapes."""
    import numpy as np

    from app.kinds.arena import ArenaWorld
    from app.ui.scene import MARK_CELL, SceneDrawer

    drawer = SceneDrawer(server.server.scene, ArenaWorld.view)
    rng = np.random.default_rng(0)
    places = [(float(x), float(y)) for x, y in rng.normal(1.0, 0.05, (1000, 2))]  # most where the tutor turned
    places += [(0.2, 1.8)]  # one alone
    drawer.points("/world/created", places, (200, 30, 200))
    node = drawer.handles["/world/created"]
    points, colours = np.asarray(node.points), np.asarray(node.colors)
    assert len(points) < 200  # cells, not a thousand marks
    cells = {(int(px // MARK_CELL), int(py // MARK_CELL)) for px, py, _ in points}
    assert len(cells) == len(points)
    alone = int(np.argmin(np.linalg.norm(points[:, :2] - np.array(drawer.at(0.2, 1.8)), axis=1)))
    dense = int(np.argmin(np.linalg.norm(points[:, :2] - np.array(drawer.at(1.0, 1.0)), axis=1)))
    assert colours[dense].sum() < colours[alone].sum()  # darker where more were made
    assert points[0, 2] < drawer._top  # under the moving shapes
