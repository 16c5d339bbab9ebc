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


def test_the_scene_follows_the_world(ui):
    owner = ui.registry.get("arena-2")
    assert wait_for(lambda: ui._kind == "arena")
    owner.step(8, {"left": 100.0, "right": 100.0})
    x, y = owner.state()["rover"]["x"], owner.state()["rover"]["y"]
    assert wait_for(lambda: abs(ui.rover.position[1] - y) < 1e-6 and abs(ui.rover.position[0] - x) < 1e-6)
    assert wait_for(lambda: ui.marks is not None)  # the agents created by that demonstration are marked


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
    assert wait_for(lambda: abs(ui.car.position[0] - p) < 1e-9)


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
