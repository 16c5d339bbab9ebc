"""The server's pages work without internet: nothing they load comes from outside the server.

Chromium is given no way out (every request to another host is aborted and counted), as on a machine
with no network beyond the server."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

from tests.net import free_port, running_server


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(str(tmp_path_factory.mktemp("offline") / "offline.db"), "--no-ui") as base:
        yield base


def offline_page(browser, base: str):
    """A page whose requests to any host but the server's (its API's and its UI's ports) are aborted;
    returns it and the list of those."""
    page = browser.new_page()
    outside: list[str] = []
    host = urlsplit(base).hostname

    def route(r) -> None:
        if urlsplit(r.request.url).hostname == host or r.request.url.startswith(("data:", "blob:")):
            r.continue_()
        else:
            outside.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    return page, outside


def test_the_api_docs_render_without_internet(server, browser):
    page, outside = offline_page(browser, server)
    page.goto(f"{server}/docs")
    page.locator(".opblock-summary-path").first.wait_for(timeout=20000)  # Swagger UI lists the operations
    assert page.get_by_text("/api/health").count() > 0
    assert outside == [], f"/docs fetched from outside the server: {outside}"
    page.close()


def test_the_drive_page_fetches_nothing_from_outside(server, browser):
    page, outside = offline_page(browser, server)
    page.goto(f"{server}/static/drive.html?world=mountain-car-1")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    assert outside == [], f"the drive page fetched from outside the server: {outside}"
    page.close()


def test_the_teaching_ui_fetches_nothing_from_outside(tmp_path, browser):
    ui = free_port()
    with running_server(str(tmp_path / "ui.db"), "--viser-port", str(ui)):
        page, outside = offline_page(browser, f"http://127.0.0.1:{ui}")
        page.goto(f"http://127.0.0.1:{ui}")
        page.get_by_role("tab", name="Teach").wait_for(timeout=40000)
        page.frame_locator("iframe[title=drive]").locator("#connection[data-state=open]").wait_for(timeout=20000)
        page.wait_for_timeout(2000)  # what the scene loads once it is drawn (an environment map, fonts)
        assert outside == [], f"the teaching UI fetched from outside the server: {outside}"
        page.close()
