"""The screenshot set of docs/shots/: the teaching UI and the drive page as a newcomer sees them, on a
desktop and on a phone held upright and sideways. Run: ``make shots`` (Chromium: Debian's ``chromium``).

Starts the real server (a temporary database, free loopback ports), lets the collector tutor show the
arena for 30 s (so that the inspector, the map and the charts have something to show), then saves:

- ``desktop-ui.png`` (1400 x 900: the viser UI on the arena), ``desktop-drive.png`` (the drive page);
- ``phone-portrait.png`` (390 x 664) and ``phone-landscape.png`` (664 x 390): the drive page on a touch
  screen, as it first shows.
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
HIDE_TOASTS = ".mantine-Notifications-root { display: none !important; }"  # viser's note on software WebGL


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
            c = httpx.Client(base_url=f"{base}/api")
            c.put("/worlds/arena-2/paused", json={"paused": True})
            tutor, state = CollectorTutor(), c.get("/worlds/arena-2").json()
            for _ in range(120):  # 30 s of the collector's demonstration
                left, right = tutor(state["observations"])
                state = c.post("/worlds/arena-2/step", json={"tutor": {"left": left, "right": right}}).json()
            c.put("/worlds/arena-2/paused", json={"paused": False})
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
                page = open_ui(browser, f"http://127.0.0.1:{ui}")
                choose_world(page, "arena-2")
                page.get_by_text("arena-2:").first.wait_for(timeout=30000)
                page.frame_locator("iframe[title=drive]").locator("#connection[data-state=open]").wait_for(timeout=30000)
                page.wait_for_timeout(2000)  # the scene and the panels drawn
                page.add_style_tag(content=HIDE_TOASTS)
                page.screenshot(path=str(OUT / "desktop-ui.png"))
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
