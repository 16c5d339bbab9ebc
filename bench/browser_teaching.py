"""A stand-in for a person teaching the real-time arena through the drive page, in Chromium.

Starts the real server (a temporary database, a free loopback port), opens
``/static/drive.html?world=...`` in Debian's Chromium (playwright), switches the page to arcade mode,
and teaches with the page's own inputs only:

- ``keyboard``: key down / key up of the arrow keys (which ramp while held, as for a person);
- ``gamepad``: a faked standard-mapping gamepad whose left stick the stand-in moves.

The stand-in decides from what the page shows (the state it last received and draws: the camera's
signals of the box and the blue area), with the collector tutor's rules (:class:`sim.tutors.CollectorTutor`),
and acts ``--reaction`` seconds later (250 ms: a person's reaction time). After ``--demo`` minutes of
demonstration it switches autonomy on at the page's button and lets go; ALEX drives for ``--autonomy``
minutes. Prints the boxes per minute of both phases and their ratio (the target: ALEX at least 0.8 of
the stand-in's own rate), per input, in one run.

Run by hand: ``python bench/browser_teaching.py [--inputs keyboard gamepad] [--demo 5] [--autonomy 5]``.
Takes ``(demo + autonomy) x inputs`` minutes of wall time.
"""

from __future__ import annotations

import argparse
import collections
import shutil
import sys
import tempfile
import time
from pathlib import Path

import httpx
from server_load import start_server, stop_server  # bench/ is on the path: run as a file

from sim.tutors import ARC_LEFT, ARC_RIGHT, FORWARD, SPIN_LEFT, SPIN_RIGHT, CollectorTutor

POLL_S = 0.05
#: The arrow keys that carry out each of the collector's commands in arcade mode.
KEYS = {FORWARD: {"ArrowUp"}, ARC_LEFT: {"ArrowUp", "ArrowLeft"}, ARC_RIGHT: {"ArrowUp", "ArrowRight"},
        SPIN_LEFT: {"ArrowLeft"}, SPIN_RIGHT: {"ArrowRight"}}
#: The left stick (x: turn, y: down) that carries out each command exactly (arcade mixing, TURN = 0.6).
STICK = {FORWARD: (0.0, -1.0), ARC_LEFT: (-0.4167, -0.75), ARC_RIGHT: (0.4167, -0.75),
         SPIN_LEFT: (-0.8333, 0.0), SPIN_RIGHT: (0.8333, 0.0)}
FAKE_GAMEPAD = """
window.__axes = [0, 0, 0, 0];
navigator.getGamepads = () => [{ id: "stand-in", index: 0, connected: true, mapping: "standard",
  axes: window.__axes, buttons: Array.from({ length: 17 }, () => ({ pressed: false, value: 0 })) }];
"""


class StandIn:
    """Decides on what the page shows, acts ``reaction`` seconds later through the page's input."""

    def __init__(self, page, source: str, reaction: float) -> None:
        self.page, self.source, self.reaction = page, source, reaction
        self.policy = CollectorTutor().policy
        self.pending: collections.deque[tuple[float, tuple[float, float]]] = collections.deque()
        self.held: set[str] = set()

    def tick(self) -> None:
        state = self.page.evaluate("window.drive.state()")
        now = time.monotonic()
        if state is not None:
            self.pending.append((now, self.policy(state["observations"])))
        command = None
        while self.pending and now - self.pending[0][0] >= self.reaction:
            command = self.pending.popleft()[1]
        if command is not None:
            self.act(command)

    def act(self, command: tuple[float, float]) -> None:
        if self.source == "keyboard":
            wanted = KEYS[command]
            for key in self.held - wanted:
                self.page.keyboard.up(key)
            for key in wanted - self.held:
                self.page.keyboard.down(key)
            self.held = set(wanted)
        else:
            x, y = STICK[command]
            self.page.evaluate(f"window.__axes.splice(0, 2, {x}, {y})")

    def let_go(self) -> None:
        for key in self.held:
            self.page.keyboard.up(key)
        self.held = set()
        if self.source == "gamepad":
            self.page.evaluate("window.__axes.splice(0, 2, 0, 0)")


def run(browser, base: str, source: str, seed: int, demo: float, autonomy: float, reaction: float) -> dict:
    client = httpx.Client(base_url=base + "/api", timeout=10)
    world = client.post("/worlds", json={"kind": "arena", "seed": seed, "realtime": True}).json()["id"]
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    if source == "gamepad":
        context.add_init_script(FAKE_GAMEPAD)
    page = context.new_page()
    page.add_init_script("localStorage.setItem('alex-drive-mode', 'arcade')")
    page.goto(f"{base}/static/drive.html?world={world}")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=15000)
    assert page.locator("#controls").get_attribute("data-drive") == "arcade"
    stand_in = StandIn(page, source, reaction)
    start = client.get(f"/worlds/{world}").json()
    end = time.monotonic() + demo * 60
    while time.monotonic() < end:
        stand_in.tick()
        time.sleep(POLL_S)
    stand_in.let_go()
    page.click("#autonomy")
    taught = client.get(f"/worlds/{world}").json()
    demo_steps = taught["step"] - start["step"]
    time.sleep(autonomy * 60)
    alone = client.get(f"/worlds/{world}").json()
    episodes = client.get(f"/worlds/{world}/episodes").json()
    corrected = sum(e["corrected"] for e in episodes)
    context.close()
    client.delete(f"/worlds/{world}")
    tutor_rate = (taught["boxes"] - start["boxes"]) / demo
    alex_rate = (alone["boxes"] - taught["boxes"]) / autonomy
    return {"input": source, "demo_boxes": taught["boxes"] - start["boxes"], "demo_steps": demo_steps,
            "alex_boxes": alone["boxes"] - taught["boxes"], "alex_steps": alone["step"] - taught["step"],
            "tutor_per_min": tutor_rate, "alex_per_min": alex_rate, "corrected": corrected,
            "ratio": alex_rate / tutor_rate if tutor_rate else float("nan"), "agents": alone["agents"]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--inputs", nargs="+", choices=("keyboard", "gamepad"), default=["keyboard", "gamepad"])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--demo", type=float, default=5.0, help="minutes of demonstration")
    p.add_argument("--autonomy", type=float, default=5.0, help="minutes of autonomy")
    p.add_argument("--reaction", type=float, default=0.25, help="the stand-in's reaction time, seconds")
    a = p.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("this bench needs Debian's chromium (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        proc, base = start_server(Path(tmp) / "teach.db", Path(tmp) / "server.log")
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        try:
            for source in a.inputs:
                r = run(browser, base, source, a.seed, a.demo, a.autonomy, a.reaction)
                print(f"{r['input']:>8}: demonstration {r['demo_boxes']} boxes in {a.demo:g} min "
                      f"({r['tutor_per_min']:.2f}/min, {r['demo_steps']} decisions); ALEX alone {r['alex_boxes']} "
                      f"boxes in {a.autonomy:g} min ({r['alex_per_min']:.2f}/min, {r['alex_steps']} decisions); "
                      f"ratio {r['ratio']:.2f} (target 0.8); agents {r['agents']}", flush=True)
        finally:
            browser.close()
            stop_server(proc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
