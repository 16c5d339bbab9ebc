"""The real ``alex-server`` process: what it learned survives a ``kill -9``.

A Mountain Car world is taught the paper's tutor over HTTP until the car is at the goal; the learner's agents
and its policy on a 20 x 20 grid are recorded; after the store's flush (every 0.5 s) the process is killed
with SIGKILL and started again on the same database: the world is back, with the same agents and the same
policy. Servers listen on 127.0.0.1 only, on free ports; every wait is bounded (a poll of what is awaited:
the server healthy, the world saved in its database) and the processes are always killed.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx

from tests.app.support import mountain_car_tutor
from tests.net import free_port, wait_until

ROOT = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 30.0
MAX_STEPS = 2000  # the tutor brings the car to the goal in about 120 decisions


def start_server(db: Path, log: Path) -> tuple[subprocess.Popen, str]:
    """``alex-server --no-ui`` on a free loopback port; returns the process and its base URL once healthy."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("ALEX_TOKEN", "ALEX_DB")}
    out = log.open("ab")
    proc = subprocess.Popen([sys.executable, "-m", "app.main", "--host", "127.0.0.1", "--port", str(port),
                             "--no-ui", "--db", str(db)], cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
    out.close()
    url = f"http://127.0.0.1:{port}"

    def healthy() -> bool:
        if proc.poll() is not None:
            raise AssertionError(f"alex-server exited with {proc.returncode}:\n{log.read_text(errors='replace')}")
        try:
            return httpx.get(f"{url}/api/health", timeout=1.0).json() == {"status": "ok"}
        except httpx.HTTPError:
            return False

    if wait_until(healthy, timeout=START_TIMEOUT_S):
        return proc, url
    proc.kill()
    raise AssertionError(f"alex-server not healthy after {START_TIMEOUT_S} s:\n{log.read_text(errors='replace')}")


def kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)


def saved(db: Path, world_id: str) -> tuple[int, int, int] | None:
    """What the server's database holds of the world (read past the server, which may be writing): its step
    count, its recorded steps and the motor learner's steps in its saved snapshot; ``None``: not yet there."""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            world = con.execute("SELECT steps FROM worlds WHERE id = ?", (world_id,)).fetchone()
            (records,) = con.execute("SELECT COUNT(*) FROM steps WHERE world_id = ?", (world_id,)).fetchone()
            snap = con.execute("SELECT json_extract(snapshot, '$.steps') FROM snapshots WHERE world_id = ? AND "
                               "learner = 'motor'", (world_id,)).fetchone()
        finally:
            con.close()
    except sqlite3.Error:
        return None
    return None if world is None or snap is None else (world[0], records, snap[0])


def learned(client: httpx.Client, world_id: str) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, Any]]:
    """The world's state, the motor learner's agents and its policy on a 20 x 20 grid."""
    state = client.get(f"/api/worlds/{world_id}")
    agents = client.get(f"/api/worlds/{world_id}/learners/motor/agents")
    policy = client.get(f"/api/worlds/{world_id}/learners/motor/policy",
                        params={"x": "position", "y": "velocity", "nx": 20, "ny": 20})
    for r in (state, agents, policy):
        assert r.status_code == 200, r.text
    return state.json(), agents.json(), policy.json()


def test_what_was_taught_survives_a_kill(tmp_path: Path) -> None:
    db, log = tmp_path / "alex.db", tmp_path / "server.log"
    procs: list[subprocess.Popen] = []
    try:
        proc, url = start_server(db, log)
        procs.append(proc)
        # What a newcomer reads first: where the API, its docs and the drive page are.
        assert f"ALEX server on {url} (API docs at {url}/docs, drive page at {url}/static/drive.html)" in \
            log.read_text(errors="replace")
        with httpx.Client(base_url=url, timeout=10.0) as client:
            defaults = client.get("/api/worlds").json()
            assert [(w["id"], w["realtime"]) for w in defaults] == [
                ("mountain-car-1", True), ("arena-2", True), ("pendulum-3", True)]
            r = client.post("/api/worlds", json={"kind": "mountain_car", "seed": 0})
            assert r.status_code == 201, r.text
            state = r.json()
            world_id = state["id"]
            for _ in range(MAX_STEPS):  # the paper's tutor: push the way the car already goes
                r = client.post(f"/api/worlds/{world_id}/step",
                                json={"tutor": mountain_car_tutor(state["observations"])})
                assert r.status_code == 200, r.text
                state = r.json()
                if state["done"]:
                    break
            assert state["done"] and state["position"] >= 0.6, state
            before, agents, policy = learned(client, world_id)
            assert agents and before["agents"]["motor"] == len(agents)
            assert len(policy["x"]) == len(policy["y"]) == 20 and len(policy["actions"]) == 20
            assert {a for row in policy["actions"] for a in row} - {None} <= {-1, 0, 1}
            assert any(a is not None for row in policy["actions"] for a in row)
        # The store's flusher (every 0.5 s, in the server's process) has written all of it: then the kill.
        taught = (before["step"],) * 3
        assert wait_until(lambda: saved(db, world_id) == taught, timeout=10.0), saved(db, world_id)
        kill(proc)
        assert proc.returncode == -signal.SIGKILL

        proc, url = start_server(db, log)
        procs.append(proc)
        with httpx.Client(base_url=url, timeout=10.0) as client:
            ids = sorted(w["id"] for w in client.get("/api/worlds").json())
            assert ids == sorted([w["id"] for w in defaults] + [world_id])  # nothing new on a database in use
            after, agents_after, policy_after = learned(client, world_id)
            assert agents_after == agents
            assert policy_after == policy
            for key in ("kind", "seed", "realtime", "step", "done", "mode", "position", "velocity", "agents"):
                assert after[key] == before[key], key
    finally:
        for p in procs:
            kill(p)
