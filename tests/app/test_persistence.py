"""What the server keeps: worlds and learners across a restart, the record of every step, and replays of it.

A restart is a clean shutdown (leaving the ``TestClient`` context runs the lifespan's end: the store's last
flush) followed by a new application on the same database file. (``test_process.py`` kills a real server.)
"""

from __future__ import annotations

import json
import sqlite3
import threading
from functools import partial
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

import app.store
from app.ownership.batching import SNAPSHOT_TAUGHT_S
from alex import Alex
from app.ownership.clock import Clock
from app.ownership.registry import Registry
from app.store import Batch, Store
from app.worlds.step import Step

from tests.net import wait_until

from .support import agents, create, mountain_car_tutor, record, serve, step, teach_mountain_car, to_the_goal

#: tests.net's poller, with 10 s for what waits on a flush or a redraw
_until = partial(wait_until, timeout=10.0)

FEEDBACK = {"good", "no_good", "nothing", "none"}


def snapshot(client: TestClient, world_id: str, learner: str) -> dict[str, Any]:
    r = client.get(f"/api/worlds/{world_id}/learners/{learner}/snapshot")
    assert r.status_code == 200, r.text
    return r.json()


def flush(client: TestClient) -> None:
    """What every world of the server has pending, written now (what the store's flusher does every FLUSH_S)."""
    registry = client.app.state.registry
    registry.store.flush(registry.collect, registry.requeue)


def learned(client: TestClient, world_id: str) -> dict[str, Any]:
    """A world's state and, per learner, its snapshot and agents."""
    state = client.get(f"/api/worlds/{world_id}").json()
    return {"state": state, "snapshots": {n: snapshot(client, world_id, n) for n in state["learners"]},
            "agents": {n: agents(client, world_id, n) for n in state["learners"]}}


def test_a_taught_world_comes_back_after_a_restart(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 60)
        client.put(f"/api/worlds/{car}/mode", json={"mode": "autonomy"})
        arena = create(client, "arena", seed=4)["id"]
        step(client, arena, {"left": 70.0, "right": 40.0}, steps=12)
        step(client, arena, {"left": -30.0, "right": 30.0}, steps=4)
        create(client, "mountain_car", seed=9, realtime=True)
        before = {w: learned(client, w) for w in (car, arena)}
        records = {w: record(client, w) for w in (car, arena)}
        listed = [(w["id"], w["kind"], w["seed"], w["realtime"]) for w in client.get("/api/worlds").json()]

    with serve(tmp_path) as client:
        assert [(w["id"], w["kind"], w["seed"], w["realtime"]) for w in client.get("/api/worlds").json()] == listed
        for w in (car, arena):
            after = learned(client, w)
            assert after["snapshots"] == before[w]["snapshots"]
            assert after["agents"] == before[w]["agents"]
            # the whole state: mode, steps, where the car or the rover is, the inputs, the last actions
            assert after["state"] == before[w]["state"]
            assert record(client, w) == records[w]
        assert client.get(f"/api/worlds/{car}").json()["mode"] == "autonomy"

        # the world goes on where it was, and its record goes on after the old one
        state = step(client, car, steps=5)
        assert state["step"] == before[car]["state"]["step"] + 5
        steps = record(client, car)
        assert steps[:len(records[car])] == records[car]
        assert [s["seq"] for s in steps] == list(range(len(records[car]) + 5))
        assert [s["step"] for s in steps[-5:]] == list(range(60, 65))


def test_the_flusher_writes_without_being_asked(tmp_path: Path) -> None:
    """Steps reach the database within a flush period, with no request reading them (a kill loses at most
    one batch); the learners' snapshot follows on its own thread, within its pass and its due time."""
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 20)

        def saved() -> tuple[int, int]:  # read from the file, past the server (no request flushes it)
            db = sqlite3.connect(tmp_path / "t.db")
            try:
                (count,) = db.execute("SELECT COUNT(*) FROM steps WHERE world_id = ?", (car,)).fetchone()
                (snapshots,) = db.execute("SELECT COUNT(*) FROM snapshots WHERE world_id = ?", (car,)).fetchone()
            finally:
                db.close()
            return count, snapshots

        # The flusher is a thread of the server: polled for, within two of its periods (and a margin).
        wait_until(lambda: saved()[0] == 20, timeout=app.store.FLUSH_S * 2 + 0.3)
        wait_until(lambda: saved() == (20, 1), timeout=app.store.SNAPSHOT_PASS_S * 2 + SNAPSHOT_TAUGHT_S + 0.3)
        assert saved() == (20, 1)


def test_demonstrations_are_paged_in_order(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 20)
        step(client, car, steps=5)  # then alone
        url = f"/api/worlds/{car}/demonstrations"
        pages = [client.get(url, params={"offset": o, "limit": 10}).json() for o in (0, 10, 20, 30)]
        assert [(p["total"], p["offset"], p["limit"], len(p["steps"])) for p in pages] == \
            [(25, 0, 10, 10), (25, 10, 10, 10), (25, 20, 10, 5), (25, 30, 10, 0)]
        steps = [s for p in pages for s in p["steps"]]
        assert [s["seq"] for s in steps] == list(range(25)) and [s["step"] for s in steps] == list(range(25))
        default = client.get(url).json()
        assert default["offset"] == 0 and default["steps"] == steps  # default limit: more than 25
        assert client.get(url, params={"offset": 7, "limit": 3}).json()["steps"] == steps[7:10]

        for s in steps:
            assert set(s["observations"]) == {"position", "velocity"}
            assert set(s["tutor"]) == set(s["applied"]) == set(s["feedback"]) == {"motor"}
            assert s["feedback"]["motor"] in FEEDBACK
        first = steps[0]["observations"]
        assert first == {"position": -0.5, "velocity": 0.0}
        assert all(s["tutor"] == mountain_car_tutor(s["observations"]) for s in steps[:20])
        assert all(s["applied"] == s["tutor"] for s in steps[:20])
        assert all(s["tutor"] == {"motor": None} and s["feedback"]["motor"] in ("nothing", "none")
                   and s["applied"]["motor"] in (-1, 1) for s in steps[20:])  # the tutor idle, the learner acts
        assert steps[0]["feedback"]["motor"] == "no_good"  # nothing known yet: the tutor shows something new

        arena = create(client, "arena")["id"]
        step(client, arena, {"left": 50.0}, steps=3)
        for s in record(client, arena):
            assert set(s["tutor"]) == set(s["applied"]) == set(s["feedback"]) == {"left", "right"}
            assert s["tutor"] == {"left": 50.0, "right": None}


def blank(client: TestClient, kind: str, learner: str, seed: int = 0) -> dict[str, Any]:
    """The snapshot of a learner that has learned nothing (from a world made for it, then deleted)."""
    wid = create(client, kind, seed=seed)["id"]
    snap = snapshot(client, wid, learner)
    assert client.delete(f"/api/worlds/{wid}").status_code == 204
    assert snap["agents"] == []
    return snap


def test_replay_makes_the_same_learners(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        to_the_goal(client, car)
        client.post(f"/api/worlds/{car}/reset")
        step(client, car, steps=40)  # alone, after the demonstration
        original = learned(client, car)
        assert original["agents"]["motor"]

        r = client.put(f"/api/worlds/{car}/learners/motor/snapshot", json=blank(client, "mountain_car", "motor"))
        assert r.status_code == 200 and agents(client, car, "motor") == []
        r = client.post(f"/api/worlds/{car}/replay", json={})
        assert r.status_code == 200, r.text
        assert r.json()["agents"] == {"motor": len(original["agents"]["motor"])}
        assert agents(client, car, "motor") == original["agents"]["motor"]
        assert snapshot(client, car, "motor") == original["snapshots"]["motor"]
        # a replay leaves the world where it is, and is not recorded itself
        after = client.get(f"/api/worlds/{car}").json()
        assert (after["step"], after["position"], after["velocity"]) == \
            (original["state"]["step"], original["state"]["position"], original["state"]["velocity"])
        assert len(record(client, car)) == original["state"]["step"]
        assert client.post(f"/api/worlds/{car}/replay").status_code == 200  # the body is optional
        assert agents(client, car, "motor") == original["agents"]["motor"]

    with serve(tmp_path) as client:  # and from the record kept in the database
        client.put(f"/api/worlds/{car}/learners/motor/snapshot", json=blank(client, "mountain_car", "motor"))
        assert client.post(f"/api/worlds/{car}/replay", json={}).status_code == 200
        assert agents(client, car, "motor") == original["agents"]["motor"]


def test_replay_of_one_learner(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        arena = create(client, "arena", seed=2)["id"]
        step(client, arena, {"left": 80.0, "right": 40.0}, steps=20)
        step(client, arena, {"left": -40.0, "right": 40.0}, steps=8)
        step(client, arena, steps=10)
        original = learned(client, arena)
        assert original["agents"]["left"] and original["agents"]["right"]
        left_blank, right_blank = blank(client, "arena", "left", seed=2), blank(client, "arena", "right", seed=2)
        for name, snap in (("left", left_blank), ("right", right_blank)):
            assert client.put(f"/api/worlds/{arena}/learners/{name}/snapshot", json=snap).status_code == 200

        r = client.post(f"/api/worlds/{arena}/replay", json={"learner": "left"})
        assert r.status_code == 200, r.text
        assert agents(client, arena, "left") == original["agents"]["left"]
        assert snapshot(client, arena, "right") == right_blank  # the other is left alone
        r = client.post(f"/api/worlds/{arena}/replay", json={"learner": "right"})
        assert r.status_code == 200, r.text
        assert learned(client, arena)["snapshots"] == original["snapshots"]


def test_a_deleted_world_stays_deleted(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        kept = create(client, "mountain_car")["id"]
        gone = create(client, "mountain_car", seed=1)["id"]
        teach_mountain_car(client, gone, 10)
        teach_mountain_car(client, kept, 5)
        assert client.delete(f"/api/worlds/{gone}").status_code == 204
    with serve(tmp_path) as client:
        assert [w["id"] for w in client.get("/api/worlds").json()] == [kept]
        assert client.get(f"/api/worlds/{gone}").status_code == 404
        assert client.get(f"/api/worlds/{gone}/demonstrations").status_code == 404
        assert len(record(client, kept)) == 5
    with sqlite3.connect(tmp_path / "t.db") as db:
        assert db.execute("SELECT COUNT(*) FROM steps WHERE world_id = ?", (gone,)).fetchone() == (0,)
        assert db.execute("SELECT COUNT(*) FROM snapshots WHERE world_id = ?", (gone,)).fetchone() == (0,)


def test_a_batch_of_a_deleted_world_does_not_lose_the_others(tmp_path: Path) -> None:
    """A world deleted between a flush's collect and its write: the other worlds' steps are still written."""
    store = Store(str(tmp_path / "s.db"))
    try:
        for wid in ("a", "b"):
            store.add_world({"id": wid, "kind": "mountain_car", "seed": 0, "realtime": False}, "demonstration", 0.0)
        store.delete_world("a")
        rec = Step(0, "demonstration", {"position": -0.5}, {"motor": 1}, {"motor": 1}, {"motor": "no_good"})
        store.write([Batch("a", 0, [rec], "demonstration", 1, None, {"motor": {}}), Batch("b", 0, [rec, rec])])
        assert store.count("a") == 0 and store.count("b") == 2
    finally:
        store.close()


def test_a_snapshot_saved_again_loads_as_the_learner_is_its_memory_encoded_once_per_change(tmp_path: Path) -> None:
    """The store encodes a learner's memory of demonstrations again only when it changed: what it wrote
    must still load as the learner's snapshot, after acting (counters moved, memory the same) and after
    learning (memory changed)."""
    store = Store(str(tmp_path / "s.db"))
    try:
        store.add_world({"id": "w", "kind": "mountain_car", "seed": 0, "realtime": False}, "demonstration", 0.0)
        learner = Alex(seed=0)
        saved = lambda: store.load()[0].snapshots["motor"]  # noqa: E731
        for i in range(40):
            learner.step({"position": -0.5 + i / 100, "velocity": 0.0}, tutor_action=i % 3)
        first = learner.to_dict()
        store.write_snapshots("w", {"motor": first}, 40)
        assert saved() == json.loads(json.dumps(first))
        for _ in range(5):  # acting alone: the memory's lists are given again, the counters move
            learner.step({"position": -0.3, "velocity": 0.01})
        second = learner.to_dict()
        assert second["memory"]["x"] is first["memory"]["x"] and second != first
        store.write_snapshots("w", {"motor": second}, 45)
        assert saved() == json.loads(json.dumps(second))
        learner.step({"position": 0.2, "velocity": 0.02}, tutor_action=2)  # taught: the memory changed
        third = learner.to_dict()
        assert third["memory"]["x"] is not second["memory"]["x"]
        store.write_snapshots("w", {"motor": third}, 46)
        assert saved() == json.loads(json.dumps(third)) and saved() != json.loads(json.dumps(second))
    finally:
        store.close()


def test_a_replay_while_the_flusher_runs_does_not_deadlock(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The flusher takes its lock, then each world's; a replay holds its world and reads the record."""
    monkeypatch.setattr(app.store, "FLUSH_S", 0.0005)
    store = Store(str(tmp_path / "s.db"))
    registry = Registry(store)
    owner = registry.create("mountain_car", seed=0)
    owner.step(30, {"motor": 1})
    store.start(registry.collect)
    done: list[int] = []

    def replays() -> None:
        for _ in range(100):
            owner.replay()
        done.append(1)

    worker = threading.Thread(target=replays, daemon=True)
    worker.start()
    worker.join(20.0)
    assert done, "replay and flusher deadlocked"  # (the stuck threads are daemons: the run goes on)
    assert len(owner.world.learners["motor"].agents) > 0
    registry.stop()
    store.close()


def test_a_paused_real_time_world_stays_paused_after_a_restart(tmp_path: Path) -> None:
    clock = Clock(manual=True)
    with serve(tmp_path, clock) as client:
        world = create(client, "mountain_car", realtime=True)["id"]
        # In autonomy it runs with nobody at the controls (in demonstration it would wait, paused or not).
        client.put(f"/api/worlds/{world}/mode", json={"mode": "autonomy"})
        clock.advance(0.2)
        assert client.put(f"/api/worlds/{world}/paused", json={"paused": True}).json()["paused"] is True
        steps = client.get(f"/api/worlds/{world}").json()["step"]
        assert steps > 0
    clock = Clock(manual=True)
    with serve(tmp_path, clock) as client:
        state = client.get(f"/api/worlds/{world}").json()
        assert state["paused"] is True and state["mode"] == "autonomy"
        clock.advance(0.3)  # a running world would take 6 steps meanwhile (20 a second)
        assert client.get(f"/api/worlds/{world}").json()["step"] == state["step"] >= steps


def test_the_other_worlds_are_saved_while_a_long_replay_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A replay held the store's flush lock for its whole run (9.5-18.2 s for 50k records): nothing was saved
    meanwhile, and a ``kill -9`` then lost that much of every other world."""
    with serve(tmp_path) as client:
        store = client.app.state.registry.store
        car = create(client, "mountain_car")["id"]
        other = create(client, "mountain_car", seed=1)["id"]
        step(client, car, {"motor": 1}, steps=300)
        slow, started, released = store.records, threading.Event(), threading.Event()

        def records(world_id: str, *args: Any, **kwargs: Any):  # the recorded demonstration, read slowly:
            for r in slow(world_id, *args, **kwargs):      # its first record held until the test has looked
                if world_id == car and not started.is_set():
                    started.set()
                    released.wait(20)
                yield r

        monkeypatch.setattr(store, "records", records)
        replay = threading.Thread(target=lambda: client.post(f"/api/worlds/{car}/replay", json={}))
        replay.start()
        try:
            assert started.wait(10)
            step(client, other, {"motor": -1}, steps=5)
            # A flush, as the flusher's (a thread: one that waited for the replay would never end here).
            flusher = threading.Thread(target=flush, args=(client,), daemon=True)
            flusher.start()
            flusher.join(10)
            assert replay.is_alive()  # still reading the record
            saved_during_replay = not flusher.is_alive() and sum(1 for _ in slow(other)) == 5
        finally:
            released.set()
            replay.join(20)
        assert saved_during_replay
        assert len(record(client, car)) == 300


def test_resets_of_a_running_real_time_world_keep_one_step_per_record(tmp_path: Path) -> None:
    """Resetting a real-time arena in the middle of its decision period left the decision recorded and the step
    not counted: 100 resets, 74 records sharing a step number."""
    clock = Clock(manual=True)
    with serve(tmp_path, clock, rates={"arena": 200.0, "mountain_car": 20.0}) as client:
        arena = create(client, "arena", realtime=True)["id"]
        client.put(f"/api/worlds/{arena}/mode", json={"mode": "autonomy"})  # it runs with nobody at the controls
        part = 1.0 / (200.0 * 5)  # a tick: the arena's period (5 ms) is 5 parts
        for i in range(60):
            assert client.post(f"/api/worlds/{arena}/reset", json={}).status_code == 200
            clock.advance((6 + i % 5) * part)  # 6 to 10 parts: the next reset at every point of a period
        state = client.put(f"/api/worlds/{arena}/paused", json={"paused": True}).json()
        steps = [r["step"] for r in record(client, arena)]
        assert len(steps) > 60  # it ran between the resets
        assert len(set(steps)) == len(steps)
        assert state["step"] in (len(steps), len(steps) - 1)  # the last period may have been begun, not ended


def _read_only(store: Store, on: bool) -> None:
    """Make the database refuse every write, as a read-only file or a full disk does (the same sqlite3 error)."""
    with store._lock:
        store._db.execute(f"PRAGMA query_only = {int(on)}")


def test_a_database_that_cannot_be_written_is_reported_and_changes_are_refused(tmp_path: Path) -> None:
    """An unwritable database was not reported: /health said ok, steps answered 200 and were not saved, and a
    DELETE that failed to persist came back after a restart."""
    with serve(tmp_path) as client:
        store = client.app.state.registry.store
        car = create(client, "mountain_car")["id"]
        step(client, car, {"motor": 1}, steps=10)
        assert client.get("/api/health").json() == {"status": "ok"}
        _read_only(store, True)
        step(client, car, {"motor": 1}, steps=5)  # taken before the failure is known: kept in memory
        assert _until(lambda: client.get("/api/health").status_code == 503)
        health = client.get("/api/health").json()
        assert health["status"] == "failing" and "readonly" in health["detail"]
        before = client.get(f"/api/worlds/{car}").json()
        for method, path, body in [("POST", f"/api/worlds/{car}/step", {"tutor": {"motor": 1}}),
                                   ("POST", "/api/worlds", {"kind": "arena"}), ("DELETE", f"/api/worlds/{car}", None),
                                   ("POST", f"/api/worlds/{car}/reset", {})]:
            r = client.request(method, path, json=body)
            assert r.status_code == 503 and "cannot be written" in r.json()["detail"], (method, path, r.text)
        assert client.get(f"/api/worlds/{car}").json() == before
        assert [w["id"] for w in client.get("/api/worlds").json()] == [car]
        _read_only(store, False)
        assert _until(lambda: client.get("/api/health").status_code == 200)
        assert _until(lambda: len(record(client, car)) == 15)  # what waited in memory is written
        assert client.delete(f"/api/worlds/{car}").status_code == 204
    with serve(tmp_path) as client:
        assert client.get("/api/worlds").json() == []


def test_a_delete_the_database_refuses_leaves_the_world(tmp_path: Path) -> None:
    """Even when the failure is found by the delete itself (no write failed before)."""
    with serve(tmp_path) as client:
        store = client.app.state.registry.store
        car = create(client, "mountain_car")["id"]
        _read_only(store, True)
        r = client.delete(f"/api/worlds/{car}")
        assert r.status_code == 503 and "readonly" in r.json()["detail"]
        assert [w["id"] for w in client.get("/api/worlds").json()] == [car]
        _read_only(store, False)
    with serve(tmp_path) as client:
        assert [w["id"] for w in client.get("/api/worlds").json()] == [car]


def test_learners_that_only_act_are_not_rewritten_at_every_flush(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every 0.5 s flush re-serialised every learner of every world that ticked, even one that learned nothing
    (16 worlds of 1k-agent learners: 559-610 ms per flush, longer than the period). Now a learner is written
    when it is due after it may have learned, or every SNAPSHOT_EVERY_S while it only acts; a clean stop
    writes it all."""
    from alex import Alex

    import app.ownership.batching

    monkeypatch.setattr(app.ownership.batching, "SNAPSHOT_EVERY_S", 1000.0)
    monkeypatch.setattr(app.ownership.batching, "SNAPSHOT_TAUGHT_S", 0.0)  # taught: due at the next pass
    written: list[int] = []
    to_dict = Alex.to_dict
    monkeypatch.setattr(Alex, "to_dict", lambda self: written.append(1) or to_dict(self))
    with serve(tmp_path) as client:
        registry = client.app.state.registry

        def save() -> None:  # what the store's snapshot thread does every SNAPSHOT_PASS_S
            flush(client)
            registry.save_learners()

        car = create(client, "mountain_car")["id"]
        step(client, car, {"motor": 1}, steps=5)
        save()
        assert len(record(client, car)) == 5
        save()
        taught = len(written)
        assert taught >= 1
        for _ in range(4):  # the tutor idle: the learner acts, for several passes
            step(client, car, steps=3)
            save()
        assert len(record(client, car)) == 17  # the decisions are recorded all the same
        assert len(written) == taught
        step(client, car, {"motor": -1})  # taught again: written at the next pass
        save()
        assert len(written) > taught
        state = step(client, car, steps=2)
    with serve(tmp_path) as client:  # the clean stop wrote what it had only done, too
        again = client.get(f"/api/worlds/{car}").json()
        assert again["step"] == state["step"]
        assert client.get(f"/api/worlds/{car}/learners/motor/snapshot").json()["steps"] == state["step"]


class FakeClock:
    """A monotonic clock a test moves by hand."""

    def __init__(self, now: float = 1000.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def _remove_database(db: Path) -> None:
    for suffix in ("", "-wal", "-shm"):
        Path(f"{db}{suffix}").unlink(missing_ok=True)


@pytest.mark.parametrize("back", ["while it runs", "at the stop"])
def test_a_database_deleted_under_a_running_server_is_reported_and_nothing_acknowledged_is_lost(
        tmp_path: Path, back: str) -> None:
    """Removing the database files while a world was taught: health said ok, steps and new worlds were
    acknowledged, and a restart found a fresh, empty database. Now the store notices that the file it has
    open is no longer at its path, reports it (503, as for a read-only database), refuses changes, and
    writes what it holds (read from the file it still has open) back to the path: on its next probe, or
    at the clean stop; a restart finds everything that was acknowledged."""
    db = tmp_path / "t.db"
    with serve(tmp_path) as client:
        store = client.app.state.registry.store
        store.clock = clock = FakeClock()
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 30)
        assert len(record(client, car)) == 30  # written: reading the record flushes
        _remove_database(db)
        health = client.get("/api/health")
        assert health.status_code == 503, health.text
        assert health.json()["status"] == "failing" and "removed" in health.json()["detail"]
        assert str(db) in health.json()["detail"]
        before = client.get(f"/api/worlds/{car}").json()
        for method, path, body in [("POST", f"/api/worlds/{car}/step", {"tutor": {"motor": 1}}),
                                   ("POST", "/api/worlds", {"kind": "arena"}), ("DELETE", f"/api/worlds/{car}", None),
                                   ("POST", f"/api/worlds/{car}/reset", {})]:
            r = client.request(method, path, json=body)
            assert r.status_code == 503 and "removed" in r.json()["detail"], (method, path, r.text)
        assert client.get(f"/api/worlds/{car}").json() == before
        assert [w["id"] for w in client.get("/api/worlds").json()] == [car]
        assert not db.exists()  # nothing is written to nowhere, nor yet anywhere
        if back == "while it runs":
            clock.now += app.store.PROBE_S  # the store's next probe writes its copy back to the path
            assert client.get("/api/health").json() == {"status": "ok"}
            assert db.exists()
            teach_mountain_car(client, car, 10)
            assert len(record(client, car)) == 40
        taught = learned(client, car)
    with serve(tmp_path) as client:
        assert [w["id"] for w in client.get("/api/worlds").json()] == [car]
        assert learned(client, car) == taught
        assert len(record(client, car)) == (40 if back == "while it runs" else 30)


def test_a_database_replaced_under_a_running_server_is_left_alone(tmp_path: Path) -> None:
    """Another file at the path (a backup copied back, a fresh database) is not the server's to overwrite:
    changes are refused until it is moved away, and then the server writes its own back."""
    db = tmp_path / "t.db"
    with serve(tmp_path) as client:
        store = client.app.state.registry.store
        store.clock = clock = FakeClock()
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 12)
        assert len(record(client, car)) == 12
        _remove_database(db)
        other = sqlite3.connect(db)
        other.execute("CREATE TABLE mine (x)")
        other.commit()
        other.close()
        clock.now += app.store.PROBE_S
        health = client.get("/api/health")
        assert health.status_code == 503 and "replaced" in health.json()["detail"], health.text
        assert client.post(f"/api/worlds/{car}/step", json={}).status_code == 503
        with sqlite3.connect(db) as other:  # left as it was
            assert [r[0] for r in other.execute("SELECT name FROM sqlite_master")] == ["mine"]
        db.rename(tmp_path / "someone-elses.db")
        clock.now += app.store.PROBE_S
        assert client.get("/api/health").json() == {"status": "ok"}
        step(client, car, {"motor": 1})
        taught = learned(client, car)
    with serve(tmp_path) as client:
        assert learned(client, car) == taught and len(record(client, car)) == 13


def test_the_creation_marks_and_the_trail_come_back_after_a_restart(tmp_path: Path) -> None:
    """What the UI draws over a world (where agents were created, the recent trail) is the world's: a page
    opened anew, or a server restarted, finds them as they were; forgetting the learners clears the marks."""
    with serve(tmp_path) as client:
        arena = create(client, "arena", seed=4)["id"]
        step(client, arena, {"left": 70.0, "right": 40.0}, steps=12)
        step(client, arena, {"left": -30.0, "right": 30.0}, steps=4)
        owner = client.app.state.registry.get(arena)
        marks, trail = owner.marks(), owner.trail()
        assert len(marks) > 0 and len(trail) >= 16
    with serve(tmp_path) as client:
        owner = client.app.state.registry.get(arena)
        for kept, was in ((owner.marks(), marks), (owner.trail(), trail)):
            assert len(kept) == len(was) and all(p == pytest.approx(q, abs=1e-5) for p, q in zip(kept, was))
        assert client.post(f"/api/worlds/{arena}/learners/forget").status_code == 200
        assert owner.marks() == []
    with serve(tmp_path) as client:
        assert client.app.state.registry.get(arena).marks() == []


def test_a_world_of_a_database_without_marks_starts_with_none(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        arena = create(client, "arena", seed=4)["id"]
        step(client, arena, {"left": 70.0, "right": 40.0}, steps=6)
    with sqlite3.connect(tmp_path / "t.db") as db:  # as an older server left it: no marks column
        db.execute("ALTER TABLE worlds DROP COLUMN marks")
    with serve(tmp_path) as client:
        owner = client.app.state.registry.get(arena)
        assert owner.marks() == [] and len(owner.trail()) == 1  # only where it is now
        step(client, arena, {"left": 70.0, "right": 40.0}, steps=2)
        assert len(owner.trail()) == 3


def test_a_restart_learns_again_the_records_its_snapshot_had_not(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Snapshots are written apart from the records, less often: a server killed after its records were
    written but before its learners' next snapshot comes back with the snapshot, then the records after
    it learned again in order: the very learner it had."""
    from app.ownership.owner import WorldOwner

    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 30)
        client.app.state.registry.save_learners(force=True)  # its snapshot: learned from records 0-29
        monkeypatch.setattr(WorldOwner, "save_learners", lambda self, force=False: False)  # none after: a kill
        teach_mountain_car(client, car, 25)
        step(client, car, steps=5)  # the learner acts alone too: what it counts is learned again as well
        live = client.get(f"/api/worlds/{car}/learners/motor/snapshot").json()
    with sqlite3.connect(tmp_path / "t.db") as db:
        (upto,) = db.execute("SELECT upto FROM snapshots WHERE world_id = ?", (car,)).fetchone()
    assert upto == 30
    monkeypatch.undo()
    with serve(tmp_path) as client:
        assert client.get(f"/api/worlds/{car}/learners/motor/snapshot").json() == live


def test_records_are_written_while_a_snapshot_is_still_being_written(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A batch re-encoded the learners' snapshots in the same transaction as the records: with an 18k-agent
    learner (half a second to write) 21-42 acknowledged steps, up to 2.9 s old, were lost at a kill. The
    records are flushed on their own thread: a snapshot stuck being written holds none of them up."""
    writing, go_on = threading.Event(), threading.Event()
    real = Store.write_snapshots

    def stuck(self: Store, *args: Any, **kwargs: Any) -> None:
        writing.set()
        assert go_on.wait(30)
        real(self, *args, **kwargs)

    monkeypatch.setattr(Store, "write_snapshots", stuck)
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 10)
        assert writing.wait(10)  # the snapshot thread is in its write
        teach_mountain_car(client, car, 10)

        def saved() -> int:
            with sqlite3.connect(tmp_path / "t.db") as db:
                return db.execute("SELECT COUNT(*) FROM steps WHERE world_id = ?", (car,)).fetchone()[0]

        try:
            wait_until(lambda: saved() == 20, timeout=app.store.FLUSH_S * 4 + 1)
            assert saved() == 20
        finally:
            go_on.set()


def test_a_saved_snapshot_this_version_refuses_is_rebuilt_from_the_record(tmp_path: Path,
                                                                          caplog: pytest.LogCaptureFixture) -> None:
    """A learner saved with domains past the doubles (loaded before they were refused) made the server's
    policy maps fail for good: at a restart it is taught its whole record again, and the log says so."""
    with serve(tmp_path) as client:
        car = create(client, "mountain_car")["id"]
        teach_mountain_car(client, car, 40)
        good = client.get(f"/api/worlds/{car}/learners/motor/snapshot").json()
    bad = json.loads(json.dumps(good))
    bad["signals"]["low"], bad["signals"]["high"] = [-1e308, -1e308], [1e308, 1e308]
    with sqlite3.connect(tmp_path / "t.db") as db:
        db.execute("UPDATE snapshots SET snapshot = ? WHERE world_id = ?", (json.dumps(bad), car))
    with caplog.at_level("ERROR"), serve(tmp_path) as client:
        assert client.get(f"/api/worlds/{car}/learners/motor/snapshot").json()["agents"] == good["agents"]
        r = client.get(f"/api/worlds/{car}/learners/motor/policy", params={"x": "position", "y": "velocity"})
        assert r.status_code == 200
    assert any("cannot be read" in m and "whole record again" in m for m in caplog.messages), caplog.messages
