"""Demonstrations as Minari datasets: a world's record exported (REST and ``alex-dataset export``), learners
taught back from it or from a dataset made with Minari's own ``DataCollector``, and the refusals."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from fastapi.testclient import TestClient
from gymnasium import spaces
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from alex import Alex
from app.datasets import cli
from app.kinds.arena import ArenaWorld
from sim import tutors

from .support import create, record, serve, step, to_the_goal
from .support import teach_mountain_car as teach

from app.ownership.clock import Clock

minari = pytest.importorskip("minari")
# What a dataset made in a test has no value for (an author's email, an evaluation environment): Minari warns.
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
from minari import DataCollector  # noqa: E402
from minari.data_collector import EpisodeBuffer  # noqa: E402


@pytest.fixture(autouse=True)
def data_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Minari's data root in the test's directory (never the user's ``~/.minari``)."""
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """``alex-dataset argv``: its exit code, what it printed and what it said was wrong."""
    try:
        cli.main(list(argv))
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def taught_car(client: TestClient, discard: int = 2) -> tuple[str, list[dict[str, Any]], list[dict[str, Any]]]:
    """A car taught over REST three episodes (40, 30 and 25 steps, the last under way), ``discard`` of
    them discarded; returns its id, its record and where it was when each kept episode ended."""
    wid = create(client, "mountain_car")["id"]
    ends = []
    for i, steps in enumerate((40, 30, 25)):
        ends.append(teach(client, wid, steps))
        if i < 2:
            client.post(f"/api/worlds/{wid}/reset")
    assert client.delete(f"/api/worlds/{wid}/episodes/{discard}").status_code == 200
    del ends[discard]
    return wid, record(client, wid), ends


def by_episode(steps: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    out: dict[int, list[dict[str, Any]]] = {}
    for s in steps:
        out.setdefault(s["episode"], []).append(s)
    return list(out.values())


def test_a_world_taught_over_rest_round_trips_through_minari(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with serve(tmp_path) as client:
        wid, steps, ends = taught_car(client)
        r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v0"})
        assert r.status_code == 201, r.text
        assert r.json()["episodes"] == 2 and r.json()["steps"] == 70 and r.json()["dataset_id"] == "alex/car-v0"
        assert Path(r.json()["path"]).is_dir()
        snapshot = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
    dataset = minari.load_dataset("alex/car-v0")
    is_the_record(dataset, steps, ends)
    ours = dataset.storage.metadata["alex"]
    assert ours["kind"] == "mountain_car" and ours["signals"] == ["position", "velocity"] and ours["version"]
    assert "NaN" in dataset.storage.metadata["description"]

    code, out, err = run_cli(capsys, "teach", "alex/car-v0", "--out", str(tmp_path / "taught.json"))
    assert code == 0, err
    assert "2 episodes, 70 steps" in out and "motor:" in out
    taught = Alex.from_dict(json.loads((tmp_path / "taught.json").read_text())["motor"])
    world = Alex.from_dict(snapshot)
    assert [(a.action, a.ranges) for a in taught.agents] == [(a.action, a.ranges) for a in world.agents]
    assert all(taught.propose(s["observations"]) == world.propose(s["observations"]) for s in steps)


def is_the_record(dataset: Any, steps: list[dict[str, Any]], ends: list[dict[str, Any]]) -> None:
    """The car's dataset holds its kept episodes as recorded, each ending where the car was at its end."""
    assert dataset.total_episodes == 2 and dataset.action_space == spaces.Discrete(3, start=-1)
    for episode, records, end in zip(dataset.iterate_episodes(), by_episode(steps), ends, strict=True):
        assert episode.observations.tolist() == [[s["observations"]["position"], s["observations"]["velocity"]]
                                                 for s in records] + [[end["position"], end["velocity"]]]
        assert episode.actions.tolist() == [s["applied"]["motor"] for s in records]
        assert episode.rewards.tolist() == [s["reward"] for s in records] and all(s["reward"] < 0 for s in records)
        assert not episode.terminations.any() and episode.truncations.tolist() == [False] * (len(records) - 1) + [True]
        assert episode.infos["tutored"].all() and not episode.infos["correction"].any()
        assert episode.infos["tutor"][:, 0].tolist() == [s["tutor"]["motor"] for s in records]


def test_the_cli_exports_from_the_database_what_the_server_kept(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    with serve(tmp_path) as client:
        wid, steps, ends = taught_car(client, discard=1)  # the middle one: the second kept is under way
    code, out, err = run_cli(capsys, "export", "--db", str(tmp_path / "t.db"), "--world", wid, "alex/car-v1",
                             "--dir", str(tmp_path / "elsewhere"))
    assert code == 0, err
    assert "2 episodes, 65 steps" in out and str(tmp_path / "elsewhere") in out
    with cli.data_root(tmp_path / "elsewhere"):
        is_the_record(minari.load_dataset("alex/car-v1"), steps, ends)
    code, out, err = run_cli(capsys, "list", "--dir", str(tmp_path / "elsewhere"))
    assert "alex/car-v1" in out
    code, out, err = run_cli(capsys, "teach", "alex/car-v1", "--dir", str(tmp_path / "elsewhere"),
                             "--out", str(tmp_path / "s.json"))
    assert code == 0, err


def test_an_episode_the_simulation_ended_is_terminated(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        to_the_goal(client, wid)
        assert client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/goal-v0"}).status_code == 201
    episode = next(minari.load_dataset("alex/goal-v0").iterate_episodes())
    assert episode.terminations[-1] and not episode.terminations[:-1].any() and not episode.truncations.any()
    assert episode.observations[-1][0] >= 0.5  # the goal, where the car ended


def test_the_arena_exports_two_wheel_columns_and_an_unseen_artefact_as_nan(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "arena")["id"]
        step(client, wid, {"left": 60, "right": -60}, steps=30)  # turning on the spot: each artefact out of sight
        steps = record(client, wid)
        assert client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/rover-v0"}).status_code == 201
    dataset = minari.load_dataset("alex/rover-v0")
    assert dataset.action_space == spaces.Box(-100.0, 100.0, (2,), np.float64)
    episode = next(dataset.iterate_episodes())
    signals = ArenaWorld.signals
    for row, s in zip(episode.observations, steps):
        assert [s["observations"].get(k, math.nan) for k in signals] == pytest.approx(row.tolist(), nan_ok=True)
    assert np.isnan(episode.observations).any()  # the camera does not always see both artefacts
    assert episode.actions.tolist() == [[s["applied"]["left"], s["applied"]["right"]] for s in steps]


def cartpole_dataset(dataset_id: str, seeds: range) -> None:
    """What anyone would make: a tutor's episodes over Gymnasium's CartPole-v1, collected by Minari's
    ``DataCollector`` (offline: the environment is Gymnasium's own)."""
    env = DataCollector(gym.make("CartPole-v1"))
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        while True:
            action = tutors.cartpole_tutor(dict(zip(tutors.CARTPOLE_SIGNALS, (float(v) for v in obs))))
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    env.create_dataset(dataset_id, algorithm_name="the linear state-feedback tutor of sim.tutors")
    env.close()


def balance(env: gym.Env, policy: Any, seed: int) -> int:
    obs, _ = env.reset(seed=seed)
    for n in range(1, 10_000):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            return n
    raise AssertionError("CartPole-v1 has a time limit")


def test_a_datacollector_cartpole_dataset_teaches_a_learner_that_balances_as_long_as_a_1nn(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cartpole_dataset("tests/cartpole-tutor-v0", range(1))
    code, out, err = run_cli(capsys, "teach", "tests/cartpole-tutor-v0", "--out", str(tmp_path / "s.json"))
    assert code == 0, err
    assert "kind 'cartpole'" in out  # its environment is the cart-pole kind's: the kind's names
    learner = Alex.from_dict(json.loads((tmp_path / "s.json").read_text())["push"])
    dataset = minari.load_dataset("tests/cartpole-tutor-v0")
    x = np.concatenate([e.observations[:-1] for e in dataset.iterate_episodes()])
    y = np.concatenate([e.actions for e in dataset.iterate_episodes()])
    nearest = make_pipeline(StandardScaler(), KNeighborsClassifier(1)).fit(x, y)
    env = dataset.recover_environment()
    unseen = range(10_000, 10_005)  # the demonstration was seed 0
    signals = tutors.CARTPOLE_SIGNALS
    alex = [balance(env, lambda o: learner.step(dict(zip(signals, (float(v) for v in o)))), s) for s in unseen]
    knn = [balance(env, lambda o: int(nearest.predict(o.reshape(1, -1))[0]), s) for s in unseen]
    assert np.mean(alex) >= np.mean(knn), (alex, knn)
    assert np.mean(alex) > 100, alex  # it balances (a pole left alone falls within ~10-40 steps)


def dataset_from(dataset_id: str, observation_space: spaces.Space, action_space: spaces.Space,
                 observations: Any, actions: Any) -> None:
    n = len(actions)
    minari.create_dataset_from_buffers(dataset_id, [EpisodeBuffer(
        observations=observations, actions=actions, rewards=np.zeros(n), terminations=np.zeros(n, bool),
        truncations=np.r_[np.zeros(n - 1, bool), True])], action_space=action_space,
        observation_space=observation_space)


def test_a_dataset_of_no_kind_teaches_learners_with_generic_names(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (41, 3))
    dataset_from("tests/plain-v0", spaces.Box(-1, 1, (3,)), spaces.Box(-2.0, 2.0, (2,)), obs,
                 np.c_[obs[:-1, 0] * 2, -obs[:-1, 1] * 2])
    code, out, err = run_cli(capsys, "teach", "tests/plain-v0", "--out", str(tmp_path / "s.json"))
    assert code == 0, err
    learners = {n: Alex.from_dict(s) for n, s in json.loads((tmp_path / "s.json").read_text()).items()}
    assert list(learners) == ["action_0", "action_1"]
    assert all(set(a.ranges) <= {"obs_0", "obs_1", "obs_2"} for a in learners["action_0"].agents)


def test_a_discrete_observation_is_one_signal_and_a_multidiscrete_action_one_learner_per_column(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cells = np.array([0, 1, 2, 6, 10, 14, 15])  # a path across a 4 x 4 grid, FrozenLake's way
    dataset_from("tests/grid-v0", spaces.Discrete(16), spaces.MultiDiscrete([4, 2]), cells,
                 np.array([[2, 0], [2, 0], [1, 1], [1, 1], [1, 1], [2, 0]]))
    code, out, err = run_cli(capsys, "teach", "tests/grid-v0", "--out", str(tmp_path / "s.json"))
    assert code == 0, err
    learners = {n: Alex.from_dict(s) for n, s in json.loads((tmp_path / "s.json").read_text()).items()}
    assert list(learners) == ["action_0", "action_1"]
    assert learners["action_0"].propose({"obs_0": 1.0}) == 2 and learners["action_1"].propose({"obs_0": 10.0}) == 1


@pytest.mark.parametrize("observation_space, observations, what", [
    (spaces.Box(0, 255, (6, 6, 3), np.uint8), np.zeros((4, 6, 6, 3), np.uint8), "(6, 6, 3)"),
    (spaces.Dict({"a": spaces.Box(-1, 1, (2,))}), {"a": np.zeros((4, 2), np.float32)}, "Dict"),
])
def test_spaces_no_learner_can_take_are_refused_and_nothing_written(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], observation_space: spaces.Space, observations: Any,
        what: str) -> None:
    dataset_from("tests/odd-v0", observation_space, spaces.Discrete(2), observations, np.array([0, 1, 0]))
    code, _, err = run_cli(capsys, "teach", "tests/odd-v0", "--out", str(tmp_path / "s.json"))
    assert code == 2 and "observation space" in err and what in err
    assert not (tmp_path / "s.json").exists()


def test_nan_actions_and_a_missing_dataset_are_refused_and_nothing_written(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.json"
    out.write_text("{}")  # what was there stays as it was
    dataset_from("tests/nan-v0", spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (1,)), np.zeros((4, 2)),
                 np.array([[0.5], [np.nan], [0.1]]))
    code, _, err = run_cli(capsys, "teach", "tests/nan-v0", "--out", str(out))
    assert code == 2 and "nan action at step 1" in err
    code, _, err = run_cli(capsys, "teach", "tests/none-v0", "--out", str(out))
    assert code == 2 and "no Minari dataset 'tests/none-v0'" in err and "tests/nan-v0" in err
    assert out.read_text() == "{}"


def test_a_dataset_whose_metadata_names_a_kind_of_other_spaces_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dataset_from("tests/claims-v0", spaces.Box(-1, 1, (3,)), spaces.Discrete(2), np.zeros((4, 3)), np.array([0, 1, 0]))
    minari.load_dataset("tests/claims-v0").storage.update_metadata({"alex": {"kind": "mountain_car"}})
    code, _, err = run_cli(capsys, "teach", "tests/claims-v0", "--out", str(tmp_path / "s.json"))
    assert code == 2 and "names kind 'mountain_car'" in err and not (tmp_path / "s.json").exists()


def test_refused_exports_say_why_and_write_nothing(tmp_path: Path, data_root: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        post = lambda body: client.post(f"/api/worlds/{wid}/dataset", json=body)  # noqa: E731
        assert post({"dataset_id": "alex/car-v0"}).status_code == 409  # nothing recorded yet
        teach(client, wid, 5)
        for bad in ("not an id", "alex/car"):  # (Minari takes no id without its version)
            r = post({"dataset_id": bad})
            assert r.status_code == 422 and "Minari's form" in r.json()["detail"]
        assert post({"dataset_id": "alex/car-v0", "more": 1}).status_code == 422
        assert client.post("/api/worlds/nope/dataset", json={"dataset_id": "alex/car-v0"}).status_code == 404
        assert post({"dataset_id": "alex/car-v0"}).status_code == 201
        before = sorted(p.relative_to(data_root) for p in data_root.rglob("*"))
        r = post({"dataset_id": "alex/car-v0"})
        assert r.status_code == 409 and "already" in r.json()["detail"]
        assert sorted(p.relative_to(data_root) for p in data_root.rglob("*")) == before
        assert len(record(client, wid)) == 5  # nothing recorded was changed
    code, _, err = run_cli(capsys, "export", "--db", str(tmp_path / "t.db"), "--world", "nope", "alex/x-v0")
    assert code == 2 and "no world 'nope'" in err
    (tmp_path / "other.db").write_text("not a database")
    code, _, err = run_cli(capsys, "export", "--db", str(tmp_path / "other.db"), "--world", wid, "alex/x-v0")
    assert code == 2 and "not a SQLite database" in err and (tmp_path / "other.db").read_text() == "not a database"
    assert not (data_root / "alex" / "x-v0").exists()


def test_without_minari_the_commands_say_how_to_install_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "minari", None)  # import minari fails, as where it is not installed
    code, _, err = run_cli(capsys, "teach", "alex/car-v0", "--out", str(tmp_path / "s.json"))
    assert code == 2 and 'pip install -e ".[datasets]"' in err
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 3)
        r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v0"})
        assert r.status_code == 501 and ".[datasets]" in r.json()["detail"]


def test_a_real_time_decisions_record_is_completed_when_its_period_is_over_even_if_saved_before(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    clock = Clock(manual=True)
    with serve(tmp_path, clock, rates={"arena": 4.0}) as client:
        wid = create(client, "arena", realtime=True)["id"]
        client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
        owner = client.app.state.registry.get(wid)
        owner.world.env.drive = lambda *_: 1  # a box at every part of the period, as if they kept coming
        tick = 1.0 / (4.0 * ArenaWorld.PARTS)
        clock.advance(tick / 2)  # the first tick: the decision, recorded, and the first part of its period
        owner.flush()  # saved while its period is under way: its outcome not known yet
        assert [s["reward"] for s in record(client, wid)] == [0.0]
        clock.advance(tick * (ArenaWorld.PARTS - 1))  # the period's other parts: it is over
        assert [s["reward"] for s in record(client, wid)] == [float(ArenaWorld.PARTS)]
        clock.advance(tick * 2)  # the next decision, its period under way
        r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/live-v0"})
        assert r.status_code == 201 and r.json()["steps"] == 1  # the decision under way is not in it
        owner.flush()
        # Nor from the database the server writes meanwhile (alex-dataset export beside a running server).
        assert run_cli(capsys, "export", "--db", str(tmp_path / "t.db"), "--world", wid, "alex/live-v1")[0] == 0
        assert minari.load_dataset("alex/live-v1").total_steps == 1
        assert client.put(f"/api/worlds/{wid}/paused", json={"paused": True}).status_code == 200
        steps = record(client, wid)  # a pause ends the period: its record complete, in the episode that ended
        assert [s["episode"] for s in steps] == [0, 0] and [s["reward"] for s in steps] == [5.0, 2.0]
