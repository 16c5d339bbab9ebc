"""What a snapshot put into a world may cost (app/limits.py), and a world's state cheap whatever it holds."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from alex import Alex

from .support import JSON, create, serve, step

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
            state = step(client, wid, {"motor": -1 if state["velocity"] < 0 else 1})
        yield client, wid, client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
