"""A world whose learners are ``alex-device`` processes on a broker, run by the server: taught and read
over the API exactly like an in-process world, and the same learners for the same teaching."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from alex import Alex
from app.ownership.clock import Clock
from app.worlds.device_team import DeviceTeam
from app.ownership.registry import Registry
from app.store import Store
from tests.net import until

from .support import create, serve, sync

TUTOR = [{"left": 80.0, "right": 20.0}, {"left": -50.0, "right": 60.0}, {"left": 40.0, "right": 40.0}]


def teach(client, wid, n=60):
    for i in range(n):
        r = client.post(f"/api/worlds/{wid}/step", json={"tutor": TUTOR[(i // 20) % 3]})
        assert r.status_code == 200, r.text
    return client.post(f"/api/worlds/{wid}/step", json={"steps": 20}).json()


def snapshot(client, wid, name):
    return client.get(f"/api/worlds/{wid}/learners/{name}/snapshot").json()


def test_a_device_world_is_taught_like_an_in_process_one_and_learns_the_same(tmp_path: Path, broker) -> None:
    with serve(tmp_path, broker=broker.url()) as client:
        here = create(client, "arena", seed=4)
        there = create(client, "arena", seed=4, devices=True)
        assert here["devices"] is None
        assert there["devices"]["online"] == {"left": True, "right": True}
        a, b = teach(client, here["id"]), teach(client, there["id"])
        assert b["devices"]["late"] == {"left": 0, "right": 0}
        assert a["actions"] == b["actions"] and a["agents"] == b["agents"] and a["observations"] == b["observations"]
        # What the UI and the API read of a learner is the device's own (at most a second old).
        until(lambda: all(snapshot(client, there["id"], n) == snapshot(client, here["id"], n) for n in ("left", "right")),
              what="the devices' snapshots matching the in-process learners")
        for name in ("left", "right"):
            agents_here = client.get(f"/api/worlds/{here['id']}/learners/{name}/agents").json()
            agents_there = client.get(f"/api/worlds/{there['id']}/learners/{name}/agents").json()
            assert agents_here == agents_there
        q = {"x": "green_distance", "y": "green_angle", "nx": 8, "ny": 8}
        assert (client.get(f"/api/worlds/{there['id']}/learners/left/policy", params=q).json()
                == client.get(f"/api/worlds/{here['id']}/learners/left/policy", params=q).json())
        # The devices keep their learners in their own files.
        folder = tmp_path / "t.db-devices" / there["id"]
        until(lambda: (folder / "left.json").exists() and
              json.loads((folder / "left.json").read_text()) == snapshot(client, here["id"], "left"),
              what="the device saving its snapshot")


def test_forget_replay_and_a_snapshot_put_reach_the_devices(tmp_path: Path, broker) -> None:
    with serve(tmp_path, broker=broker.url()) as client:
        wid = create(client, "arena", seed=1, devices=True)["id"]
        teach(client, wid)
        until(lambda: snapshot(client, wid, "left")["steps"] == 80, what="the last agents")
        taught = snapshot(client, wid, "left")
        assert taught["agents"]
        assert client.post(f"/api/worlds/{wid}/learners/forget", json={}).status_code == 200
        until(lambda: snapshot(client, wid, "left")["agents"] == [], what="the devices forgetting")
        assert client.get(f"/api/worlds/{wid}").json()["agents"] == {"left": 0, "right": 0}
        assert client.post(f"/api/worlds/{wid}/replay", json={}).status_code == 200
        replayed = Alex.from_dict(snapshot(client, wid, "left"))
        assert len(replayed.agents) == len(taught["agents"])
        # The next decision is the device's, from the replayed learner.
        after = client.post(f"/api/worlds/{wid}/step", json={"tutor": {"left": 80.0, "right": 20.0}}).json()
        assert after["devices"]["late"] == {"left": 0, "right": 0}
        # A bad snapshot is refused and changes nothing, on the device either.
        r = client.put(f"/api/worlds/{wid}/learners/left/snapshot", json={"agents": 3})
        assert r.status_code == 422
        # The device's learner, asked for after the refusal: anything sent to it before (on the same topic,
        # from the same client: in order) has reached it first.
        link = client.app.state.registry.get(wid).world.team.link
        assert len(json.loads(link.fetch_agents("left"))["agents"]) == after["agents"]["left"]
        assert len(snapshot(client, wid, "left")["agents"]) == after["agents"]["left"]


def test_a_device_world_comes_back_after_a_restart_with_its_devices(tmp_path: Path, broker) -> None:
    with serve(tmp_path, broker=broker.url()) as client:
        wid = create(client, "arena", seed=2, devices=True)["id"]
        teach(client, wid)
        # The devices have published their learners after all 80 decisions.
        until(lambda: all(snapshot(client, wid, n)["steps"] == 80 for n in ("left", "right")), what="the last agents")
        before = {n: snapshot(client, wid, n) for n in ("left", "right")}
    with serve(tmp_path, broker=broker.url()) as client:
        state = client.get(f"/api/worlds/{wid}").json()
        assert state["devices"]["online"] == {"left": True, "right": True}
        until(lambda: {n: snapshot(client, wid, n) for n in ("left", "right")} == before,
              what="the restarted devices publishing their saved learners")
        assert client.post(f"/api/worlds/{wid}/step", json={}).status_code == 200


def test_a_device_world_needs_a_broker_and_says_so(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        r = client.post("/api/worlds", json={"kind": "arena", "devices": True})
        assert r.status_code == 422 and "--broker" in r.json()["detail"]
        assert client.get("/api/worlds").json() == []


def test_deleting_a_device_world_stops_its_devices_and_removes_their_files(tmp_path: Path, broker) -> None:
    with serve(tmp_path, broker=broker.url()) as client:
        wid = create(client, "mountain_car", seed=0, devices=True)["id"]
        folder = tmp_path / "t.db-devices" / wid
        assert (folder / "motor.json").exists()
        assert client.delete(f"/api/worlds/{wid}").status_code == 204
        assert not folder.exists()


def test_a_real_time_device_world_is_taught_live_over_the_websocket(tmp_path: Path, broker,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The drive page's way: a live tutor holds the wheels, the devices learn it, then drive in autonomy.
    On a manual clock: 2.5 s of it are 10 decisions (4 a second), each waiting for the devices' answers."""
    monkeypatch.setattr("app.api.routes.live.TELL_EVERY_S", 0.0)  # :func:`sync`'s every message answered
    clock = Clock(manual=True)
    with serve(tmp_path, clock, broker=broker.url()) as client:
        wid = create(client, "arena", seed=3, realtime=True, devices=True)["id"]
        with client.websocket_connect(f"/api/worlds/{wid}/live") as ws:
            for _ in range(25):  # held every 0.1 s of the clock, each taken before it moves on
                ws.send_json({"tutor": {"left": 70.0, "right": 40.0}, "source": "gamepad"})
                sync(ws)
                clock.advance(0.1)
            ws.send_json({"tutor": None})
            sync(ws)
        client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
        clock.advance(1.0)
        state = client.get(f"/api/worlds/{wid}").json()
        records = client.get(f"/api/worlds/{wid}/demonstrations", params={"limit": 100}).json()["steps"]
    taught = [r for r in records if r["tutor"]["left"] is not None]
    alone = [r for r in records if r["mode"] == "autonomy"]
    assert len(taught) >= 5 and len(alone) >= 2
    assert all(r["applied"] == {"left": 70.0, "right": 40.0} for r in taught)
    assert all(r["applied"] == {"left": 70.0, "right": 40.0} for r in alone)  # what it was shown, done alone
    # (A late decision would have kept the same held command: how many were late is not asserted here.)
    assert state["agents"]["left"] > 0 and state["devices"]["online"] == {"left": True, "right": True}


def test_a_database_from_before_devices_brings_its_worlds_back_in_process(tmp_path: Path) -> None:
    """An older server's worlds table has no devices column: opening it adds it, every world in process."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        client.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 1}})
    db = sqlite3.connect(tmp_path / "t.db")
    db.execute("ALTER TABLE worlds DROP COLUMN devices")
    db.commit()
    db.close()
    with serve(tmp_path) as client:
        state = client.get(f"/api/worlds/{wid}").json()
        assert state["devices"] is None and state["agents"] == {"motor": 1}
    db = sqlite3.connect(tmp_path / "t.db")
    assert "devices" in {row[1] for row in db.execute("PRAGMA table_info(worlds)")}
    db.close()


def test_a_device_world_whose_broker_is_gone_stops_the_server_saying_so(tmp_path: Path, broker) -> None:
    with serve(tmp_path, broker=broker.url()) as client:
        wid = create(client, "mountain_car", devices=True)["id"]
    broker.stop()
    store = Store(str(tmp_path / "t.db"))
    try:
        gone = Registry(store, broker=broker.broker(), devices_folder=tmp_path / "t.db-devices")
        with pytest.raises(SystemExit, match=f"world {wid}'s learners are devices on mqtt://127.0.0.1:{broker.port}"):
            gone.restore()
        with pytest.raises(SystemExit, match="start the server with --broker"):
            Registry(store).restore()
    finally:
        store.close()


def test_devices_left_by_a_killed_server_are_taken_back_not_started_twice(tmp_path: Path, broker) -> None:
    """A server killed with kill -9 leaves its devices running; the next one finds them online and uses them."""
    learners = {"motor": Alex(seed=0, action_space=(-1, 0, 1))}
    first = DeviceTeam(broker.broker(), "car-9", learners, tmp_path / "car-9").start()
    orphans = dict(first.procs)
    first.link.close()  # the server is gone without a word; its device processes go on
    second = DeviceTeam(broker.broker(), "car-9", learners, tmp_path / "car-9").start()
    try:
        assert second.adopted == {"motor"} and second.procs == {}
        asked = second.ask({"position": -0.5, "velocity": 0.0}, {"motor": 1}, {})
        asked.wait()
        assert asked.applied()["motor"] == 1
    finally:
        second.close()
    assert orphans["motor"].wait(10) == 0  # stopped with the world's other devices, its file saved


def test_a_device_is_not_online_for_a_server_away_from_the_broker() -> None:
    """The world's state said ``online: true`` for devices whose broker the server had lost
    (``connected: false``): the last status it heard was taken as news. Both now agree. No broker needed:
    the link below never connects."""
    from devices.topics import Broker

    team = DeviceTeam(Broker.parse("mqtt://127.0.0.1:1"), "w", {"left": Alex(), "right": Alex()}, None)
    team.link.status.update({"left": {"online": True}, "right": {"online": False}})
    status = team.status()
    assert status["connected"] is False
    assert status["online"] == {"left": False, "right": False}
    team.link.close()
