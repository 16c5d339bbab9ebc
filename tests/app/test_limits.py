"""What a snapshot put into a world may cost (app/worlds/limits.py), and a world's state cheap whatever it holds."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from alex import Alex

from .support import JSON, create, everything, mountain_car_tutor, record, serve, step

def _grown(snap: dict[str, Any], agents: int = 0, signals: int = 0, actions: int = 0) -> dict[str, Any]:
    """``snap`` with more agents (copies of its first, under new ids), signals or distinct actions."""
    big = copy.deepcopy(snap)
    first = big["agents"][0]
    for k in range(agents):
        big["agents"].append({**first, "id": big["next_id"] + k})
    big["next_id"] += agents
    for k in range(signals):
        big["signals"]["names"].append(f"s{k}")
        big["signals"]["low"].append(0.0)
        big["signals"]["high"].append(1.0)
        big["clamped_scale"].append(1.0)
    big["actions"] += [1000 + k for k in range(actions)]
    return big


TOO_MUCH = [({"signals": 3000}, "not this world's"), ({"signals": 1}, "not this world's"),
            ({"agents": 60_000}, "at most 50000"), ({"actions": 150_000}, "at most 100000")]


@pytest.mark.parametrize(("grow", "named"), TOO_MUCH)
def test_a_snapshot_beyond_what_a_world_may_cost_is_refused_before_it_is_built(
        taught: tuple[Any, str, dict[str, Any]], monkeypatch: pytest.MonkeyPatch, grow: dict[str, int], named: str) -> None:
    """3,000 signals x 300 agents made every listing of the worlds take seconds, 300,000 actions a PUT 85 s."""
    client, world_id, snap = taught
    big = _grown(snap, **grow)

    def built(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the snapshot was built before its size was checked")

    url = f"/api/worlds/{world_id}/learners/motor/snapshot"
    with monkeypatch.context() as m:
        m.setattr(Alex, "from_dict", built)
        r = client.put(url, content=json.dumps(big), headers=JSON)
    assert r.status_code == 422 and named in r.json()["detail"], r.text[:300]
    assert client.get(url).json() == snap


def test_a_snapshot_within_the_bounds_is_taken(taught: tuple[Any, str, dict[str, Any]]) -> None:
    client, world_id, snap = taught
    big = _grown(snap, agents=2000)
    url = f"/api/worlds/{world_id}/learners/motor/snapshot"
    r = client.put(url, content=json.dumps(big), headers=JSON)
    assert r.status_code == 200 and r.json()["agents"] == {"motor": len(snap["agents"]) + 2000}, r.text[:300]
    assert client.put(url, json=snap).status_code == 200


def test_a_worlds_state_builds_no_agent_objects(taught: tuple[Any, str, dict[str, Any]],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """``len(learner.agents)`` built a view of every agent at every tick: 80-84% of a taught world's CPU."""
    client, world_id, snap = taught

    def built(self: Alex) -> Any:
        raise AssertionError("the state built the agents' views")

    with monkeypatch.context() as m:
        m.setattr(Alex, "agents", property(built))
        state = client.get(f"/api/worlds/{world_id}").json()
        listed = client.get("/api/worlds").json()
    assert state["agents"] == {"motor": len(snap["agents"])} == listed[0]["agents"]


@pytest.fixture
def taught(tmp_path: Path) -> Any:
    """A client (bodies up to 64 MiB: the bounds, not the body limit, must refuse), a Mountain Car world
    taught a little, and its learner's snapshot."""
    with serve(tmp_path, max_body=64 << 20) as client:
        wid = create(client, "mountain_car")["id"]
        state = client.get(f"/api/worlds/{wid}").json()
        for _ in range(40):
            state = step(client, wid, mountain_car_tutor(state["observations"]))
        yield client, wid, client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()


def test_a_worlds_record_is_bounded_and_a_full_one_refuses_clearly(tmp_path: Path) -> None:
    """``steps: 1000`` in a loop added 3 MB a second to the database with no end. Now a world's record holds at
    most ``max_records`` steps (``ALEX_MAX_RECORDS``): a step that would go past it is a 409 naming the bound,
    changing nothing; a discarded episode makes room again; a real-time world whose record fills pauses
    (it does not go on unrecorded) and cannot resume while it is full; and the count survives a restart."""
    with serve(tmp_path, max_records=50) as client:
        car = create(client, "mountain_car")["id"]
        step(client, car, {"motor": 1}, steps=30)
        before = everything(client, car)
        r = client.post(f"/api/worlds/{car}/step", json={"steps": 21, "tutor": {"motor": 1}})
        assert r.status_code == 409, r.text
        assert "50" in r.json()["detail"] and "ALEX_MAX_RECORDS" in r.json()["detail"] and "30" in r.json()["detail"]
        assert everything(client, car) == before
        step(client, car, {"motor": 1}, steps=20)
        assert client.post(f"/api/worlds/{car}/step", json={}).status_code == 409
        assert len(record(client, car)) == 50
    with serve(tmp_path, max_records=50) as client:
        assert client.post(f"/api/worlds/{car}/step", json={}).status_code == 409  # still full after a restart
        client.post(f"/api/worlds/{car}/reset", json={})  # episode 0 ends: 50 steps
        assert client.delete(f"/api/worlds/{car}/episodes/0").status_code == 200
        step(client, car, {"motor": 1}, steps=50)

        live = create(client, "mountain_car", realtime=True)["id"]
        owner = client.app.state.registry.get(live)
        owner.max_records = 5
        owner.live_input({"motor": 1}, "test")  # held: the world records a decision at every tick
        for _ in range(1000):
            if owner.tick():  # the clock's tick, run here (the clock's own ticks may come between)
                if owner.state()["paused"]:
                    break
        assert owner.state()["paused"] and len(record(client, live)) == 5
        r = client.put(f"/api/worlds/{live}/paused", json={"paused": False})
        assert r.status_code == 409 and "ALEX_MAX_RECORDS" in r.json()["detail"]
        assert client.get(f"/api/worlds/{live}").json()["paused"] is True
