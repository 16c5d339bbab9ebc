"""A world kind is one module of ``app.kinds``: what it declares is what the server, the API and its
schema, the UI and the drive page use; a third kind (Gymnasium's Pendulum-v1) is taught over REST like
the other two."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from app import kinds
from app.kinds import WORLDS, make_world
from app.worlds import Amount, Choice, View, World, line
from bench.imitation import pendulum_tutor
from tests.app.support import create, serve, step


@pytest.mark.parametrize("kind", sorted(WORLDS))
def test_a_kinds_learners_are_its_declared_controls(kind: str) -> None:
    world = make_world(kind, "w", seed=1)
    assert tuple(world.learners) == world.learner_names == tuple(world.controls)
    for name, control in world.controls.items():
        learner = world.learners[name]
        space = learner.action_space
        if isinstance(control, Amount):
            assert (space.low, space.high) == (control.low, control.high)
            with pytest.raises(ValueError, match=name):
                world.check_tutor({name: control.high + 1})
        else:
            assert set(space) == set(control.actions)
            with pytest.raises(ValueError, match=name):
                world.check_tutor({name: max(control.actions) + 1})
        assert world.check_tutor({name: control.rest})[name] == control.rest
    assert set(world.policy_axes) <= set(world.signals) == set(world.observations)
    state = world.state()
    assert set(world.fields) <= set(state) and isinstance(state["caption"], str) and "drawing" not in state
    assert world.drawing() and {d["shape"] for d in world.drawing()} <= {"polygon", "line", "circle"}


def test_the_api_lists_every_kind_and_its_state_has_the_kinds_fields(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        listed = client.get("/api/kinds").json()
        assert [k["kind"] for k in listed] == list(WORLDS) == ["arena", "mountain_car", "pendulum"]
        pendulum = next(k for k in listed if k["kind"] == "pendulum")
        assert pendulum["controls"]["torque"] | {"low": -2.0, "high": 2.0, "rest": 0.0} == pendulum["controls"]["torque"]
        assert pendulum["rate"] == 20.0 and pendulum["view"]["viewpoint"] == "side"
        state = create(client, "pendulum")
        assert {"angle", "angular_velocity", "upright"} <= set(state) and "boxes" not in state
        # The schema has each kind's fields; the other kinds' are left out, not null.
        fields = client.get("/openapi.json").json()["components"]["schemas"]["WorldState"]["properties"]
        assert {"angle", "position", "rover", "drawing"} <= set(fields)
        # The drawing goes to live connections only (it was most of a REST answer's bytes).
        assert "drawing" not in client.get(f"/api/worlds/{state['id']}").json()
        with client.websocket_connect(f"/api/worlds/{state['id']}/live") as ws:
            shapes = ws.receive_json()["drawing"]
        assert [d["shape"] for d in shapes] == ["line", "circle", "circle"]  # the rod, the bob, the pivot
        r = client.post("/api/worlds", json={"kind": "cartpole"})
        assert r.status_code == 422 and "pendulum" in r.json()["detail"]


def test_the_pendulum_is_taught_over_rest(tmp_path: Path) -> None:
    """40 s of the bench's swing-up tutor, then ALEX alone from the same start: it swings the pendulum up
    and holds it (a learner that was not taught gives no torque and never does)."""

    def tutor(state: dict) -> dict[str, float]:
        o = state["observations"]
        return {"torque": pendulum_tutor(np.array([o["cos_theta"], o["sin_theta"], o["angular_velocity"]]))}

    def alone(client, world_id: str, steps: int) -> list[bool]:
        return [abs(step(client, world_id)["angle"]) < math.pi / 12 for _ in range(steps)]

    with serve(tmp_path) as client:
        taught = create(client, "pendulum", seed=0)["id"]
        untaught = create(client, "pendulum", seed=0)["id"]
        state = client.get(f"/api/worlds/{taught}").json()
        for _ in range(400):
            state = step(client, taught, tutor(state))
        assert 0 < state["agents"]["torque"] < 100
        client.post(f"/api/worlds/{taught}/reset", json={})
        upright = alone(client, taught, 400)
        assert np.mean(upright[-200:]) >= 0.9
        assert not any(alone(client, untaught, 400))


def test_a_new_kind_is_one_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A module dropped in the package is found, with nothing else told of it."""
    (tmp_path / "zz_lamp.py").write_text(textwrap.dedent('''
        from app.worlds import Choice, View, World, circle

        class Lamp(World):
            kind = "lamp"
            controls = {"switch": Choice(actions=(0, 1), labels=("off", "on"), rest=0)}
            signals = ("light", "hour")
            policy_axes = ("light", "hour")
            view = View((0, 0, 1, 1), "above")

        WORLD = Lamp
    '''))
    monkeypatch.setattr(kinds, "__path__", [*kinds.__path__, str(tmp_path)])
    found = kinds._discover()
    assert list(found) == ["arena", "mountain_car", "pendulum", "lamp"]
    assert found["lamp"].learner_names == ("switch",) and found["lamp"].rest == {"switch": 0}


def test_a_kind_that_declares_too_little_is_refused_with_its_name() -> None:
    with pytest.raises(TypeError, match="Broken"):
        type("Broken", (World,), {"kind": "broken", "controls": {}, "signals": ("a", "b")})
    with pytest.raises(TypeError, match="policy_axes"):
        type("Odd", (World,), {"kind": "odd", "signals": ("a", "b"), "policy_axes": ("a", "c"),
                               "controls": {"u": Amount(-1.0, 1.0, 0.0, "u")}})
    with pytest.raises(ValueError, match="rest"):
        Choice(actions=(0, 1), labels=("a", "b"), rest=2)
    with pytest.raises(ValueError, match="rest"):
        Amount(0.0, 1.0, 2.0, "u")
    assert View((0, 0, 1, 1), "above", (line(((0, 0), (1, 1)), "#000000", 0.1),)).describe()["scenery"]
