"""A stand-in for a person teaching the real-time arena through the drive page, in Chromium.

Starts the real server (a temporary database, a free loopback port), opens
``/static/drive.html?world=...`` in Debian's Chromium (playwright) and teaches with the page's own inputs:

- ``keyboard``: key down / key up of the arrow keys, in arcade mode (one stick's forward and turn);
- ``gamepad``: a faked standard-mapping gamepad whose left stick the stand-in moves, in arcade mode;
- ``touch``: two touches, one on each wheel's pad, as a phone's two thumbs (a pad per wheel).

The stand-in decides from what the page shows (the state it last received and draws: the camera's
signals of the box and the blue area), with the collector tutor's rules (:class:`sim.tutors.CollectorTutor`),
and acts ``--reaction`` seconds later (a person's reaction time). After ``--demo`` minutes of demonstration it
switches autonomy on at the page's button and lets go; ALEX drives for ``--autonomy`` minutes.

Prints per run (input, seed) the boxes per minute of both phases and their ratio (the targets: ALEX at least
0.8 of the stand-in's own rate on every run, at least 1.0 summed), the agents of both wheels per 10
decisions taught (at most 1), the share of autonomous steps whose pair of wheel commands the stand-in never
gave (at most 1%), the reaction time the server estimated for the stand-in, and, per wheel, the agents
created where its command changed (at the change or the decision after) and along stretches where the
command was held (the paper's Figure 8: agents where the user changes direction, none where they keep it);
then the sums per input and over every run.

Run by hand: ``python bench/browser_teaching.py [--inputs keyboard gamepad touch] [--seeds 3 7 11]
[--demo 5] [--autonomy 5] [--reaction 0.25] [--tuning "ramp=0.8&turn=0.5"]``; ``--tuning`` gives the drive
page's input defaults (its address's parameters: ``ramp`` seconds, ``turn`` share, ``deadzone``,
``quantum``), how they were chosen. Takes ``(demo + autonomy) x inputs x seeds`` minutes of wall time.
"""

from __future__ import annotations

import argparse
import collections
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from server_load import start_server, stop_server  # bench/ is on the path: run as a file

from sim.tutors import ARC_LEFT, ARC_RIGHT, FORWARD, SPIN_LEFT, SPIN_RIGHT, CollectorTutor

POLL_S = 0.05
#: Within this many percent two wheel commands are one (the wheels' tolerance).
TOLERANCE = 20.0
#: The arrow keys that carry out each of the collector's commands in arcade mode.
KEYS = {FORWARD: {"ArrowUp"}, ARC_LEFT: {"ArrowUp", "ArrowLeft"}, ARC_RIGHT: {"ArrowUp", "ArrowRight"},
        SPIN_LEFT: {"ArrowLeft"}, SPIN_RIGHT: {"ArrowRight"}}
FAKE_GAMEPAD = """
window.__axes = [0, 0, 0, 0];
navigator.getGamepads = () => [{ id: "stand-in", index: 0, connected: true, mapping: "standard",
  axes: window.__axes, buttons: Array.from({ length: 17 }, () => ({ pressed: false, value: 0 })) }];
"""
KNOB_PX = 32  # static/drive/controls.js: how far short of a pad's edge its knob's centre stops


def stick(command: tuple[float, float], turn_share: float) -> tuple[float, float]:
    """The left stick (x: turn, y: down) whose arcade mix is the command's two wheels exactly."""
    left, right = command[0] / 100, command[1] / 100
    return (left - right) / (2 * turn_share), -(left + right) / 2


class StandIn:
    """Decides on what the page shows, acts ``reaction`` seconds later through the page's input."""

    def __init__(self, page: Any, source: str, reaction: float, turn_share: float) -> None:
        self.page, self.source, self.reaction, self.turn_share = page, source, reaction, turn_share
        self.policy = CollectorTutor().policy
        self.pending: collections.deque[tuple[float, tuple[float, float]]] = collections.deque()
        self.held: set[str] = set()
        self.touching = False
        self.pads: dict[str, dict[str, float]] = {}
        if source == "touch":
            self.cdp = page.context.new_cdp_session(page)
            self.pads = {w: page.locator(f"#pad-{w}").bounding_box() for w in ("left", "right")}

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

    def _touch_points(self, command: tuple[float, float]) -> list[dict[str, float]]:
        points = []
        for i, (w, value) in enumerate(zip(("left", "right"), command)):
            box = self.pads[w]
            travel = box["height"] / 2 - KNOB_PX
            # A pad is read as a stick's axis (down positive), inverted: up is full ahead.
            y = box["y"] + box["height"] / 2 - (value / 100) * travel
            points.append({"x": box["x"] + box["width"] / 2, "y": y, "id": i})
        return points

    def act(self, command: tuple[float, float]) -> None:
        if self.source == "keyboard":
            wanted = KEYS[command]
            for key in self.held - wanted:
                self.page.keyboard.up(key)
            for key in wanted - self.held:
                self.page.keyboard.down(key)
            self.held = set(wanted)
        elif self.source == "gamepad":
            x, y = stick(command, self.turn_share)
            self.page.evaluate(f"window.__axes.splice(0, 2, {x}, {y})")
        else:
            kind = "touchMove" if self.touching else "touchStart"
            self.cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": self._touch_points(command)})
            self.touching = True

    def let_go(self) -> None:
        for key in self.held:
            self.page.keyboard.up(key)
        self.held = set()
        if self.source == "gamepad":
            self.page.evaluate("window.__axes.splice(0, 2, 0, 0)")
        if self.source == "touch" and self.touching:
            self.cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
            self.touching = False


def records(client: httpx.Client, world: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    while True:
        page = client.get(f"/worlds/{world}/demonstrations", params={"offset": len(out), "limit": 1000}).json()
        out += page["steps"]
        if len(out) >= page["total"] or not page["steps"]:
            return out


def figure_8(steps: list[dict[str, Any]], wheel: str) -> dict[str, int]:
    """Of the wheel's demonstrated decisions: the changes of its command, the agents created at a change (or
    the decision after), and those created along a stretch where the command was held."""
    out = {"changes": 0, "at_changes": 0, "held": 0}
    previous, changed_at = None, -10
    for i, s in enumerate(steps):
        command = s["tutor"].get(wheel)
        if command is None:
            previous = None
            continue
        if previous is None or abs(command - previous) > TOLERANCE:
            out["changes"] += 1
            changed_at = i
        previous = command
        if wheel in s.get("created", []):
            out["at_changes" if i - changed_at <= 1 else "held"] += 1
    return out


def unshown(steps: list[dict[str, Any]]) -> float:
    """The share of autonomous decisions whose pair of wheel commands the tutor never gave (within tolerance)."""
    shown = np.array([[s["applied"]["left"], s["applied"]["right"]] for s in steps
                      if s["mode"] == "demonstration" and s["tutor"].get("left") is not None]).reshape(-1, 2)
    alone = [s for s in steps if s["mode"] == "autonomy" and all(v is None for v in s["tutor"].values())]
    if not alone or not len(shown):
        return float("nan")
    pairs = np.array([[s["applied"]["left"] or 0.0, s["applied"]["right"] or 0.0] for s in alone])
    near = (np.abs(pairs[:, None, :] - shown[None, :, :]) <= TOLERANCE).all(axis=2).any(axis=1)
    return float(1 - near.mean())


def run(browser: Any, base: str, source: str, seed: int, demo: float, autonomy: float, reaction: float,
        tuning: str, turn_share: float) -> dict[str, Any]:
    client = httpx.Client(base_url=base + "/api", timeout=30)
    world = client.post("/worlds", json={"kind": "arena", "seed": seed, "realtime": True}).json()["id"]
    touch = source == "touch"
    context = browser.new_context(viewport={"width": 1400, "height": 900}, has_touch=touch)
    if source == "gamepad":
        context.add_init_script(FAKE_GAMEPAD)
    page = context.new_page()
    page.add_init_script(f"localStorage.setItem('alex-drive-mode', '{'tank' if touch else 'arcade'}')")
    page.goto(f"{base}/static/drive.html?world={world}{'&' + tuning if tuning else ''}")
    page.wait_for_function("window.drive && window.drive.connected() && window.drive.state() !== null", timeout=15000)
    assert page.locator("#controls").get_attribute("data-drive") == ("tank" if touch else "arcade")
    stand_in = StandIn(page, source, reaction, turn_share)
    start = client.get(f"/worlds/{world}").json()
    end = time.monotonic() + demo * 60
    while time.monotonic() < end:
        stand_in.tick()
        time.sleep(POLL_S)
    stand_in.let_go()
    page.click("#autonomy")
    taught = client.get(f"/worlds/{world}").json()
    estimate = (taught.get("tutor") or {}).get("reaction_ms")
    time.sleep(autonomy * 60)
    alone = client.get(f"/worlds/{world}").json()
    steps = records(client, world)
    context.close()
    client.delete(f"/worlds/{world}")
    demonstrated = [s for s in steps if s["mode"] == "demonstration"]
    tutor_rate = (taught["boxes"] - start["boxes"]) / demo
    alex_rate = (alone["boxes"] - taught["boxes"]) / autonomy
    decisions = taught["step"] - start["step"]
    return {"input": source, "seed": seed, "demo_boxes": taught["boxes"] - start["boxes"], "demo_steps": decisions,
            "alex_boxes": alone["boxes"] - taught["boxes"], "alex_steps": alone["step"] - taught["step"],
            "tutor_per_min": tutor_rate, "alex_per_min": alex_rate,
            "ratio": alex_rate / tutor_rate if tutor_rate else float("nan"), "agents": alone["agents"],
            "agents_per_10": 10 * sum(taught["agents"].values()) / max(1, decisions),
            "unshown": unshown(steps), "reaction_ms": estimate,
            "figure_8": {w: figure_8(demonstrated, w) for w in ("left", "right")}}


def line(r: dict[str, Any], demo: float, autonomy: float) -> str:
    f8 = ", ".join(f"{w} {v['at_changes']} at {v['changes']} changes, {v['held']} held" for w, v in r["figure_8"].items())
    return (f"{r['input']:>8} seed {r['seed']:>2}: demonstration {r['demo_boxes']} boxes in {demo:g} min "
            f"({r['tutor_per_min']:.2f}/min, {r['demo_steps']} decisions); ALEX alone {r['alex_boxes']} in "
            f"{autonomy:g} min ({r['alex_per_min']:.2f}/min); ratio {r['ratio']:.2f}; agents {r['agents']} "
            f"({r['agents_per_10']:.2f} per 10 decisions taught); unshown pairs {100 * r['unshown']:.1f}%; "
            f"reaction estimated {r['reaction_ms']} ms; created: {f8}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--inputs", nargs="+", choices=("keyboard", "gamepad", "touch"),
                   default=["keyboard", "gamepad", "touch"])
    p.add_argument("--seeds", type=int, nargs="+", default=[3, 7, 11])
    p.add_argument("--demo", type=float, default=5.0, help="minutes of demonstration")
    p.add_argument("--autonomy", type=float, default=5.0, help="minutes of autonomy")
    p.add_argument("--reaction", type=float, default=0.25, help="the stand-in's reaction time, seconds")
    p.add_argument("--tuning", default="", help="the drive page's input defaults, as its address's query")
    a = p.parse_args()
    from playwright.sync_api import sync_playwright

    turn_share = dict(kv.split("=", 1) for kv in a.tuning.split("&") if "=" in kv).get("turn", "0.6")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("this bench needs Debian's chromium (apt-get install chromium)")
    results = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        proc, base = start_server(Path(tmp) / "teach.db", Path(tmp) / "server.log")
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        try:
            for source in a.inputs:
                for seed in a.seeds:
                    r = run(browser, base, source, seed, a.demo, a.autonomy, a.reaction, a.tuning, float(turn_share))
                    results.append(r)
                    print(line(r, a.demo, a.autonomy), flush=True)
        finally:
            browser.close()
            stop_server(proc)
    print(f"stand-in {a.reaction * 1000:.0f} ms late; tuning {a.tuning or 'the page defaults'}")
    groups = {**{s: [r for r in results if r["input"] == s] for s in a.inputs}, "all": results}
    for name, rs in groups.items():
        tutor, alex = sum(r["tutor_per_min"] for r in rs), sum(r["alex_per_min"] for r in rs)
        changes = sum(r["figure_8"][w]["changes"] for r in rs for w in ("left", "right"))
        at = sum(r["figure_8"][w]["at_changes"] for r in rs for w in ("left", "right"))
        held = sum(r["figure_8"][w]["held"] for r in rs for w in ("left", "right"))
        print(f"{name:>8}: summed ratio {alex / tutor if tutor else float('nan'):.2f} (target 1.0; every run at least "
              f"0.8: {all(r['ratio'] >= 0.8 for r in rs)}, worst {min(r['ratio'] for r in rs):.2f}); agents per 10 "
              f"decisions taught at most {max(r['agents_per_10'] for r in rs):.2f} (target 1); unshown pairs at most "
              f"{100 * max(r['unshown'] for r in rs):.1f}% (target 1%); created {at / max(1, changes):.2f} per change "
              f"of command per wheel, {held} along held stretches")
    return 0


if __name__ == "__main__":
    sys.exit(main())
