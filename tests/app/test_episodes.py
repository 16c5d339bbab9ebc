"""Episodes (the record cut at each reset or pause), discarding one, and forgetting: LeRobot's
re-record and discard, over the REST routes."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from .support import agents, create, everything, mountain_car_tutor, record, serve, step


def teach(client: TestClient, wid: str, steps: int, motor: int | None = None) -> dict[str, Any]:
    """``steps`` demonstrations: always ``motor``, or (``None``) the paper's tutor."""
    state = client.get(f"/api/worlds/{wid}").json()
    for _ in range(steps):
        state = step(client, wid, {"motor": motor} if motor is not None else mountain_car_tutor(state["observations"]))
    return state


def episodes(client: TestClient, wid: str) -> list[dict[str, Any]]:
    r = client.get(f"/api/worlds/{wid}/episodes")
    assert r.status_code == 200, r.text
    return r.json()


def test_a_reset_or_a_pause_ends_an_episode_and_each_is_summed_up(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        assert episodes(client, wid) == []
        teach(client, wid, 5, 1)
        client.post(f"/api/worlds/{wid}/reset")
        client.post(f"/api/worlds/{wid}/reset")  # an empty episode is no episode
        teach(client, wid, 3, -1)
        client.put(f"/api/worlds/{wid}/paused", json={"paused": True})
        client.put(f"/api/worlds/{wid}/paused", json={"paused": False})
        client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
        step(client, wid, {"motor": 0})  # a correction
        step(client, wid)  # ALEX alone
        found = episodes(client, wid)
        assert [(e["episode"], e["steps"], e["demonstrated"], e["corrected"], e["current"]) for e in found] == [
            (0, 5, 5, 0, False), (1, 3, 3, 0, False), (2, 2, 0, 1, True)]
        assert (found[1]["first_step"], found[1]["last_step"]) == (5, 7)  # the world's steps, counted on
        assert found[0]["seconds"] is None  # stepped by hand: no real-time length
        assert [s["episode"] for s in record(client, wid)] == [0] * 5 + [1] * 3 + [2] * 2
        assert client.get(f"/api/worlds/{wid}").json()["episode"] == 2


def test_an_episodes_tally_is_what_the_kind_counted_during_it(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "arena")["id"]
        owner = client.app.state.registry.get(wid)
        step(client, wid, {"left": 50, "right": 50}, steps=3)
        with owner.lock:
            owner.world.env.boxes += 2  # as if two boxes had been brought in meanwhile
        step(client, wid, {"left": 50, "right": 50}, steps=3)
        client.post(f"/api/worlds/{wid}/reset")
        step(client, wid, {"left": 50, "right": 50}, steps=2)
        assert [e["tally"] for e in episodes(client, wid)] == [{"boxes": 2}, {"boxes": 0}]


def test_discarding_an_episode_leaves_the_learners_a_replay_of_the_rest_would_make(tmp_path: Path) -> None:
    """The learners after a discard are those a fresh world of the same seed learns from the episodes
    kept, and nothing of the discarded one is left."""
    with serve(tmp_path) as client:
        taught, control = create(client, "mountain_car", seed=3)["id"], create(client, "mountain_car", seed=3)["id"]
        teach(client, taught, 40)
        client.post(f"/api/worlds/{taught}/reset")
        teach(client, taught, 30, 0)  # a bad stretch: always neutral
        client.post(f"/api/worlds/{taught}/reset")
        teach(client, taught, 40)
        assert any(a["action"] == 0 for a in agents(client, taught, "motor"))

        teach(client, control, 40)
        client.post(f"/api/worlds/{control}/reset")
        teach(client, control, 40)

        r = client.delete(f"/api/worlds/{taught}/episodes/1")
        assert r.status_code == 200, r.text
        assert [e["episode"] for e in episodes(client, taught)] == [0, 2]
        assert {s["episode"] for s in record(client, taught)} == {0, 2}
        kept = agents(client, taught, "motor")
        assert kept and kept == agents(client, control, "motor")
        assert all(a["action"] != 0 for a in kept)
        snapshot = lambda w: client.get(f"/api/worlds/{w}/learners/motor/snapshot").json()  # noqa: E731
        assert snapshot(taught) == snapshot(control)


def test_discarding_the_episode_under_way_starts_a_new_one(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 10)
        client.post(f"/api/worlds/{wid}/reset")
        teach(client, wid, 5, 0)
        assert client.delete(f"/api/worlds/{wid}/episodes/1").status_code == 200
        teach(client, wid, 4)
        assert [(e["episode"], e["steps"], e["current"]) for e in episodes(client, wid)] == [(0, 10, False),
                                                                                            (2, 4, True)]


def test_a_refused_discard_changes_nothing(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        before = everything(client, wid)
        for path, code in (("episodes/7", 404), ("episodes/-1", 422), ("episodes/x", 422)):
            r = client.delete(f"/api/worlds/{wid}/{path}")
            assert r.status_code == code, r.text
            assert isinstance(r.json()["detail"], (str, list))
        assert "no episode 7" in client.delete(f"/api/worlds/{wid}/episodes/7").json()["detail"]
        assert client.delete("/api/worlds/nowhere/episodes/0").status_code == 404
        assert everything(client, wid) == before


def test_forget_starts_the_learners_afresh_and_a_replay_brings_them_back(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "arena")["id"]
        step(client, wid, {"left": 80, "right": 20}, steps=20)
        counts = client.get(f"/api/worlds/{wid}").json()["agents"]
        assert counts["left"] > 0
        r = client.post(f"/api/worlds/{wid}/learners/forget", json={"learner": "left"})
        assert r.status_code == 200 and r.json()["agents"] == {"left": 0, "right": counts["right"]}
        state = client.post(f"/api/worlds/{wid}/learners/forget").json()
        assert state["agents"] == {"left": 0, "right": 0}
        assert len(record(client, wid)) == 20  # the record stays
        assert client.post(f"/api/worlds/{wid}/replay").json()["agents"] == counts
        before = everything(client, wid)
        bad = client.post(f"/api/worlds/{wid}/learners/forget", json={"learner": "middle"})
        assert bad.status_code == 404 and "middle" in bad.json()["detail"]
        assert client.post(f"/api/worlds/{wid}/learners/forget", json={"learner": 3}).status_code == 422
        assert everything(client, wid) == before


def test_episodes_survive_a_restart_and_numbering_goes_on(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 6)
        client.post(f"/api/worlds/{wid}/reset")
        teach(client, wid, 4)
        kept = episodes(client, wid)
    with serve(tmp_path) as client:
        assert episodes(client, wid) == kept
        client.post(f"/api/worlds/{wid}/reset")
        teach(client, wid, 2)
        assert [e["episode"] for e in episodes(client, wid)] == [0, 1, 2]
        assert client.delete(f"/api/worlds/{wid}/episodes/0").status_code == 200
    with serve(tmp_path) as client:
        assert [e["episode"] for e in episodes(client, wid)] == [1, 2]


def test_a_database_from_before_episodes_is_one_episode(tmp_path: Path) -> None:
    """The steps table of an older server has no episode columns: opening it adds them, filled from
    the records (an old record's mode is unknown: its tutor's actions count as demonstrated)."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 5)
    db = sqlite3.connect(tmp_path / "t.db")
    rows = db.execute("SELECT seq, record FROM steps").fetchall()
    db.executescript("DROP INDEX steps_episode; ALTER TABLE steps DROP COLUMN episode; "
                     "ALTER TABLE steps DROP COLUMN tutored; ALTER TABLE steps DROP COLUMN mode;")
    for seq, text in rows:
        old = {k: v for k, v in json.loads(text).items() if k not in ("episode", "mode", "tally")}
        db.execute("UPDATE steps SET record = ? WHERE seq = ?", (json.dumps(old), seq))
    db.commit()
    db.close()
    with serve(tmp_path) as client:
        [e] = episodes(client, wid)
        assert (e["episode"], e["steps"], e["demonstrated"], e["corrected"]) == (0, 5, 5, 0)
        assert client.delete(f"/api/worlds/{wid}/episodes/0").status_code == 200
        assert client.get(f"/api/worlds/{wid}").json()["agents"] == {"motor": 0}


def test_each_episode_starts_from_a_place_of_its_own_and_the_same_again_for_the_same_seed(tmp_path: Path) -> None:
    """A reset started the world from its seed every time, so every episode a person taught began alike
    (and a dataset's held-out episode was the others again): an episode starts from the world's seed and
    its own number, reproducible and different; the first from the seed itself."""
    from app.worlds.world import episode_seed

    def starts(client) -> list:
        wid = create(client, "arena", seed=5)["id"]
        out = []
        for _ in range(3):
            client.post(f"/api/worlds/{wid}/step", json={"tutor": {"left": 100, "right": 100}})
            out.append(client.get(f"/api/worlds/{wid}").json()["box"])
            client.post(f"/api/worlds/{wid}/reset")
        return out

    with serve(tmp_path) as client:
        first = starts(client)
    (tmp_path / "again").mkdir()
    with serve(tmp_path / "again") as client:
        assert starts(client) == first  # reproducible
    assert len({(b["x"], b["y"]) for b in first}) == 3  # and every episode's box somewhere else
    assert episode_seed(5, 0) == 5 and episode_seed(5, 1) != episode_seed(6, 0)
