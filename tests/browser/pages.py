"""What the browser tests share: opening the pages (the viser UI, the drive page) and looking at them.

Screenshots go to ``test-artifacts/`` (or ``$ALEX_ARTIFACTS``) to be looked at.
"""

from __future__ import annotations

import os
import pathlib

ARTIFACTS = pathlib.Path(os.environ.get("ALEX_ARTIFACTS", pathlib.Path(__file__).resolve().parents[2] / "test-artifacts"))


def shot(page, name: str, full_page: bool = False) -> None:
    """A screenshot to look at, without viser's toast about software rendering (no GPU here)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=full_page)


def open_ui(browser, ui: str, viewport=None):
    page = browser.new_page(viewport=viewport or {"width": 1400, "height": 900})
    page.goto(ui)
    page.get_by_role("tab", name="Teach").wait_for(timeout=40000)  # software WebGL: slow to start
    return page


def panel_tab(page, name: str) -> None:
    """Click a tab of the panel (a plain mouse click: the panel redraws too often for a locator's click),
    scrolled into view first (the panel scrolls: the drive page in it is long)."""
    tab = page.get_by_role("tab", name=name)
    tab.scroll_into_view_if_needed(timeout=10000)
    box = tab.bounding_box(timeout=10000)
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def drive_page(browser, base: str, world: str, viewport=None):
    page = browser.new_page(viewport=viewport or {"width": 1280, "height": 800})
    page.goto(f"{base}/static/drive.html?world={world}")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    return page


def choose_world(page, world: str) -> None:
    """Pick a world in the panel's selector (a Mantine select: open it, click the option)."""
    page.get_by_label("World", exact=True).first.click()
    page.get_by_role("option", name=world).click()


def open_page(browser, url: str, init_script: str | None = None):
    page = browser.new_page()
    if init_script:
        page.add_init_script(init_script)
    page.goto(url)
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    return page


#: A page that has chosen a control per wheel (the default on a screen without touch is one arcade stick).
TANK = "localStorage.setItem('alex-drive-mode', 'tank');"

FAKE_GAMEPAD = """
window.__axes = [0, -1, 0, -1];
navigator.getGamepads = () => [{ id: "fake", index: 0, connected: true, mapping: "standard",
  axes: window.__axes, buttons: Array.from({ length: 17 }, () => ({ pressed: false, value: 0 })) }];
"""
