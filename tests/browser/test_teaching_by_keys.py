"""Teaching through the drive page by its keys, as a person would: the Mountain Car shown to its goal once
by a stand-in a quarter of a second late, then ALEX alone from the same start (each command learnt with
the frame its person answered, :mod:`app.ownership.reaction`); and what the page shows of ALEX's command
in autonomy."""

from __future__ import annotations

import collections
import time

import httpx
import pytest

from sim.tutors import mountain_car_tutor
from tests.browser.pages import drive_page
from tests.net import running_server, wait_until

KEYS = {-1: "ArrowLeft", 0: "ArrowDown", 1: "ArrowRight"}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(str(tmp_path_factory.mktemp("keys") / "keys.db"), "--no-ui") as base:
        yield base


def demonstrate(page, reaction: float, timeout: float = 40.0) -> None:
    """The car tutor's rule on what the page shows, carried out by the arrow keys ``reaction`` seconds late,
    until the car is at its goal."""
    pending: collections.deque[tuple[float, int]] = collections.deque()
    held = None
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        state = page.evaluate("window.drive.state()")
        if state["done"]:
            break
        now = time.monotonic()
        pending.append((now, mountain_car_tutor(state["observations"])))
        command = None
        while pending and now - pending[0][0] >= reaction:
            command = pending.popleft()[1]
        if command is not None and KEYS[command] != held:
            if held is not None:
                page.keyboard.up(held)
            held = KEYS[command]
            page.keyboard.down(held)
        page.wait_for_timeout(30)
    if held is not None:
        page.keyboard.up(held)


def test_the_car_taught_by_keys_a_quarter_second_late_reaches_its_goal_alone_as_fast(server, browser) -> None:
    api = httpx.Client(base_url=f"{server}/api", timeout=10)
    car = "mountain-car-1"
    api.post(f"/worlds/{car}/reset")
    start = api.get(f"/worlds/{car}").json()["step"]
    page = drive_page(browser, server, car)
    demonstrate(page, reaction=0.25)
    shown = api.get(f"/worlds/{car}").json()
    assert shown["done"], "the stand-in did not bring the car to its goal"
    demo_steps = shown["step"] - start
    episodes = api.get(f"/worlds/{car}/episodes").json()
    assert episodes[-1]["demonstrated"] >= demo_steps - 2
    paired = [s for s in api.get(f"/worlds/{car}/demonstrations", params={"offset": start, "limit": 1000}).json()["steps"]
              if s["answered"] is not None]
    assert len(paired) > demo_steps / 2  # its commands were learnt with the frames they answered
    tutor = api.get(f"/worlds/{car}").json()["tutor"]
    assert tutor is None or tutor["reaction_ms"] is not None
    api.post(f"/worlds/{car}/reset")
    page.click("#autonomy")
    assert wait_until(lambda: api.get(f"/worlds/{car}").json()["mode"] == "autonomy", timeout=5)
    begun = api.get(f"/worlds/{car}").json()["step"]
    # In autonomy the car's buttons show what ALEX commands (the page's person holds nothing).
    page.wait_for_function("document.querySelector('#controls button.action.pressed[data-alex=true]') !== null",
                           timeout=10000)
    assert wait_until(lambda: api.get(f"/worlds/{car}").json()["done"], timeout=40)
    alone = api.get(f"/worlds/{car}").json()["step"] - begun
    assert alone <= demo_steps * 1.05, (alone, demo_steps)
    page.click("#autonomy")
    page.close()


def test_in_autonomy_the_arcade_stick_shows_alexs_command_and_names_it(server, browser) -> None:
    api = httpx.Client(base_url=f"{server}/api", timeout=10)
    arena = "arena-2"
    api.put(f"/worlds/{arena}/paused", json={"paused": False})
    page = drive_page(browser, server, arena)
    assert page.locator("#controls").get_attribute("data-drive") == "arcade"
    page.keyboard.down("ArrowUp")  # a moment of demonstration: ALEX has something to do
    page.wait_for_timeout(1500)
    page.keyboard.up("ArrowUp")
    page.click("#autonomy")
    page.wait_for_function("document.querySelector('#pad-arcade').dataset.alex === 'true'", timeout=10000)
    caption = page.locator("#pad-arcade output").inner_text()
    assert caption.startswith("ALEX: left ") and "right" in caption, caption
    box, knob = page.locator("#pad-arcade").bounding_box(), page.locator("#pad-arcade .knob").bounding_box()
    assert knob["y"] + knob["height"] / 2 < box["y"] + box["height"] / 2 - 10  # forward, as it was shown
    page.click("#autonomy")
    api.put(f"/worlds/{arena}/paused", json={"paused": True})
    page.close()
