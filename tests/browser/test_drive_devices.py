"""The drive page in Chromium teaching a world whose learners are ``alex-device`` processes on a real
broker (the server started with ``--broker``): a gamepad's sticks are demonstrated, the devices learn
them, and in autonomy the devices drive the rover as they were shown."""

from __future__ import annotations

import re

import httpx

from tests.browser.pages import ARTIFACTS, FAKE_GAMEPAD, TANK, open_page
from tests.net import running_server, wait_until


def test_the_drive_page_teaches_a_device_world(broker, browser, tmp_path):
    with running_server(str(tmp_path / "devices.db"), "--no-ui", "--broker", broker.url()) as base:
        r = httpx.post(f"{base}/api/worlds", json={"kind": "arena", "seed": 5, "realtime": True, "devices": True},
                       timeout=60)
        assert r.status_code == 201, r.text
        world = r.json()["id"]
        try:
            page = open_page(browser, f"{base}/static/drive.html?world={world}", TANK + FAKE_GAMEPAD)
            # Both sticks full ahead: demonstrated until the devices have learnt something.
            assert wait_until(lambda: httpx.get(f"{base}/api/worlds/{world}").json()["agents"]["left"] > 0, 10)
            page.wait_for_timeout(1500)
            page.evaluate("window.__axes.splice(0, 4, 0, 0, 0, 0)")  # hands off: the world waits
            page.wait_for_function("window.drive.state().waiting", timeout=5000)
            assert re.fullmatch(r"devices: all online \(\d+ late\)", page.locator("#devices").inner_text())
            page.screenshot(path=str(ARTIFACTS / f"drive-devices-{world}.png"))
            page.click("#autonomy")  # the page's own autonomy toggle
            assert wait_until(lambda: httpx.get(f"{base}/api/worlds/{world}").json()["mode"] == "autonomy", 5)
            page.wait_for_timeout(1500)
            state = httpx.get(f"{base}/api/worlds/{world}").json()
            total = httpx.get(f"{base}/api/worlds/{world}/demonstrations", params={"limit": 1}).json()["total"]
            steps = httpx.get(f"{base}/api/worlds/{world}/demonstrations",
                              params={"offset": max(0, total - 100), "limit": 100}).json()["steps"]
            # An in-process world has no such badge.
            page.goto(f"{base}/static/drive.html?world=arena-2")
            page.wait_for_function("window.drive.state() && window.drive.state().id === 'arena-2'", timeout=10000)
            assert page.locator("#devices").is_hidden()
            page.close()
        finally:
            assert httpx.delete(f"{base}/api/worlds/{world}", timeout=30).status_code == 204  # its devices stop
    taught = [s for s in steps if s["mode"] == "demonstration" and s["tutor"]["left"] is not None]
    alone = [s for s in steps if s["mode"] == "autonomy"]
    assert len(taught) >= 5 and len(alone) >= 3
    assert all(s["tutor"] == {"left": 100.0, "right": 100.0} for s in taught)
    assert all(s["applied"] == {"left": 100.0, "right": 100.0} for s in alone)  # the devices drive as shown
    assert state["devices"]["online"] == {"left": True, "right": True}
    assert set(state["devices"]["late"]) == {"left", "right"}  # counted per wheel (timing: not asserted)
