"""The drive page in a real browser (playwright driving Debian's chromium) against a real server.

A pad dragged with the mouse, a faked gamepad and the keyboard each become the tutor's commands on the
world's WebSocket, which the server applies and records; releasing the pad springs it back to rest.
"""

from __future__ import annotations

import httpx
import pytest

from tests.browser.pages import ARTIFACTS, FAKE_GAMEPAD, TANK, open_page
from tests.net import running_server, wait_until


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(str(tmp_path_factory.mktemp("drive") / "drive.db"), "--no-ui") as base:
        yield base


def last_tutor(base: str, world: str) -> dict:
    total = httpx.get(f"{base}/api/worlds/{world}/demonstrations", params={"limit": 1}).json()["total"]
    page = httpx.get(f"{base}/api/worlds/{world}/demonstrations", params={"offset": total - 1, "limit": 1}).json()
    return page["steps"][0]["tutor"]


def test_dragging_a_pad_drives_the_rover_and_it_springs_back(server, browser):
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2", TANK)
    before = httpx.get(f"{server}/api/worlds/arena-2").json()["rover"]
    pad = page.locator("#pad-left").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    # Pressed at its centre, the pad holds its wheel at rest: an action, not hands off.
    assert page.evaluate("window.drive.current()") == {"source": "pads", "tutor": {"left": 0}}
    page.mouse.move(cx, pad["y"] + 10, steps=5)  # all the way up: left wheel full ahead
    # Only what is held is sent; the server takes the other wheel at rest.
    assert page.evaluate("window.drive.current()") == {"source": "pads", "tutor": {"left": 100}}
    assert wait_until(lambda: last_tutor(server, "arena-2") == {"left": 100.0, "right": 0.0})
    assert page.locator("#tutor").inner_text().startswith("you are tutoring (pads")
    page.wait_for_timeout(1000)
    page.mouse.up()
    after = httpx.get(f"{server}/api/worlds/arena-2").json()["rover"]
    assert (after["x"], after["y"], after["heading"]) != (before["x"], before["y"], before["heading"])
    assert page.evaluate("window.drive.current()") == {"source": "none", "tutor": None}
    assert page.locator("#pad-left output").inner_text() == "0"
    # Hands off in demonstration: the world waits, and says so.
    page.wait_for_function("window.drive.state().waiting", timeout=5000)
    assert "Waiting for you" in page.locator("#banner").inner_text()
    page.close()


def test_a_gamepad_drives_with_both_sticks_and_a_deadzone(server, browser):
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2", TANK + FAKE_GAMEPAD)
    assert page.evaluate("window.drive.current()") == {"source": "gamepad", "tutor": {"left": 100, "right": 100}}
    assert wait_until(lambda: last_tutor(server, "arena-2") == {"left": 100.0, "right": 100.0})
    page.evaluate("window.__axes.splice(0, 4, 0, -0.1, 0, 0.5)")  # left stick in the deadzone, right stick back
    # Half back is -50 %, on the wheel's grid of 20 % (its tolerance: what the learner tells apart) -60.
    assert page.evaluate("window.drive.current()") == {"source": "gamepad", "tutor": {"right": -60}}
    page.evaluate("window.__axes.splice(0, 4, 0, 0, 0, 0.55)")  # a hand a little further: the same action
    assert page.evaluate("window.drive.current()")["tutor"] == {"right": -60}
    page.evaluate("window.__axes.splice(0, 4, 0, 0, 0, 0.45)")  # and back a little: still the same
    assert page.evaluate("window.drive.current()")["tutor"] == {"right": -60}
    assert page.locator("#input").inner_text() == "input: gamepad"
    page.evaluate("window.__axes.splice(0, 4, 0, 0, 0, 0.1)")  # both in the deadzone: hands off
    assert page.evaluate("window.drive.current()") == {"source": "none", "tutor": None}
    # Arcade mode: the left stick alone, up forward and right turning right (the left wheel faster).
    page.click("#drive-mode")
    assert page.locator("#pad-arcade").count() == 1 and page.locator("#pad-left").count() == 0
    page.evaluate("window.__axes.splice(0, 4, 0.5, -1, 0, 0)")
    assert page.evaluate("window.drive.current()") == {"source": "gamepad, arcade", "tutor": {"left": 100, "right": 60}}
    page.click("#drive-mode")  # back to a stick per wheel (the choice is kept in the browser)
    page.close()


def test_a_held_key_is_its_command_at_once_shift_halves_and_space_stops(server, browser):
    """A key held is one action: its command from the first moment it is down, not a ramp through a dozen
    values (each of which the learner took for another action)."""
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2", TANK)
    page.keyboard.down("w")
    page.keyboard.down("k")
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"left": 100, "right": -100}}
    page.wait_for_timeout(900)
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"left": 100, "right": -100}}
    page.keyboard.down("Shift")  # half speed, on the wheels' grid
    assert page.evaluate("window.drive.current()")["tutor"] == {"left": 60, "right": -60}
    page.keyboard.up("Shift")
    page.keyboard.up("w")
    page.keyboard.up("k")
    assert page.evaluate("window.drive.current()") == {"source": "none", "tutor": None}
    page.keyboard.down(" ")  # stop: every control held at rest
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"left": 0, "right": 0}}
    page.keyboard.up(" ")
    page.close()


def test_a_mouse_drives_both_wheels_with_one_stick_and_touch_keeps_a_pad_per_wheel(server, browser):
    """A mouse holds one pad at a time: on a screen without touch the rover's page starts with the arcade
    stick, one drag driving both wheels; a phone keeps a pad per wheel (two thumbs)."""
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2")
    assert page.locator("#controls").get_attribute("data-drive") == "arcade"
    pad = page.locator("#pad-arcade").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx, pad["y"] + 5, steps=5)  # straight ahead: both wheels full
    assert page.evaluate("window.drive.current()") == {"source": "pads, arcade", "tutor": {"left": 100, "right": 100}}
    assert wait_until(lambda: last_tutor(server, "arena-2") == {"left": 100.0, "right": 100.0})
    page.mouse.up()
    page.close()
    phone = browser.new_context(viewport={"width": 390, "height": 664}, has_touch=True, is_mobile=True).new_page()
    phone.goto(f"{server}/static/drive.html?world=arena-2")
    phone.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    assert phone.locator("#controls").get_attribute("data-drive") == "tank"
    assert phone.locator("#pad-left").count() == 1 and phone.locator("#pad-right").count() == 1
    phone.context.close()


def test_arcade_keys_mix_forward_and_turn_into_the_wheels(server, browser):
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2")
    assert page.locator("#controls").get_attribute("data-drive") == "arcade"  # (a screen without touch)
    page.keyboard.down("ArrowRight")  # a turn on the spot: a turn's share of each wheel, at once
    turn = page.evaluate("window.drive.current()")
    assert turn == {"source": "keyboard, arcade", "tutor": {"left": 60, "right": -60}}
    page.keyboard.up("ArrowRight")
    page.keyboard.down("ArrowUp")
    assert page.evaluate("window.drive.current()")["tutor"] == {"left": 100, "right": 100}
    page.keyboard.down("ArrowLeft")  # forward and left: an arc
    tutor = page.evaluate("window.drive.current()")["tutor"]
    assert tutor["right"] == 100 and 0 < tutor["left"] < 100
    page.keyboard.up("ArrowLeft")
    page.keyboard.up("ArrowUp")
    # The arcade pad: one drag drives both wheels.
    pad = page.locator("#pad-arcade").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx, pad["y"] + 5, steps=5)
    assert page.evaluate("window.drive.current()") == {"source": "pads, arcade", "tutor": {"left": 100, "right": 100}}
    page.mouse.up()
    page.close()


def knob(page, pad: str) -> tuple[float, float]:
    """Where a pad's knob is drawn, from the pad's centre (px; y down)."""
    box, k = page.locator(f"#{pad}").bounding_box(), page.locator(f"#{pad} .knob").bounding_box()
    return (k["x"] + k["width"] / 2 - box["x"] - box["width"] / 2, k["y"] + k["height"] / 2 - box["y"] - box["height"] / 2)


def test_the_controls_show_what_the_keys_and_a_gamepad_hold(server, browser):
    """The arcade stick's knob goes where the keys drive (forward up, a turn right), the pads' where their
    keys hold them, a gamepad's stick likewise; all back at rest when let go."""
    page = open_page(browser, f"{server}/static/drive.html?world=arena-2")
    assert page.locator("#controls").get_attribute("data-drive") == "arcade"
    page.keyboard.down("ArrowUp")
    page.keyboard.down("ArrowRight")
    full = {"left": 100, "right": 20}  # forward, and a turn right (TURN 0.6), at once, on the wheels' grid
    assert wait_until(lambda: page.evaluate("window.drive.current()")["tutor"] == full, timeout=3)
    assert wait_until(lambda: knob(page, "pad-arcade")[1] < -40 and knob(page, "pad-arcade")[0] > 40, timeout=2)
    # The caption names what it shows: the wheels' commands.
    assert wait_until(lambda: page.locator("#pad-arcade output").inner_text() == "left 100 %, right 20 %", timeout=2)
    page.keyboard.up("ArrowUp")
    page.keyboard.up("ArrowRight")
    assert wait_until(lambda: max(map(abs, knob(page, "pad-arcade"))) < 1, timeout=2)
    assert page.locator("#pad-arcade output").inner_text() == "–"
    page.click("#drive-mode")  # a pad per wheel: each follows its keys
    page.keyboard.down("w")
    assert wait_until(lambda: page.evaluate("window.drive.current()")["tutor"] == {"left": 100}, timeout=3)
    assert wait_until(lambda: knob(page, "pad-left")[1] < -40 and abs(knob(page, "pad-right")[1]) < 1, timeout=2)
    assert wait_until(lambda: page.locator("#pad-left output").inner_text() == "100", timeout=2)
    page.keyboard.up("w")
    assert wait_until(lambda: abs(knob(page, "pad-left")[1]) < 1, timeout=2)
    page.click("#drive-mode")
    page.close()
    pad = open_page(browser, f"{server}/static/drive.html?world=arena-2", FAKE_GAMEPAD)  # left stick full ahead
    assert wait_until(lambda: knob(pad, "pad-arcade")[1] < -40 and abs(knob(pad, "pad-arcade")[0]) < 1, timeout=2)
    pad.close()


def test_the_car_page_and_the_autonomy_toggle(server, browser):
    page = open_page(browser, f"{server}/static/drive.html?world=mountain-car-1")
    # The controls are the kind's declared ones: the motor's three buttons, no pad.
    assert page.locator("#controls button.action").all_inner_texts() == ["← left", "neutral", "right →"]
    assert page.locator("#controls .pad").count() == 0
    page.keyboard.down("ArrowLeft")
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"motor": -1}}
    page.keyboard.up("ArrowLeft")
    page.keyboard.down("ArrowDown")  # neutral, held: an action
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"motor": 0}}
    page.keyboard.up("ArrowDown")
    page.click("#autonomy")
    assert wait_until(lambda: httpx.get(f"{server}/api/worlds/mountain-car-1").json()["mode"] == "autonomy")
    page.wait_for_function("window.drive.state().mode === 'autonomy'", timeout=5000)
    page.click("#autonomy")
    assert wait_until(lambda: httpx.get(f"{server}/api/worlds/mountain-car-1").json()["mode"] == "demonstration")
    page.close()


def drawn_pixels(page) -> int:
    """How many pixels of the page's world view are not blank."""
    return page.evaluate("""() => { const c = document.getElementById('view');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n; }""")


def test_the_pendulum_page_is_built_from_its_declaration(server, browser):
    """The third kind has no code of its own in the page: a horizontal pad (left is counter-clockwise,
    positive), the arrow keys, and its drawing, all from ``GET /api/kinds`` and its state."""
    world = httpx.post(f"{server}/api/worlds", json={"kind": "pendulum", "seed": 0, "realtime": True}).json()["id"]
    page = open_page(browser, f"{server}/static/drive.html?world={world}")
    assert page.locator("#controls .pad").count() == 1 and page.locator("#pad-torque.horizontal").count() == 1
    assert drawn_pixels(page) > 1000 and "from upright" in page.locator("#caption").inner_text()
    pad = page.locator("#pad-torque").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(pad["x"] + 5, cy, steps=5)  # all the way left
    assert page.evaluate("window.drive.current()") == {"source": "pads", "tutor": {"torque": 2}}
    assert wait_until(lambda: last_tutor(server, world) == {"torque": 2.0})
    page.mouse.up()
    page.keyboard.down("ArrowRight")
    page.wait_for_timeout(900)  # a key ramps to full
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"torque": -2}}
    angle = httpx.get(f"{server}/api/worlds/{world}").json()["angle"]
    page.wait_for_function(f"Math.abs(window.drive.state().angle - {angle}) > 1e-6", timeout=5000)  # it moves
    page.keyboard.up("ArrowRight")
    page.close()
    assert httpx.delete(f"{server}/api/worlds/{world}").status_code == 204


def test_the_cartpole_page_has_two_pushes_and_no_rest(server, browser):
    """A kind with no rest action (CartPole-v1): two buttons and the arrow keys push the cart; with
    nobody at the controls the world waits in demonstration, and a stop (Space) is hands off."""
    world = httpx.post(f"{server}/api/worlds", json={"kind": "cartpole", "seed": 0, "realtime": True}).json()["id"]
    page = open_page(browser, f"{server}/static/drive.html?world={world}")
    assert page.locator("#controls button").count() == 2 and drawn_pixels(page) > 1000
    assert "pole" in page.locator("#caption").inner_text()
    page.keyboard.down("ArrowRight")
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"push": 1}}
    assert wait_until(lambda: last_tutor(server, world) == {"push": 1})
    page.keyboard.up("ArrowRight")
    page.keyboard.down(" ")
    assert page.evaluate("window.drive.current()") == {"source": "keyboard", "tutor": {"push": None}}
    page.keyboard.up(" ")
    assert wait_until(lambda: httpx.get(f"{server}/api/worlds/{world}").json()["waiting"])
    page.close()
    assert httpx.delete(f"{server}/api/worlds/{world}").status_code == 204


def test_every_view_is_drawn(server, browser):
    for world in ("arena-2", "mountain-car-1", "pendulum-3"):
        page = open_page(browser, f"{server}/static/drive.html?world={world}")
        assert drawn_pixels(page) > 1000
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"drive-{world}.png"), full_page=True)
        page.close()
