"""A dataset from a stranger is data: nothing it names is run, what it declares is bounded before it is read,
a damaged one is one line and exit 2; ids are checked as the paths they are; an export killed while it
writes burns nothing (:mod:`app.datasets.intake`, :mod:`app.datasets.ids`, :mod:`app.datasets.export`)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium import spaces

from app.datasets import intake
from app.worlds import limits

from .support import create, serve
from .support import teach_mountain_car as teach
from .test_datasets import dataset_from, run_cli

minari = pytest.importorskip("minari")
h5py = pytest.importorskip("h5py")
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def data_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def small(dataset_id: str = "tests/small-v0") -> Path:
    """A dataset of one episode, three steps, two signals and two actions; its data folder."""
    dataset_from(dataset_id, spaces.Box(-1, 1, (2,)), spaces.Discrete(2), np.zeros((4, 2)), np.array([0, 1, 0]))
    return Path(os.environ["MINARI_DATASETS_PATH"]).joinpath(*dataset_id.split("/"), "data")


def edit_metadata(data: Path, change: Any) -> None:
    path = data / "metadata.json"
    metadata = json.loads(path.read_text())
    change(metadata)
    path.write_text(json.dumps(metadata))


def refused(capsys: pytest.CaptureFixture[str], tmp_path: Path, dataset_id: str = "tests/small-v0") -> str:
    """``alex-dataset teach`` of the dataset: exit 2, one line, nothing written; the line."""
    out = tmp_path / "s.json"
    capsys.readouterr()  # what came before (a server's "stopped" line)
    code, _, err = run_cli(capsys, "teach", dataset_id, "--out", str(out))
    assert code == 2, err
    assert err.startswith("alex-dataset teach: ") and err.count("\n") == 1, err
    assert not out.exists()
    return err


EVIL = {"entry_point": "os:system", "reward_threshold": None, "nondeterministic": False, "max_episode_steps": None,
        "order_enforce": True, "disable_env_checker": True, "additional_wrappers": [], "vector_entry_point": None}


def evil_spec(marker: Path, env_id: str = "Evil-v0") -> str:
    return json.dumps({"id": env_id, **EVIL, "kwargs": {"command": f"touch {marker}"}})


def test_a_dataset_without_its_spaces_never_builds_the_environment_it_names(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    marker = tmp_path / "ran"
    data = small()

    def evil(m: dict[str, Any]) -> None:
        del m["observation_space"]
        m["env_spec"] = evil_spec(marker)

    edit_metadata(data, evil)
    err = refused(capsys, tmp_path)
    assert "no observation_space" in err and "never builds the environment" in err
    assert not marker.exists()


def test_the_bench_makes_only_an_environment_gymnasium_registered(tmp_path: Path) -> None:
    from bench.imitation import run_dataset

    marker = tmp_path / "ran"
    data = small()
    edit_metadata(data, lambda m: m.update(env_spec=evil_spec(marker)))  # spaces given: it is taught
    said: list[str] = []
    result = run_dataset("tests/small-v0", eval_seeds=[0], holdout=0, log=said.append)
    assert not marker.exists()
    assert all(not r for r in result.returns.values()) and any("not made here" in s for s in said), said
    # A registered id the dataset names with a module prefix ("module:id" imports the module) is not made either.
    assert intake.registered_environment("os:CartPole-v1")[0] is None
    env, why = intake.registered_environment("CartPole-v1")
    assert why is None and env.spec.entry_point == "gymnasium.envs.classic_control.cartpole:CartPoleEnv"


@pytest.mark.parametrize("change, said", [
    (lambda m: m.update(observation_space=json.dumps(
        {"type": "Box", "dtype": "float64", "shape": [3_000_000], "low": -1.0, "high": 1.0})), "entries"),
    (lambda m: m.update(action_space=json.dumps({"type": "Discrete", "dtype": "int64", "start": 0, "n": 200_000})),
     "action_space's n"),
    (lambda m: m.update(action_space=json.dumps({"type": "Text", "max_length": 9, "min_length": 1, "charset": "ab"})),
     "'Text' space"),
    (lambda m: m.update(total_steps=5), "declares 5"),
    (lambda m: m.update(total_episodes=2), "declares 2 episodes"),
    (lambda m: m.update(total_steps=10**12), "total_steps"),
    (lambda m: m.update(data_format="arrow"), "arrow"),
    (lambda m: m.update(env_spec="x" * (intake.MAX_SPEC_BYTES + 1)), "env_spec"),
])
def test_what_a_dataset_declares_is_bounded_before_it_is_read(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                               change: Any, said: str) -> None:
    edit_metadata(small(), change)
    assert said in refused(capsys, tmp_path)


def test_an_array_longer_than_its_episode_is_refused_before_it_is_read(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = small()
    with h5py.File(data / "main_data.hdf5", "a") as f:
        del f["episode_0/observations"]
        # 160 MB declared, a few KB on disk: the array is never written, only declared.
        f["episode_0"].create_dataset("observations", shape=(10_000_000, 2), dtype=np.float64, chunks=(4096, 2))
    assert "shape (10000000, 2)" in refused(capsys, tmp_path)


def test_an_array_stored_in_another_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = small()
    with h5py.File(tmp_path / "elsewhere.h5", "w") as f:
        f["rewards"] = np.zeros(3)
    with h5py.File(data / "main_data.hdf5", "a") as f:
        del f["episode_0/rewards"]
        f["episode_0/rewards"] = h5py.ExternalLink(str(tmp_path / "elsewhere.h5"), "rewards")
    assert "link to something outside" in refused(capsys, tmp_path)


@pytest.mark.parametrize("damage, said", [
    (lambda d: (d / "main_data.hdf5").write_bytes((d / "main_data.hdf5").read_bytes()[:300]), "main_data.hdf5"),
    (lambda d: (d / "main_data.hdf5").unlink(), "no main_data.hdf5"),
    (lambda d: (d / "metadata.json").write_text(""), "not readable JSON"),
    (lambda d: (d / "metadata.json").write_text("[1, 2]"), "not a JSON object"),
    (lambda d: (d / "metadata.json").unlink(), "no metadata.json"),
])
def test_a_damaged_dataset_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: Any,
                                                  said: str) -> None:
    damage(small())
    assert said in refused(capsys, tmp_path)


def test_a_metadata_file_past_its_bound_is_not_read(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    small()
    monkeypatch.setattr(intake, "MAX_METADATA_BYTES", 100)
    assert "at most 100" in refused(capsys, tmp_path)


def test_the_learners_a_dataset_carries_are_bounded_as_a_snapshot_put_into_a_world(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, data_root: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 60)
        taught = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
        assert client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v0"}).status_code == 201
    assert len(taught["agents"]) >= 2
    edit_metadata(data_root / "alex" / "car-v0" / "data",
                  lambda m: m["alex"]["learners"]["motor"].update(snapshot=taught))
    monkeypatch.setattr(limits, "MAX_AGENTS", 1)
    assert "Context agents" in refused(capsys, tmp_path, "alex/car-v0")


@pytest.mark.parametrize("dataset_id, said", [
    ("字" * 90 + "-v0", "bytes of UTF-8"),
    ("alex/" + "n" * 120 + "-v0", "part of"),
    ("alex/x-v٣", "digits 0-9"),
])
def test_an_id_that_is_no_usable_path_is_a_422(tmp_path: Path, dataset_id: str, said: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 5)
        r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": dataset_id})
        assert r.status_code == 422 and said in r.json()["detail"], r.text
    code, _, err = run_cli(capsys, "export", "--db", str(tmp_path / "t.db"), "--world", wid, dataset_id)
    assert code == 2 and said in err


def test_a_namespace_cannot_be_another_datasets_folder(tmp_path: Path, data_root: Path) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 5)
        post = lambda i: client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": i})  # noqa: E731
        assert post("ns/y-v0").status_code == 201
        r = post("ns/y-v0/inner-v0")
        assert r.status_code == 422 and "inside dataset 'ns/y-v0'" in r.json()["detail"]
        assert not (data_root / "ns" / "y-v0" / "inner-v0").exists()
        assert post("ns/y-v1").status_code == 201


KILLED_EXPORT = """
import os, signal, sys
import minari
from app.datasets import cli
def killed(self, buffers):  # the process dies while Minari writes the second episode
    os.kill(os.getpid(), signal.SIGKILL)
minari.MinariDataset.update_dataset_from_buffer = killed
cli.main(sys.argv[1:])
"""


def test_an_export_killed_while_it_writes_leaves_its_id_free(tmp_path: Path, data_root: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        client.post(f"/api/worlds/{wid}/reset")
        teach(client, wid, 20)
    argv = ["export", "--db", str(tmp_path / "t.db"), "--world", wid, "alex/car-v0"]
    p = subprocess.run([sys.executable, "-c", KILLED_EXPORT, *argv], cwd=ROOT, capture_output=True, text=True,
                       timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert not (data_root / "alex" / "car-v0").exists()  # nothing at the id: the partial folder is apart
    assert list(data_root.glob(".alex-partial-*"))
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and "2 episodes" in out, err
    assert not list(data_root.glob(".alex-partial-*"))  # what the killed one left is gone
    with warnings.catch_warnings(record=True) as seen:  # Minari warns of a misconfigured dataset as it lists
        warnings.simplefilter("always")
        code, out, _ = run_cli(capsys, "list")
    assert code == 0 and "alex/car-v0" in out and not [str(w.message) for w in seen]
    assert len(minari.load_dataset("alex/car-v0")) == 2
