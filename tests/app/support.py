"""What the server's tests share: an application on a temporary database, and the world's whole observable state.

The application is built as a user starts it (``create_app(Settings(...))``) with no UI, no default worlds and
no token unless a test asks for one; ``TestClient`` used as a context manager runs its lifespan (the store,
the flusher, the real-time loops), and leaving the context is a clean shutdown.
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.kinds.mountain_car import MountainCarWorld
from app.main import Settings, create_app
from app.ownership.clock import Clock

JSON = {"content-type": "application/json"}
#: The keys of every world's state (contract, "The server").
COMMON_KEYS = {"id", "kind", "step", "done", "mode", "observations", "actions", "learners"}
MOUNTAIN_CAR_KEYS = {"position", "velocity"}
ARENA_KEYS = {"boxes", "time_s", "rover"}
ARENA_SIGNALS = {"green_distance", "green_angle", "blue_distance", "blue_angle"}


def make_app(tmp_path: Path, clock: Clock | None = None, **settings: Any) -> FastAPI:
    """The application on ``tmp_path / "t.db"`` (``settings`` override the test defaults; ``clock``: a
    manual one, advanced by the test, steps its real-time worlds)."""
    options: dict[str, Any] = {"db": str(tmp_path / "t.db"), "ui": False, "default_worlds": False, "token": None}
    options.update(settings)
    return create_app(Settings(**options), clock=clock)


@contextmanager
def serve(tmp_path: Path, clock: Clock | None = None, **settings: Any) -> Iterator[TestClient]:
    """A client of a running application (lifespan started, stopped cleanly on exit)."""
    with TestClient(make_app(tmp_path, clock, **settings)) as client:
        yield client


def pushed(ws: Any) -> dict[str, Any]:
    """The next state a live connection receives, less its drawing (which only live states carry) and,
    in the first, the connection's name, to compare with a REST answer."""
    state = ws.receive_json()
    assert isinstance(state.pop("drawing"), list), state
    state.pop("you", None)  # the first state names the connection
    return state


def create(client: TestClient, kind: str, seed: int | None = 0, headers: dict[str, str] | None = None,
           **body: Any) -> dict[str, Any]:
    """A new world's state (asserting the 201)."""
    if seed is not None:
        body["seed"] = seed
    r = client.post("/api/worlds", json={"kind": kind, **body}, headers=headers)
    assert r.status_code == 201, r.text
    return r.json()


def step(client: TestClient, world_id: str, tutor: dict[str, Any] | None = None, steps: int | None = None,
         headers: dict[str, str] | None = None) -> dict[str, Any]:
    """The state after ``POST .../step`` (asserting the 200)."""
    body: dict[str, Any] = {}
    if tutor is not None:
        body["tutor"] = tutor
    if steps is not None:
        body["steps"] = steps
    r = client.post(f"/api/worlds/{world_id}/step", json=body, headers=headers)
    assert r.status_code == 200, r.text
    return r.json()


#: The paper's tutor (Algorithm 2: push in the direction of the velocity), on a world's observations.
mountain_car_tutor = MountainCarWorld.scripted_tutor()


def to_the_goal(client: TestClient, world_id: str) -> dict[str, Any]:
    """The paper's tutor drives the car until it is done (at the goal); its state then."""
    state = client.get(f"/api/worlds/{world_id}").json()
    while not state["done"]:
        state = step(client, world_id, mountain_car_tutor(state["observations"]))
    return state


def teach_mountain_car(client: TestClient, world_id: str, steps: int) -> dict[str, Any]:
    """``steps`` demonstrations of the paper's tutor, one request each; the last state."""
    state = client.get(f"/api/worlds/{world_id}").json()
    for _ in range(steps):
        state = step(client, world_id, mountain_car_tutor(state["observations"]))
    return state


def everything(client: TestClient, world_id: str,
               headers: dict[str, str] | None = None) -> tuple[bytes, dict[str, bytes], bytes]:
    """What a refused request must leave alone, byte for byte: the world's state, every learner's snapshot
    and the first page of its record (``headers``: the token, on a server that has one)."""
    state = client.get(f"/api/worlds/{world_id}", headers=headers)
    assert state.status_code == 200, state.text
    snapshots = {}
    for name in state.json()["learners"]:
        r = client.get(f"/api/worlds/{world_id}/learners/{name}/snapshot", headers=headers)
        assert r.status_code == 200, r.text
        snapshots[name] = r.content
    record = client.get(f"/api/worlds/{world_id}/demonstrations", params={"limit": 1000}, headers=headers)
    assert record.status_code == 200, record.text
    return state.content, snapshots, record.content


def agents(client: TestClient, world_id: str, learner: str) -> list[dict[str, Any]]:
    r = client.get(f"/api/worlds/{world_id}/learners/{learner}/agents")
    assert r.status_code == 200, r.text
    return r.json()


def record(client: TestClient, world_id: str) -> list[dict[str, Any]]:
    """Every recorded step of a world, paging through the demonstrations route."""
    out: list[dict[str, Any]] = []
    while True:
        r = client.get(f"/api/worlds/{world_id}/demonstrations", params={"offset": len(out), "limit": 1000})
        assert r.status_code == 200, r.text
        page = r.json()
        out.extend(page["steps"])
        if not page["steps"] or len(out) >= page["total"]:
            return out


def check_agent_shapes(found: list[dict[str, Any]], actions_ok: Any, signals: set[str]) -> None:
    """The agents route's contract: ids unique, a known action, ranges with validable_lo <= lo <= hi <= validable_hi."""
    assert found, "no agents"
    assert len({a["id"] for a in found}) == len(found)
    for a in found:
        assert isinstance(a["id"], int)
        assert actions_ok(a["action"]), a
        assert isinstance(a["confidence"], float)
        assert a["ranges"] and set(a["ranges"]) <= signals, a
        for r in a["ranges"].values():
            assert set(r) >= {"lo", "hi", "validable_lo", "validable_hi"}
            assert r["validable_lo"] <= r["lo"] <= r["hi"] <= r["validable_hi"], r


def receive(ws: Any, timeout_s: float = 10.0) -> Any:
    """The next message a live connection gets, failing after ``timeout_s`` (``TimeoutError``): on a manual
    clock nothing is pushed unless the test advances it, so an answer that never comes must fail the test,
    not hang it. (The test session's own ``receive_json`` has no timeout: it is waited for in a thread of
    its own, left blocked until the connection closes if nothing comes.)"""
    pool = concurrent.futures.ThreadPoolExecutor(1)
    try:
        return pool.submit(ws.receive_json).result(timeout_s)
    except concurrent.futures.TimeoutError:
        raise TimeoutError(f"no message within {timeout_s} s") from None
    finally:
        pool.shutdown(wait=False)


def sync(ws: Any, timeout_s: float = 10.0) -> None:
    """Wait until the server has taken every message sent so far on ``ws``: they are handled in order, and
    this one (a tutor for a learner nobody has) is answered with an error and changes nothing. The live
    route answers such errors at most once a second unless ``app.api.routes.live.TELL_EVERY_S`` is 0."""
    ws.send_json({"tutor": {"nobody": 1}})
    while "error" not in (message := receive(ws, timeout_s)):
        pass  # states pushed, "ignored" answers
    assert "nobody" in message["error"], message
