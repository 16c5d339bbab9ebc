"""The scene's first framing shows the whole world: the camera fitted to the canvas the browser has.

A newcomer's first look at the car missed half its hill: the camera was framed before the browser had
said its canvas's size (the part of the window left of the panel, narrower than assumed).
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from tests.browser.pages import choose_world, open_ui, shot
from tests.net import free_port, running_server

HIDE_TOASTS = ".mantine-Notifications-root { display: none !important; }"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    ui = free_port()
    with running_server(str(tmp_path_factory.mktemp("framing") / "ui.db"), "--viser-port", str(ui)) as base:
        yield base, f"http://127.0.0.1:{ui}"


def scene_pixels(page) -> np.ndarray:
    """The scene as drawn: the canvas left of the panel, without viser's toasts."""
    canvas = page.locator("canvas").first.bounding_box()
    panel = page.get_by_role("tab", name="Teach").bounding_box()
    right = min(canvas["x"] + canvas["width"], panel["x"] - 14)  # (the tab sits 12 px inside the panel)
    clip = {"x": canvas["x"], "y": canvas["y"], "width": right - canvas["x"], "height": canvas["height"]}
    return np.asarray(Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("RGB")).astype(int)


def drawn(pixels: np.ndarray, colour: tuple[int, int, int], tolerance: int = 30) -> np.ndarray:
    return (np.abs(pixels - np.array(colour)).max(axis=2) <= tolerance)


def framing(pixels: np.ndarray, colour: tuple[int, int, int]) -> str | None:
    """What is wrong with the scene's framing of what is drawn in ``colour`` (``None``: it is all drawn, none
    of it touching the scene's edges); the corner of viser's axes gizmo (bottom left) left out."""
    mask = drawn(pixels, colour)
    h, w = mask.shape
    mask[h - 90:, :90] = False
    if mask.sum() <= 200:
        return "the world is not drawn"
    edge = 4
    rows, cols = np.nonzero(mask)
    if rows.min() >= edge and rows.max() < h - edge and cols.min() >= edge and cols.max() < w - edge:
        return None
    return f"the world runs off the scene: rows {rows.min()}-{rows.max()} of {h}, columns {cols.min()}-{cols.max()} of {w}"


def assert_framed(page, colour: tuple[int, int, int], within_s: float = 5.0) -> None:
    """Framed within ``within_s`` of the page being ready (the camera is placed again once the browser has
    said its canvas's size: a moment after the page shows)."""
    wrong = "not looked at"
    for _ in range(int(within_s / 0.25)):
        wrong = framing(scene_pixels(page), colour)
        if wrong is None:
            return
        page.wait_for_timeout(250)  # the poll's interval: the browser's drawing, which no clock of ours drives
    raise AssertionError(wrong)


def test_the_first_look_at_each_world_shows_all_of_it(server, browser):
    _, ui = server
    page = open_ui(browser, ui, {"width": 1400, "height": 900})
    page.add_style_tag(content=HIDE_TOASTS)
    page.get_by_text("mountain-car-1:").first.wait_for(timeout=30000)
    assert_framed(page, (0x50, 0x50, 0x50))  # the car's hill
    shot(page, "viser-first-look-car")
    choose_world(page, "arena-2")
    page.get_by_text("arena-2:").first.wait_for(timeout=15000)
    assert_framed(page, (0x78, 0x78, 0x78))  # the arena's walls
    shot(page, "viser-first-look-arena")
    page.set_viewport_size({"width": 1000, "height": 900})  # a narrower window: framed again
    assert_framed(page, (0x78, 0x78, 0x78))
    page.close()
