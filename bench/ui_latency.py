"""How live the real-time arena is for a tutor at the drive page: update rate and command latency.

Starts the real server (``--no-ui``, a temporary database, free loopback port) with its default
real-time arena, connects to the arena's WebSocket as the drive page does, and measures:

- **updates**: states pushed per second (target: 20 Hz or more);
- **latency**: from sending a wheel command to the first pushed state in which the rover has moved
  (target: within 100 ms), over ``--trials`` commands, each from rest.

Run by hand: ``python bench/ui_latency.py [--trials 20]``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import websockets

from server_load import start_server, stop_server  # bench/ is on the path: run as a file


async def measure(base: str, trials: int, seconds: float) -> tuple[float, list[float]]:
    url = base.replace("http", "ws", 1) + "/api/worlds/arena-2/live"
    async with websockets.connect(url) as ws:
        rest = json.dumps({"tutor": {"left": 0, "right": 0}})
        start, count = time.perf_counter(), 0
        while time.perf_counter() - start < seconds:  # at rest: just count the updates
            await ws.send(rest)
            try:
                await asyncio.wait_for(ws.recv(), timeout=0.1)
                count += 1
            except asyncio.TimeoutError:
                pass
        rate = count / (time.perf_counter() - start)
        latencies = []
        go = json.dumps({"tutor": {"left": 60, "right": 60}})
        for _ in range(trials):
            # come to rest, and take the pose at rest from a fresh state
            for _ in range(10):
                await ws.send(rest)
                state = json.loads(await ws.recv())
            pose = (state["rover"]["x"], state["rover"]["y"], state["rover"]["heading"])
            t0 = time.perf_counter()
            await ws.send(go)
            while True:
                state = json.loads(await ws.recv())
                now = (state["rover"]["x"], state["rover"]["y"], state["rover"]["heading"])
                if max(abs(a - b) for a, b in zip(now, pose)) > 1e-6:
                    latencies.append((time.perf_counter() - t0) * 1000)
                    break
                if time.perf_counter() - t0 > 2:
                    latencies.append(float("inf"))
                    break
                await ws.send(go)
            for _ in range(5):  # drive back a little so the rover stays in the arena
                await ws.send(json.dumps({"tutor": {"left": -60, "right": -60}}))
                await ws.recv()
        return rate, latencies


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=5.0, help="how long to count the updates")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        proc, base = start_server(Path(tmp) / "bench.db", Path(tmp) / "server.log")
        try:
            rate, lat = asyncio.run(measure(base, args.trials, args.seconds))
        finally:
            stop_server(proc)
    lat_a = np.array(lat)
    print(f"arena updates pushed: {rate:.1f} per second (target >= 20)  {'ok' if rate >= 20 else 'MISSED'}")
    print(f"wheel command to motion, ms over {len(lat)} trials: p50 {np.percentile(lat_a, 50):.1f}  "
          f"p95 {np.percentile(lat_a, 95):.1f}  max {lat_a.max():.1f} (target <= 100)  "
          f"{'ok' if lat_a.max() <= 100 else 'MISSED'}")
    return 0 if rate >= 20 and lat_a.max() <= 100 else 1


if __name__ == "__main__":
    sys.exit(main())
