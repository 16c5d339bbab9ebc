"""The badges tell the truth: "you are tutoring" and "recording" go within a second of the tutor's page
closing (on the pages left) or of the page's connection dropping (on that page)."""

from __future__ import annotations

import httpx

from tests.browser.pages import drive_page
from tests.net import running_server


def test_the_badges_clear_within_a_second_when_the_tutor_goes(tmp_path, browser):
    with running_server(str(tmp_path / "badges.db"), "--no-ui") as base:
        httpx.put(f"{base}/api/worlds/arena-2/paused", json={"paused": False})
        tutor, watcher = drive_page(browser, base, "arena-2"), drive_page(browser, base, "arena-2")
        tutor.keyboard.down("w")  # the left wheel ahead, held: this page tutors, the world records
        tutor.locator("#tutor[data-state=you]").wait_for(timeout=5000)
        tutor.locator("#rec[data-on=true]").wait_for(timeout=5000)
        watcher.locator("#tutor[data-state=other]").wait_for(timeout=5000)
        tutor.close()  # its person closes the page, the key still down
        watcher.locator("#tutor[data-state=free]").wait_for(timeout=1000)
        watcher.locator("#rec[data-on=false]").wait_for(timeout=1000)  # nobody at the controls: it waits
        watcher.keyboard.down("w")
        watcher.locator("#tutor[data-state=you]").wait_for(timeout=5000)
        watcher.locator("#rec[data-on=true]").wait_for(timeout=5000)
    # The server gone (killed): the page that tutored no longer says it tutors, nor that it records.
    watcher.locator("#connection[data-state=closed]").wait_for(timeout=1000)
    assert watcher.locator("#tutor").get_attribute("data-state") != "you"
    assert watcher.locator("#rec").get_attribute("data-on") == "false"
    watcher.close()
