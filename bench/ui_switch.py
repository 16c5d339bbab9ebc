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

and prints each, with the median and the worst of their latest (the target: 1 s every time). The
browser is the bottleneck here: its main thread draws the scene, the panel and the drive page.

Run by hand: ``python bench/ui_switch.py [--switches 10]`` (about a minute).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
from server_load import start_server, stop_server  # bench/ is on the path: run as a file

from devices.mosquitto import free_port

TARGET_S = 1.0
WORLDS = (("arena-2", "arena"), ("mountain-car-1", "mountain_car"))


def panel_tab(page, name: str) -> None:
    tab = page.get_by_role("tab", name=name)
    tab.scroll_into_view_if_needed()
    box = tab.bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def measure(ui: str, switches: int) -> list[dict[str, float]]:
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
            page.get_by_text(f"Teaching {world}, minute by minute").wait_for(timeout=60000)
            seen["charts"] = time.monotonic() - t0
            page.get_by_text(f"{world}: step").first.wait_for(state="attached", timeout=60000)
            seen["panel"] = time.monotonic() - t0
            # The drive page is hidden behind the Charts tab, where the browser throttles a frame's polling:
            # when it showed the new world is asked of the page itself.
            frame.locator(f"body[data-world={world}] #controls[data-kind={kind}]").wait_for(state="attached",
                                                                                             timeout=60000)
            shown = next(f for f in page.frames if "drive.html" in f.url).evaluate("window.drive.shownAt()")
            seen["drive page"] = shown / 1000 - epoch
            times.append(seen)
            print(f"{world:15} " + ", ".join(f"{k} {v:.2f} s" for k, v in seen.items()), flush=True)
            page.wait_for_timeout(2000)  # a person looks before choosing again
        browser.close()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--switches", type=int, default=10)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ui_port = free_port()
        proc, base = start_server(Path(tmp) / "ui.db", Path(tmp) / "server.log", ui_port=ui_port)
        try:
            httpx.put(f"{base}/api/worlds/arena-2/mode", json={"mode": "autonomy"}).raise_for_status()
            httpx.put(f"{base}/api/worlds/arena-2/paused", json={"paused": False}).raise_for_status()
            times = measure(f"http://127.0.0.1:{ui_port}", args.switches)
        finally:
            stop_server(proc)
    latest = [max(t.values()) for t in times]
    late = sum(t > TARGET_S for t in latest)
    print(f"every view on the new world: median {statistics.median(latest):.2f} s, worst {max(latest):.2f} s; "
          f"{late} of {len(latest)} choices over {TARGET_S:.0f} s (target: none)")
    sys.exit(1 if late else 0)


if __name__ == "__main__":
    main()
