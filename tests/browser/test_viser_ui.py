"""The viser teaching UI in a real browser, against the real server (with its UI) on free loopback ports.

Each page is saved as a screenshot in ``test-artifacts/`` (or ``$ALEX_ARTIFACTS``) to be looked at.
"""

from __future__ import annotations

import os
import pathlib

import httpx
import pytest

from sim.tutors import CollectorTutor
from tests.net import free_port, running_server, wait_until

ARTIFACTS = pathlib.Path(os.environ.get("ALEX_ARTIFACTS", pathlib.Path(__file__).resolve().parents[2] / "test-artifacts"))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    ui = free_port()
    with running_server(str(tmp_path_factory.mktemp("ui") / "ui.db"), "--viser-port", str(ui)) as base:
        # A short demonstration by the collector on the arena, so that the inspector has agents to show.
        c = httpx.Client(base_url=f"{base}/api")
        c.put("/worlds/arena-2/paused", json={"paused": True})
        tutor, state = CollectorTutor(), c.get("/worlds/arena-2").json()
        for _ in range(120):
            left, right = tutor(state["observations"])
            state = c.post("/worlds/arena-2/step", json={"tutor": {"left": left, "right": right}}).json()
        yield base, f"http://127.0.0.1:{ui}"


def shot(page, name: str) -> None:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


def test_the_panel_toggles_autonomy_and_the_inspector_shows_an_agent(server, browser):
    base, ui = server
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(ui)
    page.get_by_text("Worlds").first.wait_for(timeout=15000)
    assert page.get_by_text("arena-2").count() > 0 and page.get_by_text("mountain-car-1").count() > 0
    agents = httpx.get(f"{base}/api/worlds/arena-2").json()["agents"]["left"]
    page.get_by_text(f"{agents} agents").first.wait_for(timeout=30000)  # the inspector lists them
    assert page.get_by_alt_text("ranges").count() + page.locator("img").count() > 0  # the selected agent's ranges
    shot(page, "viser-ui")
    page.get_by_label("Autonomy").first.click()
    assert wait_until(lambda: httpx.get(f"{base}/api/worlds/arena-2").json()["mode"] == "autonomy")
    page.get_by_label("Autonomy").first.click()
    assert wait_until(lambda: httpx.get(f"{base}/api/worlds/arena-2").json()["mode"] == "demonstration")
    page.close()


def test_letting_go_of_the_pads_makes_the_tutor_idle_within_half_a_second(server, browser):
    base, _ = server
    c = httpx.Client(base_url=f"{base}/api")
    c.put("/worlds/arena-2/mode", json={"mode": "autonomy"})
    c.put("/worlds/arena-2/paused", json={"paused": False})
    page = browser.new_page()
    page.goto(f"{base}/static/drive.html?world=arena-2")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    pad = page.locator("#pad-right").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx, pad["y"] + 10, steps=4)
    shot(page, "drive-page")

    def last_tutor():
        total = c.get("/worlds/arena-2/demonstrations", params={"limit": 1}).json()["total"]
        return c.get("/worlds/arena-2/demonstrations", params={"offset": total - 1, "limit": 1}).json()["steps"][0]["tutor"]

    assert wait_until(lambda: last_tutor() == {"left": 0.0, "right": 100.0})  # a correction, taken in at once
    page.mouse.up()
    released = c.get("/worlds/arena-2").json()["step"]  # the world's decisions so far (4 a second)
    # Measured in the world's own time, not the machine's: two decisions (0.5 s) after letting go, and
    # every decision since, the tutor is idle.
    assert wait_until(lambda: c.get("/worlds/arena-2").json()["step"] >= released + 3, timeout=10.0)
    total = c.get("/worlds/arena-2/demonstrations", params={"limit": 1}).json()["total"]
    steps = c.get("/worlds/arena-2/demonstrations", params={"offset": total - 20, "limit": 20}).json()["steps"]
    after = [r for r in steps if r["step"] >= released + 2]
    assert after and all(r["tutor"] == {"left": None, "right": None} for r in after)
    c.put("/worlds/arena-2/paused", json={"paused": True})
    page.close()
