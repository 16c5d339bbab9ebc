"""A world left in autonomy does not drive by itself when the server restarts: it comes back paused, the
drive page says so, and one click goes on."""

from __future__ import annotations

import sqlite3

import httpx

from tests.browser.pages import drive_page
from tests.net import running_server, wait_until


def saved_mode(db: str, world: str) -> tuple[str, str] | None:
    with sqlite3.connect(db) as c:
        return c.execute("SELECT mode, env FROM worlds WHERE id = ?", (world,)).fetchone()


def test_a_world_left_in_autonomy_restarts_paused_and_one_click_goes_on(tmp_path, browser):
    db = str(tmp_path / "restart.db")
    with running_server(db, "--no-ui") as base:
        c = httpx.Client(base_url=f"{base}/api")
        assert c.put("/worlds/arena-2/mode", json={"mode": "autonomy"}).status_code == 200
        assert c.put("/worlds/arena-2/paused", json={"paused": False}).status_code == 200
        # saved (the store's next flush) before the server goes
        assert wait_until(lambda: (m := saved_mode(db, "arena-2")) and m[0] == "autonomy" and '"paused": false' in m[1])
    with running_server(db, "--no-ui") as base:
        c = httpx.Client(base_url=f"{base}/api")
        state = c.get("/worlds/arena-2").json()
        assert state["mode"] == "autonomy" and state["paused"] and state["paused_after_restart"], state
        assert not c.get("/worlds/mountain-car-1").json()["paused_after_restart"]  # not in autonomy: as it was
        # In the teaching UI's panel the page names the panel's Pause, whose tick is what goes on there.
        panel = browser.new_page()
        panel.goto(f"{base}/static/drive.html?world=arena-2&embedded=1")
        panel.wait_for_function("window.drive && window.drive.state() !== null", timeout=10000)
        assert "untick Pause in the Teach tab" in panel.locator("#banner").inner_text()
        assert "press resume" not in panel.locator("#banner").inner_text()
        panel.close()
        page = drive_page(browser, base, "arena-2")
        assert "Paused after restart" in page.locator("#banner").inner_text()
        assert "press resume" in page.locator("#banner").inner_text()  # and its resume button is in sight
        assert page.locator("#pause").is_visible() and page.locator("#pause").inner_text() == "resume"
        assert "paused after restart" in page.locator("#mode").inner_text()
        page.locator("#pause").click()  # "resume"
        assert wait_until(lambda: not c.get("/worlds/arena-2").json()["paused"])
        page.wait_for_function("!document.querySelector('#banner').textContent.includes('Paused after restart')",
                               timeout=5000)
        assert not c.get("/worlds/arena-2").json()["paused_after_restart"]
        page.close()
