"""A browser tab of the teaching UI closing says nothing: viser's "Queued a ... on a closed connection"
warning was printed on the server's console at almost every close of a tab showing a real-time world
(the refresh thread drawing a tab whose connection had just gone)."""

from __future__ import annotations

import warnings

import pytest

from app.ownership.registry import Registry
from app.ui import TeachingUI
from app.ui.server import quiet_closed_connections
from tests.net import free_port, until


@pytest.fixture
def ui():
    registry = Registry(store=None)
    registry.create("mountain_car", seed=0)
    registry.create("arena", seed=1, realtime=True)
    ui = TeachingUI(registry, "127.0.0.1", free_port(), api_port=free_port())
    yield ui
    ui.stop()
    registry.stop()


def test_closing_tabs_says_nothing(ui, browser):
    url = f"http://127.0.0.1:{ui.server.get_port()}"
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")  # every warning, even one said before in this process ...
        quiet_closed_connections()  # ... but what the server does about this one, as at its start
        for _ in range(4):
            page = browser.new_page()
            page.goto(url)
            page.get_by_role("tab", name="Teach").wait_for(timeout=40000)
            until(lambda: len(ui.tabs) == 1, what="the tab's panel")
            next(iter(ui.tabs.values())).select("arena-2")  # a real-time world: every refresh draws it anew
            page.close()
            until(lambda: not ui.tabs, what="the closed tab dropped")
    closed = [str(w.message) for w in said if "closed connection" in str(w.message)]
    assert closed == [], closed
