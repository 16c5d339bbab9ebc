"""The device tests (``tests/devices``, ``tests/app/test_device_worlds.py``) run on a real Mosquitto broker
(Debian's package; ``.ci/run`` installs it), started per test on a free loopback port. Where it is
missing they are skipped, except under ``ALEX_CI=1`` (``.ci/run``), where a missing broker is a failure
rather than a silent skip."""

from __future__ import annotations

import os

import pytest

from devices import mosquitto
from devices.mosquitto import Mosquitto


def need_mosquitto() -> None:
    if not mosquitto.available():
        if os.environ.get("ALEX_CI"):
            pytest.fail("Debian's mosquitto is not installed, and CI needs it (apt-get install mosquitto)")
        pytest.skip("Debian's mosquitto is not installed (.ci/run installs it)")


@pytest.fixture
def broker(tmp_path):
    """An anonymous broker."""
    need_mosquitto()
    with Mosquitto(tmp_path / "broker") as m:
        yield m


@pytest.fixture
def secured(tmp_path):
    """A broker with a password file and an ACL per world: ``rover-a`` may use world ``rover-a`` only."""
    need_mosquitto()
    users = {"rover-a": "s3cret-a", "rover-b": "s3cret-b"}
    with Mosquitto(tmp_path / "secured", users=users, worlds={"rover-a": ["rover-a"], "rover-b": ["rover-b"]}) as m:
        yield m


@pytest.fixture(autouse=True, scope="session")
def _minari_data_root(tmp_path_factory: pytest.TempPathFactory):
    """Minari datasets written by any test (the API's fuzzing too) go to a temporary root, never the
    user's ``~/.minari`` (a test may set its own)."""
    root = tmp_path_factory.mktemp("minari")
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    yield root
    if before is None:
        os.environ.pop("MINARI_DATASETS_PATH", None)
    else:
        os.environ["MINARI_DATASETS_PATH"] = before


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``make test`` runs two workers, ``--dist loadgroup``), the browser tests stay
    together on one worker: two Chromiums rendering viser's WebGL in software on this machine's two cores
    would starve each other, while the rest of the suite shares the other core."""
    for item in items:
        if "browser" in item.path.parts[-3:-1]:
            item.add_marker(pytest.mark.xdist_group("browser"))
