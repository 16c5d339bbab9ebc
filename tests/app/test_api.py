"""The REST routes of the contract ("The server"), as a scripted tutor or a notebook uses them.

Worlds are made and stepped over HTTP only; what the server answers is checked against the simulations run
directly (``sim``) where the answer is a number. Every refused request is checked to leave the world's state,
every learner's snapshot and the record byte-identical.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from sim.experiments.rover import ACTION_TOLERANCE
from sim.mountain_car import MountainCar

from .support import (ARENA_KEYS, ARENA_SIGNALS, COMMON_KEYS, JSON, MOUNTAIN_CAR_KEYS, agents, check_agent_shapes,
                      create, everything, mountain_car_tutor, record, serve, step, teach_mountain_car)


@pytest.fixture
def client(tmp_path: Path):
    with serve(tmp_path) as c:
        yield c


def env_after(*actions: int) -> MountainCar:
    """The paper's Mountain Car from its start after ``actions``."""
    env = MountainCar()
    env.reset()
    for a in actions:
        env.step(a)
    return env


# -- worlds -----------------------------------------------------------------------------------------------------


def test_health(client: TestClient) -> None:
    r = client.get("/api/health")
    assert r.status_code == 200 and r.json() == {"status": "ok"}


def test_create_list_get_delete(client: TestClient) -> None:
    assert client.get("/api/worlds").json() == []
    car, arena = create(client, "mountain_car"), create(client, "arena", seed=3)
    assert car["id"] != arena["id"]
    assert [w["id"] for w in client.get("/api/worlds").json()] == [car["id"], arena["id"]]
    for w in (car, arena):
        r = client.get(f"/api/worlds/{w['id']}")
        assert r.status_code == 200 and r.json() == w

    r = client.delete(f"/api/worlds/{car['id']}")
    assert r.status_code == 204 and r.content == b""
    r = client.get(f"/api/worlds/{car['id']}")
    assert r.status_code == 404 and car["id"] in r.json()["detail"]
    assert [w["id"] for w in client.get("/api/worlds").json()] == [arena["id"]]
    assert client.delete(f"/api/worlds/{car['id']}").status_code == 404
    assert client.post(f"/api/worlds/{car['id']}/step", json={}).status_code == 404
    # a new world never takes a deleted world's id
    assert create(client, "mountain_car")["id"] not in (car["id"], arena["id"])


def test_a_world_without_seed_gets_one(client: TestClient) -> None:
    state = create(client, "mountain_car", seed=None)
    assert state["observations"] == {"position": -0.5, "velocity": 0.0}
    assert isinstance(state["seed"], int)


def test_mountain_car_state(client: TestClient) -> None:
    state = create(client, "mountain_car")
    assert set(state) >= COMMON_KEYS | MOUNTAIN_CAR_KEYS
    assert state["kind"] == "mountain_car" and state["learners"] == ["motor"]
    assert state["step"] == 0 and state["done"] is False and state["mode"] == "demonstration"
    assert state["observations"] == {"position": -0.5, "velocity": 0.0}
    assert (state["position"], state["velocity"]) == (-0.5, 0.0)
    assert state["actions"] == {"motor": None}
    for key in ARENA_KEYS:  # the other kind's fields are not filled in
        assert state.get(key) is None


def test_arena_state(client: TestClient) -> None:
    state = create(client, "arena")
    assert set(state) >= COMMON_KEYS | ARENA_KEYS
    assert state["kind"] == "arena" and state["learners"] == ["left", "right"]
    assert state["step"] == 0 and state["done"] is False and state["mode"] == "demonstration"
    assert state["boxes"] == 0 and state["time_s"] == 0.0
    assert set(state["rover"]) >= {"x", "y", "heading"}
    assert all(isinstance(state["rover"][k], float) and math.isfinite(state["rover"][k]) for k in ("x", "y", "heading"))
    assert state["observations"] and set(state["observations"]) <= ARENA_SIGNALS
    assert state["actions"] == {"left": None, "right": None}
    for key in MOUNTAIN_CAR_KEYS:
        assert state.get(key) is None


# -- stepping ---------------------------------------------------------------------------------------------------


def test_step_with_and_without_tutor(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    # nothing demonstrated yet, tutor idle: the learner has no action and the car coasts
    state = step(client, wid)
    assert state["step"] == 1 and state["actions"] == {"motor": None}
    env = env_after(0)
    assert (state["position"], state["velocity"]) == (env.position, env.velocity)
    assert state["observations"] == env.observation

    # a demonstration: the tutor's action is applied
    state = step(client, wid, {"motor": 1})
    env = env_after(0, 1)
    assert state["step"] == 2 and state["actions"] == {"motor": 1}
    assert (state["position"], state["velocity"]) == (env.position, env.velocity)
    assert state["agents"]["motor"] == len(agents(client, wid, "motor")) == 1

    # the tutor idle in every way the contract allows: the learner acts on its own (it only knows 1)
    for body in ({}, {"tutor": None}, {"tutor": {}}, {"tutor": {"motor": None}}):
        r = client.post(f"/api/worlds/{wid}/step", json=body)
        assert r.status_code == 200, r.text
        assert r.json()["actions"] == {"motor": 1}
    r = client.post(f"/api/worlds/{wid}/step")  # no body at all
    assert r.status_code == 200 and r.json()["actions"] == {"motor": 1}
    env = env_after(0, 1, 1, 1, 1, 1, 1)
    assert r.json()["step"] == 7 and (r.json()["position"], r.json()["velocity"]) == (env.position, env.velocity)

    steps = record(client, wid)
    assert [s["tutor"] for s in steps] == [{"motor": None}, {"motor": 1}] + [{"motor": None}] * 5
    assert [s["applied"] for s in steps] == [{"motor": None}] + [{"motor": 1}] * 6


def test_several_steps_in_one_call(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    state = step(client, wid, {"motor": -1}, steps=5)
    env = env_after(-1, -1, -1, -1, -1)
    assert state["step"] == 5 and state["actions"] == {"motor": -1}
    assert (state["position"], state["velocity"]) == (env.position, env.velocity)
    steps = record(client, wid)
    assert [s["step"] for s in steps] == [0, 1, 2, 3, 4]
    assert all(s["tutor"] == {"motor": -1} for s in steps)
    assert [s["observations"]["velocity"] for s in steps] == [0.0, *_velocities(-1, 4)]


def _velocities(action: int, n: int) -> list[float]:
    env = env_after()
    out = []
    for _ in range(n):
        env.step(action)
        out.append(env.velocity)
    return out


def test_mode_and_reset(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    state = teach_mountain_car(client, wid, 30)
    assert state["position"] != -0.5
    before = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").content

    r = client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
    assert r.status_code == 200 and r.json()["mode"] == "autonomy"
    assert client.get(f"/api/worlds/{wid}").json()["mode"] == "autonomy"

    r = client.post(f"/api/worlds/{wid}/reset", json={})
    assert r.status_code == 200
    state = r.json()
    assert (state["position"], state["velocity"], state["done"]) == (-0.5, 0.0, False)
    assert state["observations"] == {"position": -0.5, "velocity": 0.0}
    assert state["mode"] == "autonomy"  # a reset puts the world back, not the way it is taught
    # the learner keeps what it learned
    assert client.get(f"/api/worlds/{wid}/learners/motor/snapshot").content == before
    assert state["agents"]["motor"] > 0
    assert client.post(f"/api/worlds/{wid}/reset").status_code == 200  # the body is optional

    r = client.put(f"/api/worlds/{wid}/mode", json={"mode": "demonstration"})
    assert r.status_code == 200 and r.json()["mode"] == "demonstration"


# -- learners ---------------------------------------------------------------------------------------------------


def test_agents_route(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    assert agents(client, wid, "motor") == []
    teach_mountain_car(client, wid, 60)
    found = agents(client, wid, "motor")
    check_agent_shapes(found, lambda a: a in (-1, 0, 1), {"position", "velocity"})
    assert {a["action"] for a in found} == {-1, 1}  # what the tutor showed, nothing else
    assert client.get(f"/api/worlds/{wid}").json()["agents"] == {"motor": len(found)}


def validable(agent: dict[str, Any], point: dict[str, float]) -> bool:
    return all(agent["ranges"][s]["validable_lo"] <= v <= agent["ranges"][s]["validable_hi"] for s, v in point.items())


def test_policy_route(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    url = f"/api/worlds/{wid}/learners/motor/policy"
    r = client.get(url, params={"x": "position", "y": "velocity"})
    assert r.status_code == 422 and "position" in r.json()["detail"]  # nothing observed yet

    step(client, wid)  # observed, nothing demonstrated: no agent proposes anywhere
    policy = client.get(url, params={"x": "position", "y": "velocity", "nx": 3, "ny": 2}).json()
    assert policy["actions"] == [[None] * 3] * 2

    teach_mountain_car(client, wid, 126)
    seen = [s["observations"] for s in record(client, wid)]  # what the learner observed
    positions, velocities = [o["position"] for o in seen], [o["velocity"] for o in seen]
    r = client.get(url, params={"x": "position", "y": "velocity", "nx": 7, "ny": 5})
    assert r.status_code == 200, r.text
    policy = r.json()
    assert len(policy["x"]) == 7 and len(policy["y"]) == 5
    assert len(policy["actions"]) == 5 and all(len(row) == 7 for row in policy["actions"])
    assert policy["x"] == sorted(policy["x"]) and policy["y"] == sorted(policy["y"])
    # over the observed domain of both signals
    assert (policy["x"][0], policy["x"][-1]) == pytest.approx((min(positions), max(positions)), abs=1e-12)
    assert (policy["y"][0], policy["y"][-1]) == pytest.approx((min(velocities), max(velocities)), abs=1e-12)
    # null exactly where no agent is validable; elsewhere the action of one that is
    found = agents(client, wid, "motor")
    cells = 0
    for j, v in enumerate(policy["y"]):
        for i, p in enumerate(policy["x"]):
            near = [a for a in found if validable(a, {"position": p, "velocity": v})]
            action = policy["actions"][j][i]
            if near:
                assert action in {a["action"] for a in near}, (p, v, action)
                cells += 1
            else:
                assert action is None, (p, v, action)
    assert 0 < cells < 35  # the map is neither empty nor full: the car never was everywhere
    assert {a for row in policy["actions"] for a in row} == {-1, 1, None}

    r = client.get(url, params={"x": "position", "y": "velocity", "nx": 2, "ny": 100})
    assert r.status_code == 200 and len(r.json()["x"]) == 2 and len(r.json()["y"]) == 100


def test_snapshot_round_trip(client: TestClient) -> None:
    taught = create(client, "mountain_car")["id"]
    teach_mountain_car(client, taught, 126)
    snap = client.get(f"/api/worlds/{taught}/learners/motor/snapshot")
    assert snap.status_code == 200
    other = create(client, "mountain_car", seed=5)["id"]
    step(client, other, {"motor": -1}, steps=10)  # it learns something else first

    r = client.put(f"/api/worlds/{other}/learners/motor/snapshot", json=snap.json())
    assert r.status_code == 200, r.text
    assert r.json()["id"] == other and r.json()["agents"] == {"motor": len(agents(client, taught, "motor"))}
    assert client.get(f"/api/worlds/{other}/learners/motor/snapshot").json() == snap.json()
    assert agents(client, other, "motor") == agents(client, taught, "motor")
    params = {"x": "position", "y": "velocity", "nx": 25, "ny": 25}
    policies = [client.get(f"/api/worlds/{w}/learners/motor/policy", params=params).json() for w in (taught, other)]
    assert policies[0] == policies[1]
    # and they go on the same way: from the same place, both drive the car alike
    for w in (taught, other):
        client.post(f"/api/worlds/{w}/reset")
    runs = [[step(client, w)["actions"]["motor"] for _ in range(40)] for w in (taught, other)]
    assert runs[0] == runs[1]


# -- errors -----------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def taught(tmp_path_factory: pytest.TempPathFactory):
    """One server for the refusals, with two taught worlds: a Mountain Car and an arena (shared: a refused
    request changes nothing, and each test checks exactly that)."""
    with serve(tmp_path_factory.mktemp("refusals")) as c:
        car = create(c, "mountain_car")["id"]
        teach_mountain_car(c, car, 30)
        arena = create(c, "arena")["id"]
        step(c, arena, {"left": 60.0, "right": 30.0}, steps=8)
        yield c, {"car": car, "arena": arena}


def own_snapshot(change: Any) -> Any:
    """A body: the car learner's own snapshot, changed by ``change`` (a snapshot the learner cannot use)."""
    def body(client: TestClient, worlds: dict[str, str]) -> dict[str, Any]:
        snap = client.get(f"/api/worlds/{worlds['car']}/learners/motor/snapshot").json()
        change(snap)
        return snap
    return body


def arena_snapshot(client: TestClient, worlds: dict[str, str]) -> dict[str, Any]:
    return client.get(f"/api/worlds/{worlds['arena']}/learners/left/snapshot").json()


REFUSED = [
    # (method, world, path after /api/worlds/{id}, request options, status, what the detail names)
    ("post", "car", "/step", {"content": b'{"tutor": {"motor": NaN}}', "headers": JSON}, 422, "NaN"),
    ("post", "car", "/step", {"content": b'{"tutor": {"motor": Infinity}}', "headers": JSON}, 422, "Infinity"),
    ("post", "car", "/step", {"content": b'{"tutor": {"motor": -Infinity}}', "headers": JSON}, 422, "Infinity"),
    ("post", "car", "/step", {"content": b'{"tutor": {"motor": 1', "headers": JSON}, 422, "JSON"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": "1"}}}, 422, "motor"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": True}}}, 422, "motor"),
    ("post", "car", "/step", {"json": {"steps": "2"}}, 422, "steps"),
    ("post", "car", "/step", {"json": {"steps": 2.5}}, 422, "steps"),
    ("post", "car", "/step", {"json": {"steps": 1, "speed": 3}}, 422, "speed"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": 1}, "mode": "autonomy"}}, 422, "mode"),
    ("post", "car", "/step", {"json": {"steps": 1001}}, 422, "steps"),
    ("post", "car", "/step", {"json": {"steps": 0}}, 422, "steps"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": 2}}}, 422, "motor"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": 0.5}}}, 422, "0.5"),
    ("post", "car", "/step", {"json": {"tutor": {"wheel": 1}}}, 422, "wheel"),
    ("post", "car", "/step", {"json": {"tutor": {"motor": 1, "left": 50}}}, 422, "left"),
    ("post", "car", "/step", {"json": {"tutor": [1]}}, 422, "tutor"),
    ("post", "arena", "/step", {"json": {"tutor": {"left": 100.5}}}, 422, "left"),
    ("post", "arena", "/step", {"json": {"tutor": {"left": 10, "right": -101}}}, 422, "right"),
    ("post", "arena", "/step", {"content": b'{"tutor": {"left": 10, "right": -1e400}}', "headers": JSON}, 422, "right"),
    ("post", "arena", "/step", {"json": {"tutor": {"motor": 1}}}, 422, "motor"),
    ("post", "arena", "/step", {"json": {"steps": 2, "tutor": {"left": 20, "right": "fast"}}}, 422, "right"),
    ("put", "car", "/mode", {"json": {"mode": "sleep"}}, 422, "mode"),
    ("put", "car", "/mode", {"json": {}}, 422, "mode"),
    ("post", "car", "/reset", {"json": {"hard": True}}, 422, "hard"),
    ("put", "car", "/learners/motor/snapshot", {"json": {}}, 422, "snapshot"),
    ("put", "car", "/learners/motor/snapshot", {"json": {"version": 1, "params": {}}}, 422, "snapshot"),
    ("put", "car", "/learners/motor/snapshot", {"json": [1, 2]}, 422, "body"),
    ("put", "car", "/learners/motor/snapshot", {"content": b"garbage", "headers": JSON}, 422, "JSON"),
    ("put", "car", "/learners/motor/snapshot", {"json": arena_snapshot}, 422, "not this world's"),
    ("put", "car", "/learners/motor/snapshot",
     {"json": own_snapshot(lambda s: s.__setitem__("actions", [5 for _ in s["actions"]]))}, 422, "5"),
    ("put", "car", "/learners/motor/snapshot",
     {"json": own_snapshot(lambda s: s["signals"].update(low=[None, None], high=[None, None]))}, 422, "domain"),
    ("put", "car", "/learners/motor/snapshot",
     {"json": own_snapshot(lambda s: s["agents"][0].__setitem__("ranges", None))}, 422, "snapshot"),
    ("put", "car", "/learners/motor/snapshot",
     {"json": own_snapshot(lambda s: s["agents"][0]["ranges"].__setitem__("speed", [0, 1, 0, 0, 0, 0]))}, 422, "speed"),
    ("put", "car", "/learners/motor/snapshot",
     {"json": own_snapshot(lambda s: s["agents"][0]["ranges"]["position"].__setitem__(0, 0.5))}, 422, "range"),
    ("put", "car", "/learners/left/snapshot", {"json": {}}, 404, "left"),
    ("post", "car", "/replay", {"json": {"learner": "nope"}}, 404, "nope"),
    ("post", "car", "/replay", {"json": {"learner": 3}}, 422, "learner"),
    ("post", "car", "/replay", {"json": {"everything": True}}, 422, "everything"),
    ("get", "car", "/learners/nope/agents", {}, 404, "nope"),
    ("get", "car", "/learners/nope/snapshot", {}, 404, "nope"),
    ("get", "car", "/learners/nope/policy", {"params": {"x": "position", "y": "velocity"}}, 404, "nope"),
    ("get", "car", "/learners/motor/policy", {"params": {"x": "position", "y": "position"}}, 422, "different"),
    ("get", "car", "/learners/motor/policy", {"params": {"x": "position", "y": "speed"}}, 422, "speed"),
    ("get", "car", "/learners/motor/policy", {"params": {"x": "position"}}, 422, "y"),
    ("get", "car", "/learners/motor/policy", {"params": {"x": "position", "y": "velocity", "nx": 1}}, 422, "nx"),
    ("get", "car", "/learners/motor/policy", {"params": {"x": "position", "y": "velocity", "ny": 101}}, 422, "ny"),
    ("get", "arena", "/learners/left/policy", {"params": {"x": "green_angle", "y": "position"}}, 422, "position"),
    ("get", "car", "/demonstrations", {"params": {"offset": -1}}, 422, "offset"),
    ("get", "car", "/demonstrations", {"params": {"limit": 0}}, 422, "limit"),
]
UNKNOWN_WORLD = [("get", ""), ("post", "/step"), ("put", "/mode"), ("post", "/reset"), ("delete", ""),
                 ("get", "/learners/motor/agents"), ("get", "/learners/motor/policy"), ("get", "/learners/motor/snapshot"),
                 ("put", "/learners/motor/snapshot"), ("get", "/demonstrations"), ("post", "/replay")]
BODIES = {"/step": {"tutor": {"motor": 1}}, "/mode": {"mode": "autonomy"}, "/reset": {}, "/replay": {},
          "/learners/motor/snapshot": {"version": 1}}


def assert_refused(r: Any, status: int, names: str) -> None:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/json")
    detail = r.json()["detail"]
    assert isinstance(detail, str) and names in detail, detail


@pytest.mark.parametrize(("method", "world", "path", "options", "status", "names"), REFUSED,
                         ids=[f"{i:02d} {m} {w}{p} {status} {n}" for i, (m, w, p, _, status, n) in enumerate(REFUSED)])
def test_a_refused_request_changes_nothing(taught: tuple[TestClient, dict[str, str]], method: str, world: str,
                                           path: str, options: dict[str, Any], status: int, names: str) -> None:
    client, worlds = taught
    if callable(options.get("json")):
        options = {"json": options["json"](client, worlds)}
    before = {w: everything(client, i) for w, i in worlds.items()}
    r = getattr(client, method)(f"/api/worlds/{worlds[world]}{path}", **options)
    assert_refused(r, status, names)
    assert {w: everything(client, i) for w, i in worlds.items()} == before


@pytest.mark.parametrize(("method", "path"), UNKNOWN_WORLD)
def test_an_unknown_world_is_a_404(taught: tuple[TestClient, dict[str, str]], method: str, path: str) -> None:
    client, worlds = taught
    before = {w: everything(client, i) for w, i in worlds.items()}
    options: dict[str, Any] = {}
    if method in ("post", "put"):
        options["json"] = BODIES[path]
    if path.endswith("policy"):
        options["params"] = {"x": "position", "y": "velocity"}
    r = client.request(method.upper(), f"/api/worlds/no-such-world{path}", **options)
    assert_refused(r, 404, "no-such-world")
    assert {w: everything(client, i) for w, i in worlds.items()} == before
    assert [w["id"] for w in client.get("/api/worlds").json()] == list(worlds.values())


def test_bad_worlds_are_not_created(taught: tuple[TestClient, dict[str, str]]) -> None:
    client, _ = taught
    before = client.get("/api/worlds").content
    for body, names in (({"kind": "boat"}, "kind"), ({}, "kind"), ({"kind": "arena", "seed": "1"}, "seed"),
                        ({"kind": "arena", "seed": -1}, "seed"), ({"kind": "arena", "seed": 1.5}, "seed"),
                        ({"kind": "arena", "realtime": "yes"}, "realtime"), ({"kind": "arena", "colour": "red"}, "colour")):
        assert_refused(client.post("/api/worlds", json=body), 422, names)
    assert client.get("/api/worlds").content == before


def test_stepping_a_car_at_the_goal_is_a_409(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    state = client.get(f"/api/worlds/{wid}").json()
    while not state["done"]:
        state = step(client, wid, mountain_car_tutor(state["observations"]))
    assert state["position"] >= 0.6
    before = everything(client, wid)
    for body in ({}, {"tutor": {"motor": 1}}, {"steps": 10}):
        assert_refused(client.post(f"/api/worlds/{wid}/step", json=body), 409, "reset")
    assert everything(client, wid) == before
    # a bad body is still a 422, and a reset lets the world go on
    assert_refused(client.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 3}}), 422, "motor")
    client.post(f"/api/worlds/{wid}/reset")
    assert step(client, wid)["done"] is False


def test_many_steps_stop_at_the_goal(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    teach_mountain_car(client, wid, 126)
    client.post(f"/api/worlds/{wid}/reset")
    state = step(client, wid, steps=1000)  # ALEX alone: it gets there long before 1000 steps
    assert state["done"] is True and state["step"] < 126 + 1000
    assert len(record(client, wid)) == state["step"]


# -- the paper's experiments over HTTP --------------------------------------------------------------------------


def test_the_papers_mountain_car(client: TestClient) -> None:
    """Paper 4.1: one demonstration by the virtual tutor from (-0.5, 0), then ALEX alone from the same start."""
    state = create(client, "mountain_car", seed=0)
    wid = state["id"]
    tutor_steps = 0
    while not state["done"]:
        state = step(client, wid, mountain_car_tutor(state["observations"]))
        tutor_steps += 1
        assert tutor_steps <= 1000
    assert tutor_steps == 126

    state = client.post(f"/api/worlds/{wid}/reset", json={}).json()
    assert (state["position"], state["velocity"]) == (-0.5, 0.0)
    alex_steps = 0
    while not state["done"]:
        state = step(client, wid)
        alex_steps += 1
        assert alex_steps <= 1000
    assert alex_steps <= tutor_steps + 2

    steps = record(client, wid)
    assert len(steps) == tutor_steps + alex_steps
    assert all(s["tutor"] == mountain_car_tutor(s["observations"]) for s in steps[:tutor_steps])
    assert all(s["tutor"] == {"motor": None} and s["applied"]["motor"] in (-1, 1) for s in steps[tutor_steps:])

    found = agents(client, wid, "motor")
    check_agent_shapes(found, lambda a: a in (-1, 0, 1), {"position", "velocity"})
    r = client.get(f"/api/worlds/{wid}/learners/motor/policy", params={"x": "position", "y": "velocity", "nx": 30,
                                                                       "ny": 20})
    assert r.status_code == 200
    cells = [a for row in r.json()["actions"] for a in row]
    assert len(cells) == 600 and {-1, 1} <= set(cells) <= {-1, 0, 1, None}


def arena_tutor(obs: dict[str, float]) -> dict[str, float]:
    """Turn towards the green box when it is in sight, else spin on the spot."""
    if "green_angle" in obs:
        turn = max(-1.0, min(1.0, obs["green_angle"] * 2.0))
        return {"left": 60.0 - 40.0 * turn, "right": 60.0 + 40.0 * turn}
    return {"left": -50.0, "right": 50.0}


def test_the_arena(client: TestClient) -> None:
    state = create(client, "arena", seed=0)
    wid = state["id"]
    shown = []
    for i in range(1, 241):
        tutor = arena_tutor(state["observations"])
        shown.append(tutor)
        state = step(client, wid, tutor)
        assert set(state["observations"]) <= ARENA_SIGNALS
        assert state["step"] == i and state["time_s"] == pytest.approx(0.25 * i)
        # applied: the tutor's command, or an agent's action that is the same within the wheels' tolerance
        assert all(abs(state["actions"][w] - tutor[w]) <= ACTION_TOLERANCE for w in tutor), (state["actions"], tutor)
        assert isinstance(state["boxes"], int) and state["boxes"] >= 0
        assert all(math.isfinite(state["rover"][k]) for k in ("x", "y", "heading"))
    steps = record(client, wid)
    assert [s["tutor"] for s in steps] == shown
    seen = {k for s in steps for k in s["observations"]}
    assert seen == ARENA_SIGNALS  # the rover turned: every signal came and went
    assert any(set(s["observations"]) != ARENA_SIGNALS for s in steps)

    for wheel in ("left", "right"):
        check_agent_shapes(agents(client, wid, wheel), lambda a: isinstance(a, float) and -100 <= a <= 100, ARENA_SIGNALS)
    r = client.get(f"/api/worlds/{wid}/learners/left/policy", params={"x": "green_angle", "y": "green_distance",
                                                                      "nx": 10, "ny": 10})
    assert r.status_code == 200, r.text
    assert any(a is not None for row in r.json()["actions"] for a in row)

    # the wheels on their own: the learners drive, with what they were shown
    state = step(client, wid, steps=20)
    assert state["step"] == 260 and state["time_s"] == pytest.approx(65.0)
    assert all(state["actions"][w] is not None and -100 <= state["actions"][w] <= 100 for w in ("left", "right"))


def test_the_docs_group_the_routes_by_resource_and_say_what_each_does(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        spec = client.get("/openapi.json").json()
    tags: dict[str, set[str]] = {}
    for path, operations in spec["paths"].items():
        for method, op in operations.items():
            assert len(op.get("tags", [])) == 1, (method, path)
            assert op.get("description"), f"{method.upper()} {path} has no docstring"
            tags.setdefault(op["tags"][0], set()).add(path)
    assert set(tags) == {"server", "kinds", "worlds", "learners", "record"}
    assert all("/learners/" in p for p in tags["learners"])
