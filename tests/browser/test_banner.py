"""What the drive page tells its person, in the words that help: at the car's goal only a reset helps; after a
restart the page in the teaching UI's panel names the panel's Pause (its own resume button is the panel's
there), the page alone its resume button; and the page in the panel paints nothing it will not keep (no
"disconnected" before it tried, no world selector, no empty frame where the world will not be drawn)."""

from __future__ import annotations

import httpx

from app.kinds import WORLDS
from tests.net import running_server


def test_at_the_cars_goal_the_banner_says_only_a_reset_helps(tmp_path, browser) -> None:
    with running_server(str(tmp_path / "goal.db"), "--no-ui") as base:
        c = httpx.Client(base_url=f"{base}/api")
        world = c.post("/worlds", json={"kind": "mountain_car", "seed": 0, "realtime": False}).json()["id"]
        tutor = WORLDS["mountain_car"].scripted_tutor()
        state = c.get(f"/worlds/{world}").json()
        while not state["done"]:
            state = c.post(f"/worlds/{world}/step", json={"tutor": tutor(state["observations"])}).json()
            assert state["step"] < 1000, "the scripted tutor did not reach the goal"
        page = browser.new_page()
        page.goto(f"{base}/static/drive.html?world={world}")
        page.wait_for_function("window.drive && window.drive.state() !== null", timeout=10000)
        banner = page.locator("#banner").inner_text()
        assert "The episode is over" in banner and "press reset" in banner, banner
        assert "Waiting for you" not in banner and "hold a control" not in banner, banner
        page.close()


def test_the_page_in_the_panel_paints_only_what_it_keeps(tmp_path, browser) -> None:
    with running_server(str(tmp_path / "paint.db"), "--no-ui") as base:
        page = browser.new_page()
        held = []
        page.route("**/api/**", lambda route: held.append(route))  # never answered: the page before its data
        # Waited for through Playwright, whose sync API handles the page's events only while it is called
        # (a sleep between polls never saw a request the page made after its load event).
        with page.expect_request(lambda request: "/api/" in request.url, timeout=5000):
            page.goto(f"{base}/static/drive.html?world=arena-2&embedded=1")
        assert page.locator("#connection").inner_text() == "connecting"
        assert page.locator("#mode").inner_text() == "mode –"
        assert not page.locator("#world").is_visible()  # the panel has its own World selector
        assert not page.locator("#view-box").is_visible()  # the UI's scene shows the world, not an empty frame
        page.close()
