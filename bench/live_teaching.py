"""A scripted stand-in for a person teaching the real-time arena, end to end through the server.

Starts the real server (``--no-ui``, a temporary database, a free loopback port), creates a real-time
arena, and drives it as the drive page does: over the world's WebSocket, 30 commands a second. The
"person" is the collector tutor's decision on the live camera observations pushed to it, carried out
``--reaction`` seconds late (a person's reaction time, 250 ms by default) with each stick off by up to
``--jitter`` percent. After ``--demo`` minutes of demonstration it switches the world to autonomy and
lets go; ALEX drives for ``--autonomy`` minutes. Prints the boxes of both phases per minute and their
ratio (ALEX's boxes per minute over the stand-in's), and the agents. It is no person (no second thoughts,
no corrections), but it is the whole path a person's teaching takes: WebSocket, owner, real-time loop,
learners. Takes ``demo + autonomy`` minutes of wall time.

Run by hand: ``python bench/live_teaching.py [--seed 3] [--demo 5] [--autonomy 5]``.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import contextlib
import json
import random
import sys
import tempfile
import time
from pathlib import Path

import httpx
import websockets

from server_load import start_server, stop_server  # bench/ is on the path: run as a file

from sim.tutors import CollectorTutor

STREAM_HZ = 30.0


async def demonstrate(base: str, world: str, minutes: float, reaction: float, jitter: float, seed: int) -> None:
    """Stream the stand-in's commands for ``minutes``: decisions on pushed states, ``reaction`` s late."""
    policy, rng = CollectorTutor().policy, random.Random(seed)
    pending: collections.deque[tuple[float, tuple[float, float]]] = collections.deque()
    command = (0.0, 0.0)
    url = base.replace("http", "ws", 1) + f"/api/worlds/{world}/live"
    async with websockets.connect(url, open_timeout=10) as ws:
        async def read() -> None:
            while True:
                state = json.loads(await ws.recv())
                if "observations" in state:
                    pending.append((time.monotonic(), policy(state["observations"])))

        reader = asyncio.create_task(read())
        end = time.monotonic() + minutes * 60
        try:
            while time.monotonic() < end:
                now = time.monotonic()
                while pending and now - pending[0][0] >= reaction:
                    _, wanted = pending.popleft()
                    command = tuple(max(-100.0, min(100.0, c + rng.uniform(-jitter, jitter))) for c in wanted)
                await ws.send(json.dumps({"tutor": {"left": command[0], "right": command[1]}}))
                await asyncio.sleep(1 / STREAM_HZ)
        finally:
            reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await reader


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--demo", type=float, default=5.0, help="minutes of demonstration")
    p.add_argument("--autonomy", type=int, default=5, help="minutes of autonomy")
    p.add_argument("--reaction", type=float, default=0.25, help="the stand-in's reaction time, seconds")
    p.add_argument("--jitter", type=float, default=10.0, help="how far off each stick may be, percent")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        proc, base = start_server(Path(tmp) / "live.db", Path(tmp) / "server.log")
        try:
            client = httpx.Client(base_url=base + "/api", timeout=10)
            world = client.post("/worlds", json={"kind": "arena", "seed": a.seed, "realtime": True}).json()["id"]
            client.put(f"/worlds/{world}/mode", json={"mode": "demonstration"})
            start = client.get(f"/worlds/{world}").json()["boxes"]
            asyncio.run(demonstrate(base, world, a.demo, a.reaction, a.jitter, a.seed))
            state = client.get(f"/worlds/{world}").json()
            taught = state["boxes"] - start
            print(f"demonstration: {a.demo:g} min, {taught} boxes, agents {state['agents']}", flush=True)
            client.put(f"/worlds/{world}/mode", json={"mode": "autonomy"})
            start = state["boxes"]
            for minute in range(1, a.autonomy + 1):
                time.sleep(60)
                state = client.get(f"/worlds/{world}").json()
                print(f"autonomy minute {minute}: {state['boxes'] - start} boxes so far", flush=True)
            alone = state["boxes"] - start
            ratio = (alone / a.autonomy) / (taught / a.demo) if taught else float("nan")
            print(f"ALEX alone: {alone} boxes in {a.autonomy} min, agents {state['agents']}; "
                  f"boxes per minute, ALEX / stand-in: {ratio:.2f}")
        finally:
            stop_server(proc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
