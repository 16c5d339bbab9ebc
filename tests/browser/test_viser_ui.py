"""The viser teaching UI in a real browser, against the real server (with its UI) on free loopback ports.

Each page is saved as a screenshot in ``test-artifacts/`` (or ``$ALEX_ARTIFACTS``) to be looked at.
"""

from __future__ import annotations

import httpx
import pytest

from sim.tutors import CollectorTutor
from tests.app.support import mountain_car_tutor
from tests.browser.pages import TANK, choose_world, drive_page, open_ui, panel_tab, shot
from tests.net import free_port, running_server, wait_until


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    ui = free_port()
    with running_server(str(tmp_path_factory.mktemp("ui") / "ui.db"), "--viser-port", str(ui)) as base:
        # A short demonstration by the collector on the arena, so that the inspector has agents to show.
        c = httpx.Client(base_url=f"{base}/api")
        c.put("/worlds/arena-2/paused", json={"paused": True})
        tutor, state = CollectorTutor(), c.get("/worlds/arena-2").json()
        for _ in range(120):
            left, right = tutor(state["observations"])
            state = c.post("/worlds/arena-2/step", json={"tutor": {"left": left, "right": right}}).json()
        yield base, f"http://127.0.0.1:{ui}"


def recorded(c: httpx.Client, world: str) -> int:
    return c.get(f"/worlds/{world}/demonstrations", params={"limit": 1}).json()["total"]


def last_records(c: httpx.Client, world: str, n: int) -> list[dict]:
    total = recorded(c, world)
    return c.get(f"/worlds/{world}/demonstrations", params={"offset": max(0, total - n), "limit": n}).json()["steps"]


def test_the_panel_toggles_autonomy_and_the_inspector_shows_an_agent(server, browser):
    base, ui = server
    page = open_ui(browser, ui, {"width": 1920, "height": 1080})
    # A new tab shows the Mountain Car first (chosen on purpose: app.kinds.FIRST); here the rover is picked.
    page.get_by_text("mountain-car-1:").first.wait_for(timeout=15000)
    choose_world(page, "arena-2")
    page.get_by_text("arena-2:").first.wait_for(timeout=15000)
    # The drive page in the panel is live (its own world selector and commands hidden: the panel's are the ones).
    frame = page.frame_locator("iframe[title=drive]")
    frame.locator("#connection[data-state=open]").wait_for(timeout=20000)
    assert frame.locator("#world").is_hidden() and frame.locator("#autonomy").is_hidden()
    page.wait_for_timeout(1500)
    shot(page, "viser-ui")
    panel_tab(page, "Agents")
    agents = httpx.get(f"{base}/api/worlds/arena-2").json()["agents"]["left"]
    page.get_by_text(f"{agents} agents").first.wait_for(timeout=30000)  # the inspector lists them
    page.locator(".js-plotly-plot").first.wait_for(timeout=20000)  # the selected agent's ranges, a Plotly chart
    assert page.get_by_text("validable").count() > 0 and page.get_by_text("value now").count() > 0
    shot(page, "viser-agents")
    panel_tab(page, "Policy map")
    page.get_by_text("Policy map of arena-2: agents on green_angle x green_distance").wait_for(timeout=20000)
    # axes named, with units (an x axis per wheel), and the wheels' diverging colour scale
    assert page.locator(".xtitle, .x2title", has_text="green_angle (rad)").count() == 2
    page.wait_for_timeout(1000)
    shot(page, "viser-policy-map")
    panel_tab(page, "Charts")
    page.get_by_text("Teaching arena-2, minute by minute").first.wait_for(timeout=20000)
    page.wait_for_timeout(1000)
    shot(page, "viser-charts")
    panel_tab(page, "Worlds")
    page.get_by_role("button", name="New world").wait_for(timeout=10000)
    shot(page, "viser-worlds")
    panel_tab(page, "Teach")
    page.get_by_label("Autonomy").first.click()
    assert wait_until(lambda: httpx.get(f"{base}/api/worlds/arena-2").json()["mode"] == "autonomy")
    page.get_by_label("Autonomy").first.click()
    assert wait_until(lambda: httpx.get(f"{base}/api/worlds/arena-2").json()["mode"] == "demonstration")
    page.close()


def test_letting_go_of_the_pads_makes_the_tutor_idle_within_half_a_second(server, browser):
    base, _ = server
    c = httpx.Client(base_url=f"{base}/api")
    c.put("/worlds/arena-2/mode", json={"mode": "autonomy"})
    c.put("/worlds/arena-2/paused", json={"paused": False})
    page = browser.new_page()
    page.add_init_script(TANK)  # a pad per wheel (a screen without touch starts with the arcade stick)
    page.goto(f"{base}/static/drive.html?world=arena-2")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=10000)
    pad = page.locator("#pad-right").bounding_box()
    cx, cy = pad["x"] + pad["width"] / 2, pad["y"] + pad["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx, pad["y"] + 10, steps=4)
    shot(page, "drive-page")

    def last_tutor():
        total = c.get("/worlds/arena-2/demonstrations", params={"limit": 1}).json()["total"]
        return c.get("/worlds/arena-2/demonstrations", params={"offset": total - 1, "limit": 1}).json()["steps"][0]["tutor"]

    assert wait_until(lambda: last_tutor() == {"left": 0.0, "right": 100.0})  # a correction, taken in at once
    page.mouse.up()
    released = c.get("/worlds/arena-2").json()["step"]  # the world's decisions so far (4 a second)
    # Measured in the world's own time, not the machine's: two decisions (0.5 s) after letting go, and
    # every decision since, the tutor is idle.
    assert wait_until(lambda: c.get("/worlds/arena-2").json()["step"] >= released + 3, timeout=10.0)
    total = c.get("/worlds/arena-2/demonstrations", params={"limit": 1}).json()["total"]
    steps = c.get("/worlds/arena-2/demonstrations", params={"offset": total - 20, "limit": 20}).json()["steps"]
    after = [r for r in steps if r["step"] >= released + 2]
    assert after and all(r["tutor"] == {"left": None, "right": None} for r in after)
    c.put("/worlds/arena-2/paused", json={"paused": True})
    page.close()


def between_periods(c: httpx.Client, world: str) -> bool:
    """The arena is not in the middle of a decision period: its time is a whole number of its 250 ms periods
    (each part of one, 50 ms of physics, moves it off; the period's end puts it back on one)."""
    periods = c.get(f"/worlds/{world}").json()["time_s"] / 0.25
    return abs(periods - round(periods)) < 1e-6


def test_hands_off_for_30_s_in_demonstration_teaches_nothing(server, browser):
    """An open viser page (its drive page in the panel) and an open drive page, nobody touching them: no
    agent, no record, and the worlds wait (they do not move)."""
    base, ui = server
    c = httpx.Client(base_url=f"{base}/api")
    for world in ("arena-2", "mountain-car-1"):
        c.put(f"/worlds/{world}/mode", json={"mode": "demonstration"})
        c.put(f"/worlds/{world}/paused", json={"paused": False})
    # A decision period begun before the pause ends first (the applied action, as it was); then the arena waits.
    # (The car's period is a single part: it has none begun.)
    assert wait_until(lambda: between_periods(c, "arena-2"), timeout=5.0)
    before = {w: (recorded(c, w), c.get(f"/worlds/{w}").json()) for w in ("arena-2", "mountain-car-1")}
    viser_page = open_ui(browser, ui)
    viser_page.frame_locator("iframe[title=drive]").locator("#connection[data-state=open]").wait_for(timeout=20000)
    car = drive_page(browser, base, "mountain-car-1")
    car.wait_for_timeout(30000)
    for world, (count, state) in before.items():
        now = c.get(f"/worlds/{world}").json()
        assert recorded(c, world) == count, world
        assert now["agents"] == state["agents"] and now["step"] == state["step"] and now["waiting"], now
    assert before["mountain-car-1"][1]["agents"] == {"motor": 0}  # a fresh world stayed fresh
    assert "Waiting for you" in car.locator("#banner").inner_text()
    viser_page.close()
    car.close()
    c.put("/worlds/arena-2/paused", json={"paused": True})


def test_two_tabs_one_tutor_the_other_told_and_taking_over(server, browser):
    base, _ = server
    c = httpx.Client(base_url=f"{base}/api")
    c.put("/worlds/mountain-car-1/mode", json={"mode": "demonstration"})
    first, second = drive_page(browser, base, "mountain-car-1"), drive_page(browser, base, "mountain-car-1")
    start = recorded(c, "mountain-car-1")
    first.keyboard.down("ArrowRight")
    first.wait_for_timeout(500)
    second.keyboard.down("ArrowLeft")  # opposite keys, at the same time
    second.locator("#tutor[data-state=other]").wait_for(timeout=5000)
    assert "your input is not used" in second.locator("#tutor").inner_text() and second.locator("#take").is_visible()
    assert first.locator("#tutor").inner_text().startswith("you are tutoring (keyboard")
    first.wait_for_timeout(1500)
    held = recorded(c, "mountain-car-1")
    taught = last_records(c, "mountain-car-1", held - start)
    assert len(taught) >= 10 and {r["tutor"]["motor"] for r in taught} == {1}  # one tutor recorded, not a mix
    second.click("#take")
    second.locator("#tutor[data-state=you]").wait_for(timeout=5000)
    first.locator("#tutor[data-state=other]").wait_for(timeout=5000)
    taken = recorded(c, "mountain-car-1")
    second.wait_for_timeout(1000)
    after = last_records(c, "mountain-car-1", recorded(c, "mountain-car-1") - taken)
    assert after and {r["tutor"]["motor"] for r in after} == {-1}
    first.keyboard.up("ArrowRight")
    second.keyboard.up("ArrowLeft")
    shot(second, "drive-two-tabs")
    first.close()
    second.close()


def test_stop_and_neutral_held_are_corrections_in_autonomy(server, browser):
    base, _ = server
    c = httpx.Client(base_url=f"{base}/api")
    for world, key, rest in (("mountain-car-1", "ArrowDown", {"motor": 0}),
                             ("arena-2", " ", {"left": 0.0, "right": 0.0})):
        c.put(f"/worlds/{world}/mode", json={"mode": "autonomy"})
        c.put(f"/worlds/{world}/paused", json={"paused": False})
        page = drive_page(browser, base, world)
        start = recorded(c, world)
        page.keyboard.down(key)
        page.wait_for_timeout(1500)
        page.keyboard.up(key)
        page.wait_for_timeout(600)
        steps = last_records(c, world, recorded(c, world) - start)
        corrections = [r for r in steps if r["tutor"] == rest]
        assert len(corrections) >= 3 and all(r["mode"] == "autonomy" for r in corrections), (world, steps[-5:])
        assert steps[-1]["tutor"] == {k: None for k in rest}  # let go: idle again, ALEX acts
        episodes = c.get(f"/worlds/{world}/episodes").json()
        assert episodes[-1]["corrected"] >= len(corrections)
        page.close()
        c.put(f"/worlds/{world}/mode", json={"mode": "demonstration"})
    c.put("/worlds/arena-2/paused", json={"paused": True})


def test_each_browser_tab_picks_its_own_world(server, browser, another_browser):
    _, ui = server
    one, two = open_ui(browser, ui), open_ui(another_browser, ui)
    for page in (one, two):
        page.get_by_text("mountain-car-1:").first.wait_for(timeout=30000)
    choose_world(one, "arena-2")
    one.get_by_text("arena-2:").first.wait_for(timeout=15000)
    two.wait_for_timeout(1500)
    assert two.get_by_text("mountain-car-1:").count() > 0 and two.get_by_text("arena-2:").count() == 0
    one.frame_locator("iframe[title=drive]").locator("#controls[data-kind=arena]").wait_for(timeout=20000)
    two.frame_locator("iframe[title=drive]").locator("#controls[data-kind=mountain_car]").wait_for(timeout=20000)
    two.wait_for_timeout(1000)
    shot(two, "viser-car")
    one.close()
    two.close()


def test_discarding_an_episode_in_the_panel_leaves_a_replay_of_the_rest(server, browser):
    base, ui = server
    c = httpx.Client(base_url=f"{base}/api")
    worlds = [c.post("/worlds", json={"kind": "mountain_car", "seed": 5}).json()["id"] for _ in range(2)]
    taught, control = worlds

    def teach(world: str, steps: int, motor: int | None = None) -> None:
        state = c.get(f"/worlds/{world}").json()
        for _ in range(steps):
            tutor = {"motor": motor} if motor is not None else mountain_car_tutor(state["observations"])
            state = c.post(f"/worlds/{world}/step", json={"tutor": tutor}).json()

    teach(taught, 40)
    c.post(f"/worlds/{taught}/reset")
    teach(taught, 30, 0)  # the stretch to throw away
    c.post(f"/worlds/{taught}/reset")
    teach(taught, 40)
    teach(control, 40)
    c.post(f"/worlds/{control}/reset")
    teach(control, 40)
    page = open_ui(browser, ui)
    choose_world(page, taught)
    page.get_by_text(f"{taught}:").first.wait_for(timeout=15000)
    page.get_by_text("(now)").first.wait_for(timeout=15000)  # the list of episodes
    page.get_by_label("Episode", exact=True).fill("1")
    page.get_by_label("Episode", exact=True).press("Enter")
    page.wait_for_timeout(500)
    shot(page, "viser-episodes", full_page=True)
    page.get_by_role("button", name="Discard episode").click()
    assert wait_until(lambda: [e["episode"] for e in c.get(f"/worlds/{taught}/episodes").json()] == [0, 2])
    agents = lambda w: c.get(f"/worlds/{w}/learners/motor/agents").json()  # noqa: E731
    # (the record first, then the replay into fresh learners: they come a moment later)
    assert wait_until(lambda: agents(taught) == agents(control)) and agents(taught)
    assert all(a["action"] != 0 for a in agents(taught))
    page.get_by_text("episode 1 discarded").first.wait_for(timeout=10000)
    page.close()
    for w in worlds:
        c.delete(f"/worlds/{w}")


def test_a_phone_sees_the_world_and_can_teach_with_the_drive_page_alone(server, browser):
    base, ui = server
    phone = {"width": 390, "height": 844}
    for world in ("arena-2", "mountain-car-1"):
        page = browser.new_page(viewport=phone, has_touch=True, is_mobile=True)
        page.goto(f"{base}/static/drive.html?world={world}")
        page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null",
                               timeout=10000)
        view = page.locator("#view").bounding_box()
        assert view["width"] > 300 and view["height"] > 150  # the world, drawn
        page.wait_for_timeout(500)
        shot(page, f"phone-drive-{world}", full_page=True)
        page.close()
    page = open_ui(browser, ui, phone)
    page.wait_for_timeout(3000)
    shot(page, "phone-viser")
    page.close()
