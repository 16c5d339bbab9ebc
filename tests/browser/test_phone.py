"""The drive page on a phone, upright and sideways: the world, its controls and the badges in sight at once.

A newcomer at 390 x 664 saw the rover leave the screen while both thumbs held the pads (the pads were below
the fold: holding them meant scrolling the world away), only the stick sideways, and labels over buttons.
Now the page's stage is the screen: every element a tutor needs lies inside the viewport, none over
another, and holding both pads moves nothing.
"""

from __future__ import annotations

import itertools

import httpx
import pytest

from tests.browser.pages import shot
from tests.net import running_server, wait_until

SIZES = {"portrait": (390, 664), "landscape": (664, 390)}
BADGES = ("#connection", "#mode", "#rec", "#tutor")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(str(tmp_path_factory.mktemp("phone") / "phone.db"), "--no-ui") as base:
        yield base


def open_phone(browser, base: str, world: str, size: tuple[int, int], mode: str):
    context = browser.new_context(viewport={"width": size[0], "height": size[1]}, has_touch=True, is_mobile=True)
    context.add_init_script(f"localStorage.setItem('alex-drive-mode', '{mode}');")
    page = context.new_page()
    page.goto(f"{base}/static/drive.html?world={world}")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    # drawn at the page's own size (the canvas's pixels are its box's)
    page.wait_for_function("(() => { const c = document.getElementById('view'); return c.width > 0 && "
                           "Math.abs(c.width - c.clientWidth * devicePixelRatio) < 2; })()", timeout=10000)
    return page


def laid_out(page) -> dict[str, dict]:
    """Every element a tutor needs, by a name, with its box (what is hidden has none)."""
    named = {s: s for s in ("#view", *BADGES)}
    named.update({f"pad {i}": f"#controls .pad >> nth={i}" for i in range(page.locator("#controls .pad").count())})
    named.update({f"label {i}": f"#controls .pad .label >> nth={i}"
                  for i in range(page.locator("#controls .pad .label").count())})
    named.update({f"button {i}": f"#controls button >> nth={i}" for i in range(page.locator("#controls button").count())})
    named.update({f"command {i}": f"#commands button:visible >> nth={i}"
                  for i in range(page.locator("#commands button:visible").count())})
    if page.locator("#banner").get_attribute("data-shown") == "true":
        named["banner"] = "#banner"
    return {name: page.locator(selector).bounding_box() for name, selector in named.items()}


def overlap(a: dict, b: dict) -> float:
    w = min(a["x"] + a["width"], b["x"] + b["width"]) - max(a["x"], b["x"])
    h = min(a["y"] + a["height"], b["y"] + b["height"]) - max(a["y"], b["y"])
    return max(0.0, w) * max(0.0, h)


def check_layout(page, size: tuple[int, int]) -> None:
    boxes = laid_out(page)
    assert page.evaluate("window.scrollY") == 0
    for name, box in boxes.items():
        assert box is not None, f"{name} is not shown"
        assert box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= size[0] + 0.5 \
            and box["y"] + box["height"] <= size[1] + 0.5, f"{name} is out of sight: {box} in {size}"
    # The world at least 0.6 of the screen's short side both ways (sideways it was 0.53 wide, the commands'
    # row taking the rest), and its caption's figures whole (sideways it was "Rover arena, seen from above: bo...").
    assert min(boxes["#view"]["height"], boxes["#view"]["width"]) >= 0.6 * min(size), (boxes["#view"], size)
    caption = page.evaluate("(() => { const c = document.getElementById('caption'); "
                            "return [c.innerText, c.scrollWidth, c.clientWidth]; })()")
    assert caption[0].strip() and caption[1] <= caption[2] + 1, f"the caption is cut: {caption}"
    for (a, box_a), (b, box_b) in itertools.combinations(boxes.items(), 2):
        if {a.split()[0], b.split()[0]} == {"pad", "label"} and a.split()[1] == b.split()[1]:
            continue  # a pad's label lies inside its pad
        assert overlap(box_a, box_b) < 1, f"{a} {box_a} overlaps {b} {box_b}"


def centre(box: dict, dy: float = 0.0) -> dict:
    return {"x": box["x"] + box["width"] / 2, "y": box["y"] + box["height"] / 2 + dy}


@pytest.mark.parametrize("orientation", sorted(SIZES))
def test_upright_and_sideways_the_world_both_pads_and_the_badges_are_in_sight_and_apart(server, browser,
                                                                                        orientation):
    size = SIZES[orientation]
    page = open_phone(browser, server, "arena-2", size, "tank")
    assert page.locator("#pad-left").count() == 1 and page.locator("#pad-right").count() == 1
    check_layout(page, size)
    shot(page, f"phone-{orientation}-tank")
    # Both thumbs on the pads, pushed up: the rover drives, and nothing of the page moves out of sight.
    left, right = (page.locator(f"#pad-{w}").bounding_box() for w in ("left", "right"))
    cdp = page.context.new_cdp_session(page)
    points = [centre(left), centre(right)]
    touches = lambda where: [{**p, "id": i} for i, p in enumerate(where)]  # noqa: E731
    cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": touches(points)})
    up = [centre(left, -left["height"] * 0.4), centre(right, -right["height"] * 0.4)]
    cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": touches(up)})
    try:
        held = lambda: page.evaluate("window.drive.current()")["tutor"] or {}  # noqa: E731
        assert wait_until(lambda: held().get("left", 0) > 50 and held().get("right", 0) > 50), \
            (held(), left, right, page.locator("#pad-left").bounding_box())
        before = httpx.get(f"{server}/api/worlds/arena-2").json()["step"]
        # driving, several decisions on: the page has drawn the rover moving all along
        assert wait_until(lambda: page.evaluate("window.drive.state().step") >= before + 3)
        check_layout(page, size)
        shot(page, f"phone-{orientation}-held")
    finally:
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
    assert wait_until(lambda: page.evaluate("window.drive.current()")["tutor"] is None)
    page.context.close()
    stick = open_phone(browser, server, "arena-2", size, "arcade")
    assert stick.locator("#pad-arcade").count() == 1
    shot(stick, f"phone-{orientation}-arcade")
    check_layout(stick, size)
    stick.context.close()


@pytest.mark.parametrize("orientation", sorted(SIZES))
def test_the_car_and_the_pendulum_fit_a_phone_too(server, browser, orientation):
    httpx.post(f"{server}/api/worlds", json={"kind": "pendulum", "seed": 0}).raise_for_status()
    worlds = [w["id"] for w in httpx.get(f"{server}/api/worlds").json()]
    for world in ("mountain-car-1", next(w for w in worlds if w.startswith("pendulum"))):
        page = open_phone(browser, server, world, SIZES[orientation], "tank")
        check_layout(page, SIZES[orientation])
        shot(page, f"phone-{orientation}-{world}")
        page.context.close()
