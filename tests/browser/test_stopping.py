"""Ctrl-C with pages open: the server says what it does, stops within seconds, and a second Ctrl-C stops
at once; either way what was learned is saved (the last flush)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.app.support import mountain_car_tutor
from tests.browser.pages import drive_page, open_ui
from tests.net import free_port, healthy, wait_until

HANG_S = 10.0  # a bound for a stop that hangs (a newcomer waited 27 s); the stop itself takes about 1 s


def start(db: Path, console: Path, *args: str) -> tuple[subprocess.Popen, str]:
    port = free_port()
    out = console.open("ab")
    proc = subprocess.Popen([sys.executable, "-m", "app.main", "--port", str(port), "--db", str(db), *args],
                            stdout=out, stderr=subprocess.STDOUT, env={**os.environ, "ALEX_TOKEN": ""})
    out.close()
    base = f"http://127.0.0.1:{port}"
    if not wait_until(lambda: healthy(base), timeout=30):
        proc.kill()
        raise AssertionError(f"the server did not start:\n{console.read_text()}")
    return proc, base


def teach(base: str, steps: int) -> dict:
    """``steps`` of the paper's tutor on the (paused) Mountain Car; its state after them."""
    c = httpx.Client(base_url=f"{base}/api")
    c.put("/worlds/mountain-car-1/paused", json={"paused": True})
    state = c.get("/worlds/mountain-car-1").json()
    for _ in range(steps):
        state = c.post("/worlds/mountain-car-1/step", json={"tutor": mountain_car_tutor(state["observations"])}).json()
    return state


@pytest.mark.parametrize("ctrl_c", [1, 2], ids=["once", "twice"])
def test_ctrl_c_with_pages_open_says_what_it_does_and_loses_nothing(tmp_path, browser, ctrl_c):
    db, console, ui = tmp_path / "stop.db", tmp_path / "console.txt", free_port()
    proc, base = start(db, console, "--viser-port", str(ui))
    try:
        viser_page = open_ui(browser, f"http://127.0.0.1:{ui}")
        driver = drive_page(browser, base, "arena-2")
        httpx.put(f"{base}/api/worlds/arena-2/paused", json={"paused": False})
        driver.keyboard.down("w")  # a live tutor holding a control while the server stops
        driver.locator("#tutor[data-state=you]").wait_for(timeout=5000)
        taught = teach(base, 40)  # the last of it still waits for the store's next flush
        for _ in range(ctrl_c):  # (the second once the first is heard: a signal still pending is not sent twice)
            proc.send_signal(signal.SIGINT)
            assert wait_until(lambda: "stopping" in console.read_text().split("teaching UI on")[-1], timeout=HANG_S)
        proc.wait(timeout=HANG_S)
        said = console.read_text()
        assert "stopping: closing the pages' connections" in said, said
        assert ("stopping at once" in said) == (ctrl_c == 2), said
        assert "stopped: " in said and "worlds saved" in said, said
        viser_page.close()
        driver.close()
    finally:
        proc.kill()
        proc.wait(timeout=10)
    proc, base = start(db, console, "--no-ui")
    try:
        back = httpx.get(f"{base}/api/worlds/mountain-car-1").json()
        assert (back["step"], back["agents"]) == (taught["step"], taught["agents"])
        demos = httpx.get(f"{base}/api/worlds/mountain-car-1/demonstrations", params={"limit": 1}).json()
        assert demos["total"] >= 40
    finally:
        proc.kill()
        proc.wait(timeout=10)
