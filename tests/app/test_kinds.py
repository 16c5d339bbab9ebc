"""A world kind is one module of ``app.kinds``: what it declares is what the server, the API and its
schema, the UI and the drive page use; the kinds on Gymnasium's environments (Pendulum-v1, CartPole-v1,
Acrobot-v1) are taught over REST like the paper's two."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from app import kinds
from app.kinds import WORLDS, make_world
from app.worlds import Amount, Choice, View, World, line
from sim.tutors import pendulum_tutor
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
        assert [k["kind"] for k in listed] == list(WORLDS)
        assert {"arena", "mountain_car", "pendulum", "cartpole", "acrobot"} <= set(WORLDS)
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
        r = client.post("/api/worlds", json={"kind": "lunar_lander"})
        assert r.status_code == 422 and all(kind in r.json()["detail"] for kind in WORLDS)


def test_the_pendulum_is_taught_over_rest(tmp_path: Path) -> None:
    """40 s of the bench's swing-up tutor, then ALEX alone from the same start (a world of the same seed,
    its first episode, with the taught learner put in): it swings the pendulum up and holds it (a learner
    that was not taught gives no torque and never does). One demonstration is one start: a reset's next
    episode starts elsewhere, which this learner was never shown."""

    def tutor(state: dict) -> dict[str, float]:
        return {"torque": pendulum_tutor(state["observations"])}

    def alone(client, world_id: str, steps: int) -> list[bool]:
        return [abs(step(client, world_id)["angle"]) < math.pi / 12 for _ in range(steps)]

    with serve(tmp_path) as client:
        taught = create(client, "pendulum", seed=0)["id"]
        untaught = create(client, "pendulum", seed=0)["id"]
        state = client.get(f"/api/worlds/{taught}").json()
        for _ in range(400):
            state = step(client, taught, tutor(state))
        assert 0 < state["agents"]["torque"] < 100
        again = create(client, "pendulum", seed=0)["id"]
        snap = client.get(f"/api/worlds/{taught}/learners/torque/snapshot").json()
        assert client.put(f"/api/worlds/{again}/learners/torque/snapshot", json=snap).status_code == 200
        upright = alone(client, again, 400)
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
    assert list(found) == [*WORLDS, "lamp"]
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


@pytest.mark.parametrize("kind", sorted(WORLDS))
def test_every_kind_comes_back_after_a_restart_where_it_was(tmp_path: Path, kind: str) -> None:
    """The simulation is saved with the world: after a restart it shows what it showed, and its next step
    is the one it would have taken without the restart (the arena's camera noise aside)."""
    tutor = WORLDS[kind].scripted_tutor()
    with serve(tmp_path) as client:
        restarted, uninterrupted = create(client, kind, seed=3)["id"], create(client, kind, seed=3)["id"]
        for world_id in (restarted, uninterrupted):
            state = client.get(f"/api/worlds/{world_id}").json()
            for _ in range(30):
                state = step(client, world_id, tutor(state["observations"]))
        before = state
        after_one = step(client, uninterrupted, tutor(before["observations"]))
    with serve(tmp_path) as client:
        again = client.get(f"/api/worlds/{restarted}").json()
        assert (again["observations"], again["step"], again["done"]) == (before["observations"], 30, before["done"])
        nxt = step(client, restarted, tutor(again["observations"]))
    if kind != "arena":
        assert nxt["observations"] == after_one["observations"]


def _alone(client, world_id: str, limit: int) -> tuple[int, dict]:
    """The world from its start with the learners alone, until it is done or ``limit`` steps: (steps, state)."""
    state = client.post(f"/api/worlds/{world_id}/reset", json={}).json()
    assert client.put(f"/api/worlds/{world_id}/mode", json={"mode": "autonomy"}).status_code == 200
    steps = 0
    while not state["done"] and steps < limit:
        state = step(client, world_id)
        steps += 1
    return steps, state


@pytest.mark.parametrize("kind", ["cartpole", "acrobot"])
def test_the_classic_control_kinds_are_taught_over_rest(tmp_path: Path, kind: str) -> None:
    """A demonstration of the kind's scripted tutor over REST (the cart-pole's 500 steps, the acrobot
    swung up twice), then ALEX alone does what it was shown: the pole stays up for at least 400 of 500
    steps; the acrobot's tip crosses the line within 200 steps from at least three of the next four
    starts. (Not from every one: the tutor's pumping rule itself cycles for ever from some states, and a
    learner that agrees with it on 497 of 500 decisions can be carried into one; from the next start here
    the tutor alone, taken over from the learner's state at step 64, never swings up.) An untaught world
    does neither (the cart waits for an action it never gets; the acrobot hangs without torque)."""
    tutor = WORLDS[kind].scripted_tutor()
    with serve(tmp_path) as client:
        taught, untaught = create(client, kind, seed=0)["id"], create(client, kind, seed=0)["id"]
        for _ in range(1 if kind == "cartpole" else 2):
            state = client.post(f"/api/worlds/{taught}/reset", json={}).json()
            while not state["done"]:
                state = step(client, taught, tutor(state["observations"]))
        assert state["agents"][WORLDS[kind].learner_names[0]] > 0
        runs = [_alone(client, taught, 500 if kind == "cartpole" else 200) for _ in range(1 if kind == "cartpole" else 4)]
        untaught_steps, untaught_end = _alone(client, untaught, 500)
    if kind == "cartpole":
        assert runs[0][1]["balancing_steps"] >= 400, runs[0][1]
        assert untaught_end["balancing_steps"] == 0 and not untaught_end["done"]
    else:
        assert sum(end["done"] for _, end in runs) >= 3, [(steps, end["done"]) for steps, end in runs]
        assert not untaught_end["done"] and untaught_steps == 500


def test_the_readme_lists_every_kind_as_their_declarations_say() -> None:
    """The README's table of kinds is ``python -m app.kinds``'s output: a new kind, or a changed
    declaration, without the README following it fails here."""
    from app.kinds.__main__ import table

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert table() in readme


def test_a_pendulum_kept_before_its_environment_kept_observations_comes_back() -> None:
    """A database from before ``sim.classic_control`` kept the pendulum's angle and speed only: the world
    comes back at that state, showing Pendulum-v1's observation of it."""
    world = make_world("pendulum", "p", seed=0)
    world.restore_env({"theta": 1.0, "angular_velocity": -0.5, "actions": {"torque": 0.4}})
    assert world.observations == {"cos_theta": math.cos(1.0), "sin_theta": math.sin(1.0), "angular_velocity": -0.5}
    assert world.env.state == [1.0, -0.5] and world.actions == {"torque": 0.4} and world.angle == pytest.approx(1.0)


def drawn_points(shapes):
    for s in shapes:
        if s["shape"] == "circle":
            yield from ((s["x"] - s["r"], s["y"] - s["r"]), (s["x"] + s["r"], s["y"] + s["r"]))
        else:
            yield from s["points"]


@pytest.mark.parametrize("position", [-1.2, -0.5, 0.59, 0.6])
def test_the_car_is_drawn_inside_its_view_at_either_end_of_the_track(position):
    """At the goal half the car was past the view's right edge: the drive page and the scene cut it off."""
    world = make_world("mountain_car", "car", seed=0)
    world.env.reset(options={"position": position, "velocity": 0.0})
    x0, y0, x1, y1 = world.view.bounds
    for x, y in drawn_points(world.drawing()):
        assert x0 <= x <= x1 and y0 <= y <= y1, (position, x, y)
