"""The viser UI goes through the worlds' owners: its controls change the world, its scene follows it."""

from __future__ import annotations

import pytest

pytest.importorskip("viser")

from app.registry import Registry  # noqa: E402
from app.ui import TeachingUI  # noqa: E402
from tests.net import free_port  # noqa: E402
from tests.net import wait_until as wait_for  # noqa: E402


@pytest.fixture
def ui():
    registry = Registry(store=None)
    registry.create("mountain_car", seed=0)
    registry.create("arena", seed=0)
    ui = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    yield ui
    ui.stop()


def test_lists_the_worlds_and_selects_the_arena(ui):
    assert "mountain-car-1" in ui.world_list.content and "arena-2" in ui.world_list.content
    assert ui.selector.value == "arena-2"
    assert wait_for(lambda: ui._kind == "arena" and "arena-2" in ui.figures.content)
    assert 'allow="gamepad"' in ui.drive.content and "world=arena-2" in ui.drive.content


def centre(ui, node: str) -> tuple[float, float]:
    """Where a polygon of the scene is: its vertices' mean, in the world's own units."""
    vertices = ui._drawer.handles[node].vertices
    (x0, y0), k = ui._drawer.origin, ui._drawer.scale
    return float(vertices[:, 0].mean()) / k + x0, float(vertices[:, 1].mean()) / k + y0


def test_the_scene_follows_the_world(ui):
    owner = ui.registry.get("arena-2")
    assert wait_for(lambda: ui._kind == "arena")
    owner.step(8, {"left": 100.0, "right": 100.0})
    x, y = owner.state()["rover"]["x"], owner.state()["rover"]["y"]
    rover = "/world/moving/2"  # the arena's drawing: field of view, box, rover, ...
    assert wait_for(lambda: max(abs(a - b) for a, b in zip(centre(ui, rover), (x, y))) < 1e-5)
    assert wait_for(lambda: "/world/created" in ui._drawer.handles)  # the agents created by that demonstration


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
    assert wait_for(lambda: ui._kind == "mountain_car" and "position" in ui.figures.content)
    ui.registry.get("mountain-car-1").step(5, {"motor": 1})
    p = ui.registry.get("mountain-car-1").state()["position"]
    # The car's body sits on the track over its position (nudged along the slope's normal, so not exactly).
    assert wait_for(lambda: abs(centre(ui, "/world/moving/0")[0] - p) < 0.05)
    assert "/world/moving/0" in ui._drawer.handles and ui._drawer.viewpoint == "side"


def test_the_pendulum_is_drawn_from_its_own_declaration():
    """The third kind has no code of its own in the UI: its scene comes from its module alone."""
    registry = Registry(store=None)
    owner = registry.create("pendulum", seed=0, realtime=False)
    ui = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    try:
        assert wait_for(lambda: ui._kind == "pendulum" and "from upright" in ui.figures.content)
        owner.step(3, {"torque": 2.0})
        bob = owner.world.where()
        assert wait_for(lambda: max(abs(a - b) for a, b in zip(centre(ui, "/world/moving/1"), bob)) < 1e-3)
        assert "pendulum-1" in ui.drive.content
    finally:
        ui.stop()


def taught_car(ui, steps: int):
    """The car selected in the UI and demonstrated ``steps`` steps of the paper's tutor; its owner."""
    ui.selector.value = "mountain-car-1"
    owner = ui.registry.get("mountain-car-1")
    for _ in range(steps):
        v = owner.state()["velocity"]
        owner.step(1, {"motor": -1 if v < 0 else 1})
    return owner


def test_the_inspector_and_the_policy_map_follow_the_learners(ui):
    owner = taught_car(ui, 60)
    panel = ui.agents_panel
    assert wait_for(lambda: panel.x.value == "position" and panel.y.value == "velocity")
    n = owner.state()["agents"]["motor"]
    assert n > 0
    assert wait_for(lambda: f"{n} agents" in panel.table.content)
    assert wait_for(lambda: len(panel._rectangles) == n)
    now = owner.learner("motor").last_decision
    # (non-empty: read between a redraw's clearing and its refilling, both sides would be empty)
    assert wait_for(lambda: panel._lit and panel._lit == (set(now.valid) | set(now.validable)) & set(panel._rectangles))
    assert all(panel._rectangles[i].opacity == 0.9 for i in panel._lit)
    assert panel.ranges.image.shape[0] > 10  # the selected agent's ranges are drawn
    target = owner.learner("motor").agents[-1].id
    assert f"agent **{target}**" not in panel.caption.content
    panel.agent_id.value = target  # what clicking its rectangle does
    assert wait_for(lambda: f"agent **{target}**" in panel.caption.content)


def test_the_inspector_marks_the_agent_acting_with_the_tutor_idle(ui):
    owner = taught_car(ui, 30)
    owner.step(1, {"motor": None})
    acting = owner.learner("motor").last_decision.selected
    assert acting is not None
    panel = ui.agents_panel
    assert wait_for(lambda: f"| {acting} |" in panel.table.content and "**acts**" in panel.table.content)
    row = next(r for r in panel.table.content.splitlines() if r.startswith(f"| {acting} |"))
    assert "**acts**" in row


def test_switching_worlds_removes_nothing_twice(ui, recwarn):
    """The policy map's rectangles went with the scene's reset and were removed again after it: viser
    warned once per agent (390 of 399 lines of a server's log)."""
    taught_car(ui, 40)
    ui.registry.get("arena-2").step(20, {"left": 80.0, "right": 40.0})
    panel = ui.agents_panel
    assert wait_for(lambda: ui._kind == "mountain_car" and len(panel._rectangles) > 0)
    for world, kind in (("arena-2", "arena"), ("mountain-car-1", "mountain_car"), ("arena-2", "arena")):
        ui.selector.value = world
        assert wait_for(lambda kind=kind: ui._kind == kind and len(panel._rectangles) > 0)
    removed_twice = [w for w in recwarn if "already removed" in str(w.message)]
    assert not removed_twice, removed_twice[:3]
