"""How fast the teaching UI follows a change of world: every view on the new world within 1 s.

Starts the real server with its viser UI (a temporary database, free loopback ports), puts the default
arena in autonomy (running all along, as a newcomer had it), opens the UI in Debian's Chromium
(playwright; software WebGL, no GPU) with the panel's Charts tab open, and chooses the arena and the
Mountain Car in turn, ``--switches`` times. For each choice it measures, from the click on the world's
option, when a person sees

- **drive page**: the drive page in the panel on the new world (its controls for the new kind: the keys
  drive it from then on);
- **charts**: the Charts tab's figure titled with the new world;
- **panel**: the Teach tab's figures naming the new world;

and prints each, with the median and the worst of their latest (the target: 1 s every time), and any
view that did not follow within :data:`MISSED_S` (missed). The browser is the bottleneck here: its main
thread draws the scene, the panel and the drive page.

``--taught`` first teaches both worlds over REST as a person would (a figure taken on untaught worlds says
little): the arena by the collector's rules with a person's jitter (each wheel off by up to 15 at every
decision) until its learners hold ``--agents`` agents (1,000) or for :data:`TEACH_STEPS` decisions, the
car one demonstration; ``--busy`` keeps one core busy with another process meanwhile, as a shared
classroom machine is (the target then: every view converges on every choice, within 3 s).

Run by hand: ``python bench/ui_switch.py [--switches 20] [--taught] [--busy]`` (a few minutes).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from server_load import start_server, stop_server  # bench/ is on the path: run as a file

from devices.mosquitto import free_port

TARGET_S = 1.0
BUSY_TARGET_S = 3.0
#: A view that has not followed a choice this long is counted missed (and the bench goes on).
MISSED_S = 15.0
WORLDS = (("arena-2", "arena"), ("mountain-car-1", "mountain_car"))


#: The most decisions the arena is taught over REST (today's learner makes few agents of a jittery tutor:
#: 282 in 3,000 decisions here, so ``--agents`` may not be reached).
TEACH_STEPS = 3000


def teach(base: str, agents: int) -> dict[str, int]:
    """The arena taught by the collector with a person's jitter until it holds ``agents`` agents, the car
    one demonstration; over REST, both paused meanwhile. Returns the arena's agents and marks."""
    import numpy as np

    from sim.tutors import CollectorTutor, mountain_car_tutor

    rng = np.random.default_rng(0)
    with httpx.Client(base_url=f"{base}/api", timeout=30) as c:
        for world in ("arena-2", "mountain-car-1"):
            c.put(f"/worlds/{world}/paused", json={"paused": True})
        tutor, state = CollectorTutor(), c.get("/worlds/arena-2").json()
        while sum(state["agents"].values()) < agents and state["step"] < TEACH_STEPS:
            left, right = (float(np.clip(v + rng.uniform(-15, 15), -100, 100)) for v in tutor(state["observations"]))
            state = c.post("/worlds/arena-2/step", json={"tutor": {"left": left, "right": right}}).json()
        car = c.get("/worlds/mountain-car-1").json()
        while not car["done"]:
            push = mountain_car_tutor(car["observations"])
            car = c.post("/worlds/mountain-car-1/step", json={"tutor": {"motor": push}}).json()
        c.post("/worlds/mountain-car-1/reset")
        for world in ("arena-2", "mountain-car-1"):
            c.put(f"/worlds/{world}/paused", json={"paused": False})
        marks = state["step"]  # (a decision of each wheel's learners: at most one mark)
    return {"agents": sum(state["agents"].values()), "decisions": marks}


def panel_tab(page, name: str) -> None:
    tab = page.get_by_role("tab", name=name)
    tab.scroll_into_view_if_needed()
    box = tab.bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def measure(ui: str, switches: int) -> list[dict[str, float]]:
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs Debian's chromium (apt-get install chromium)")
    times = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(ui)
        page.get_by_text("mountain-car-1:").first.wait_for(timeout=60000)
        frame = page.frame_locator("iframe[title=drive]")
        frame.locator("body[data-world=mountain-car-1]").wait_for(state="attached", timeout=30000)
        panel_tab(page, "Charts")
        page.wait_for_timeout(3000)
        for i in range(switches):
            world, kind = WORLDS[i % 2]
            page.get_by_label("World", exact=True).first.click()
            option = page.get_by_role("option", name=world)
            option.wait_for()
            t0, epoch = time.monotonic(), time.time()
            option.click()
            seen = {}
            timeout = MISSED_S * 1000
            try:
                page.get_by_text(f"Teaching {world}, minute by minute").wait_for(timeout=timeout)
                seen["charts"] = time.monotonic() - t0
            except PlaywrightTimeout:
                seen["charts"] = float("inf")
            try:
                page.get_by_text(f"{world}: step").first.wait_for(state="attached", timeout=timeout)
                seen["panel"] = time.monotonic() - t0
            except PlaywrightTimeout:
                seen["panel"] = float("inf")
            # The drive page is hidden behind the Charts tab, where the browser throttles a frame's polling:
            # when it showed the new world is asked of the page itself.
            try:
                frame.locator(f"body[data-world={world}] #controls[data-kind={kind}]").wait_for(state="attached",
                                                                                                 timeout=timeout)
                shown = next(f for f in page.frames if "drive.html" in f.url).evaluate("window.drive.shownAt()")
                seen["drive page"] = shown / 1000 - epoch
            except PlaywrightTimeout:
                seen["drive page"] = float("inf")
            times.append(seen)
            print(f"{world:15} " + ", ".join(f"{k} {v:.2f} s" for k, v in seen.items()), flush=True)
            page.wait_for_timeout(2000)  # a person looks before choosing again
        browser.close()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--switches", type=int, default=20)
    parser.add_argument("--taught", action="store_true", help="teach both worlds first (see the docstring)")
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--busy", action="store_true", help="one other process keeps a core busy meanwhile")
    args = parser.parse_args()
    target = BUSY_TARGET_S if args.busy else TARGET_S
    hog = None
    with tempfile.TemporaryDirectory() as tmp:
        ui_port = free_port()
        proc, base = start_server(Path(tmp) / "ui.db", Path(tmp) / "server.log", ui_port=ui_port)
        try:
            if args.taught:
                taught = teach(base, args.agents)
                print(f"taught: the arena's learners hold {taught['agents']} agents after {taught['decisions']} "
                      "decisions (a creation mark where either made one); the car one demonstration", flush=True)
            httpx.put(f"{base}/api/worlds/arena-2/mode", json={"mode": "autonomy"}).raise_for_status()
            httpx.put(f"{base}/api/worlds/arena-2/paused", json={"paused": False}).raise_for_status()
            if args.busy:
                hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            times = measure(f"http://127.0.0.1:{ui_port}", args.switches)
        finally:
            if hog is not None:
                hog.kill()
            stop_server(proc)
    latest = [max(t.values()) for t in times]
    late = sum(t > target for t in latest)
    missed = sum(t == float("inf") for t in latest)
    print(f"every view on the new world{' (a core kept busy)' if args.busy else ''}: median "
          f"{statistics.median(latest):.2f} s, worst {max(latest):.2f} s; {late} of {len(latest)} choices over "
          f"{target:.0f} s, {missed} missed (not followed within {MISSED_S:.0f} s) (target: none)")
    sys.exit(1 if late else 0)


if __name__ == "__main__":
    main()
