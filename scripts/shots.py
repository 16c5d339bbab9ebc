"""The screenshot set of docs/shots/: the teaching UI and the drive page as a newcomer sees them, on a
desktop and on a phone held upright and sideways. Run: ``make shots`` (Chromium: Debian's ``chromium``).

Starts the real server (a temporary database, free loopback ports), lets the collector tutor show the
arena for 30 s (so that the inspector, the map and the charts have something to show), then saves:

- ``desktop-ui.png`` (1400 x 900: the viser UI on the arena), ``desktop-drive.png`` (the drive page);
- ``phone-portrait.png`` (390 x 664) and ``phone-landscape.png`` (664 x 390): the drive page on a touch
  screen, as it first shows;
- ``taught-arena.png``: the UI on an arena taught for 5 minutes by the collector's rules with a person's
  jitter (each wheel off by up to 15), its thousand-odd creation marks drawn one per cell, darker where more
  were made: the paper's Figure 8, agents made where the tutor changed what it did.

What a newcomer sees, viser's notice that WebGL runs in software on a machine without a GPU included.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import httpx
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.tutors import CollectorTutor  # noqa: E402
from tests.browser.pages import choose_world, open_ui  # noqa: E402
from tests.net import free_port, healthy, wait_until  # noqa: E402

OUT = ROOT / "docs" / "shots"


def teach_arena(c: httpx.Client, world: str, steps: int, jitter: float) -> None:
    """``steps`` decisions of the collector's rules on ``world``, each wheel off by up to ``jitter`` (a person's
    hand), stepped over REST while the world is paused."""
    import numpy as np

    rng = np.random.default_rng(0)
    c.put(f"/worlds/{world}/paused", json={"paused": True})
    tutor, state = CollectorTutor(), c.get(f"/worlds/{world}").json()
    for _ in range(steps):
        left, right = (float(np.clip(v + rng.uniform(-jitter, jitter), -100, 100)) for v in tutor(state["observations"]))
        state = c.post(f"/worlds/{world}/step", json={"tutor": {"left": left, "right": right}}).json()
    c.put(f"/worlds/{world}/paused", json={"paused": False})


def main() -> int:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("make shots needs Chromium: apt-get install chromium", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    port, ui = free_port(), free_port()
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, "-m", "app.main", "--port", str(port), "--viser-port", str(ui),
                                 "--db", f"{tmp}/shots.db"], cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env={**os.environ, "ALEX_TOKEN": ""})
        base = f"http://127.0.0.1:{port}"
        try:
            if not wait_until(lambda: healthy(base), timeout=30):
                print("the server did not start", file=sys.stderr)
                return 1
            c = httpx.Client(base_url=f"{base}/api", timeout=30)
            teach_arena(c, "arena-2", 120, 0.0)  # 30 s of the collector's demonstration
            taught = c.post("/worlds", json={"kind": "arena", "seed": 1, "realtime": True}).json()["id"]
            teach_arena(c, taught, 1200, 15.0)  # 5 minutes, a person's jitter
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
                page = open_ui(browser, f"http://127.0.0.1:{ui}")
                choose_world(page, "arena-2")
                page.get_by_text("arena-2:").first.wait_for(timeout=30000)
                page.frame_locator("iframe[title=drive]").locator("#connection[data-state=open]").wait_for(timeout=30000)
                page.wait_for_timeout(2000)  # the scene and the panels drawn
                page.screenshot(path=str(OUT / "desktop-ui.png"))
                choose_world(page, taught)
                page.get_by_text(f"{taught}:").first.wait_for(timeout=30000)
                page.wait_for_timeout(3000)
                page.screenshot(path=str(OUT / "taught-arena.png"))
                page.close()
                drive = browser.new_page(viewport={"width": 1280, "height": 800})
                drive.goto(f"{base}/static/drive.html?world=arena-2")
                drive.wait_for_function("window.drive && window.drive.connected() && window.drive.state()", timeout=10000)
                drive.screenshot(path=str(OUT / "desktop-drive.png"))
                drive.close()
                for name, size in (("phone-portrait", (390, 664)), ("phone-landscape", (664, 390))):
                    context = browser.new_context(viewport={"width": size[0], "height": size[1]}, has_touch=True,
                                                  is_mobile=True)
                    phone = context.new_page()
                    phone.goto(f"{base}/static/drive.html?world=arena-2")
                    phone.wait_for_function("window.drive && window.drive.connected() && window.drive.state()",
                                            timeout=10000)
                    phone.wait_for_timeout(1000)
                    phone.screenshot(path=str(OUT / f"{name}.png"))
                    context.close()
                browser.close()
        finally:
            proc.kill()
            proc.wait(timeout=10)
    for f in sorted(OUT.glob("*.png")):
        print(f"{f.relative_to(ROOT)}: {f.stat().st_size // 1024} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
