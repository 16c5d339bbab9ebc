"""``alex-server``'s command line: its defaults are ``Settings``' (the environment's included), its flags
override them, and a bad flag is refused naming it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import app.api.serving
from app.main import Settings, main


@pytest.fixture
def served(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """What ``main`` would serve, without serving it."""
    seen: dict[str, Any] = {}
    monkeypatch.setattr(app.api.serving, "run", lambda application, host, port, **kw: seen.update(
        settings=application.state.settings, host=host, port=port, **kw))
    return seen


def test_the_defaults_are_the_settings_and_the_environment(served: dict[str, Any], monkeypatch: pytest.MonkeyPatch,
                                                           tmp_path: Path) -> None:
    monkeypatch.setenv("ALEX_DB", str(tmp_path / "env.db"))
    monkeypatch.setenv("ALEX_ORIGINS", "https://teach.example.org")
    assert main([]) == 0
    got, want = served["settings"], Settings()
    assert (got.host, got.port, got.viser_port, got.max_worlds, got.rates) == \
        (want.host, want.port, want.viser_port, want.max_worlds, want.rates)
    assert got.db == str(tmp_path / "env.db") and got.origins == ("https://teach.example.org",)
    assert (served["host"], served["port"]) == ("127.0.0.1", 8000)
    assert served["connections"].cap == want.max_connections


def test_the_flags_override_them(served: dict[str, Any], tmp_path: Path) -> None:
    assert main(["--port", "8100", "--db", str(tmp_path / "f.db"), "--max-worlds", "120", "--car-rate", "50",
                 "--no-ui"]) == 0
    got = served["settings"]
    assert (got.port, got.db, got.max_worlds, got.rates["mountain_car"], got.ui) == \
        (8100, str(tmp_path / "f.db"), 120, 50.0, False)
    assert got.rates["arena"] == Settings().rates["arena"]


@pytest.mark.parametrize(("flags", "named"), [(["--car-rate", "500"], "--car-rate"), (["--max-worlds", "0"],
                                                                                      "--max-worlds")])
def test_a_bad_flag_is_refused(served: dict[str, Any], capsys: pytest.CaptureFixture[str], flags: list[str],
                               named: str) -> None:
    with pytest.raises(SystemExit):
        main(flags)
    assert named in capsys.readouterr().err and "settings" not in served
