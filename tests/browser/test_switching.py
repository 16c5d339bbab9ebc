"""Choosing another world in the viser UI moves every view there, and the keys with them.

A newcomer chose the car and saw the rover's drive page, policy map and charts for a long while, with the
keys driving the rover. The drive page in the panel now stays one page and moves its own connection
(told by the server which world its tab shows); the charts and the policy map name their world. The
one-second figure is measured by ``bench/ui_switch.py`` (timings do not belong in tests on a shared
machine); here each view must have followed within :data:`FOLLOWED_S`.
"""

from __future__ import annotations

import httpx
import pytest

from tests.browser.pages import choose_world, open_ui, panel_tab, shot
from tests.net import free_port, running_server, wait_until

FOLLOWED_S = 5.0
#: A key each kind's drive page drives with.
KEY = {"arena": "ArrowUp", "mountain_car": "ArrowRight"}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    ui = free_port()
    with running_server(str(tmp_path_factory.mktemp("switch") / "ui.db"), "--viser-port", str(ui)) as base:
        c = httpx.Client(base_url=f"{base}/api")
        c.put("/worlds/arena-2/mode", json={"mode": "autonomy"})  # the arena running all along
        c.put("/worlds/arena-2/paused", json={"paused": False})
        yield base, f"http://127.0.0.1:{ui}"


def drive_frame(page):
    frames = [f for f in page.frames if "drive.html" in f.url]
    assert len(frames) == 1, [f.url for f in page.frames]
    return frames[0]


def test_choosing_a_world_moves_every_view_and_the_keys_there(server, browser):
    base, ui = server
    c = httpx.Client(base_url=f"{base}/api")
    page = open_ui(browser, ui)
    page.get_by_text("mountain-car-1:").first.wait_for(timeout=30000)
    frame = page.frame_locator("iframe[title=drive]")
    frame.locator("body[data-world=mountain-car-1]").wait_for(state="attached", timeout=20000)
    drive_frame(page).evaluate("window.__loaded_once = true")  # gone if the frame were loaded anew
    for world, other, kind in (("arena-2", "mountain-car-1", "arena"), ("mountain-car-1", "arena-2", "mountain_car"),
                               ("arena-2", "mountain-car-1", "arena")):
        panel_tab(page, "Charts")
        page.get_by_text(f"Teaching {other}, minute by minute").wait_for(timeout=20000)
        choose_world(page, world)  # from the Charts tab: the world's selector is above the panel's tabs
        wait = {"timeout": FOLLOWED_S * 1000}
        frame.locator(f"body[data-world={world}] #controls[data-kind={kind}]").wait_for(state="attached", **wait)
        page.get_by_text(f"Teaching {world}, minute by minute").wait_for(**wait)  # the charts, in view
        page.get_by_text(f"{world}: step").first.wait_for(state="attached", **wait)  # the Teach tab's figures
        assert drive_frame(page).evaluate("window.__loaded_once") is True  # the same page, moved
        # The keys, held on the drive page, reach the world shown, and not the one left.
        panel_tab(page, "Teach")
        frame.locator("#status").click()
        page.keyboard.down(KEY[kind])
        try:
            assert wait_until(lambda world=world: (c.get(f"/worlds/{world}").json().get("tutor") or {})
                              .get("holding") is True, timeout=FOLLOWED_S)
            assert c.get(f"/worlds/{other}").json().get("tutor") is None
        finally:
            page.keyboard.up(KEY[kind])
    panel_tab(page, "Policy map")
    page.get_by_text("Policy map of arena-2").first.wait_for(timeout=FOLLOWED_S * 1000)
    shot(page, "viser-switched")
    page.close()
