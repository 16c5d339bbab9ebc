"""How the real server holds against slow clients, a flooding WebSocket and a database removed under it.

Each part starts the real ``alex-server`` (a subprocess on a free loopback port, a temporary database,
``--no-ui``, so its fresh database has the three default real-time worlds) and prints what it measured:

- ``slow``: the server's descriptor limit set to ``--fds`` (256) in its own process; ``--half`` (300) clients
  each send part of a request's headers and wait for ``--seconds``: first each on one connection, then
  opening a new one as soon as the server closes theirs; meanwhile ``GET /api/health`` is timed every 50 ms
  (a timeout of 5 s counts as 5 s).
  Prints the health latency p50/p99/max, how many answered, the half-sent connections the server closed,
  and how often the server's log said it could not accept a connection.
- ``flood``: a client sends valid live messages on ``mountain-car-1``'s WebSocket as fast as it can for
  ``--seconds`` (5), connecting again whenever it is closed, while another watches ``pendulum-3``'s stream
  (20 states a second) and health is timed;
  then a client sends 60 KB invalid messages for as long. Prints messages sent, how the server answered
  (the close code), the longest wait between two of the watched stream's states, health latency, and the
  server's resident memory before, after and 3 s after the floods.
- ``deleted``: a world is taught over REST while the database files are removed; prints what the API said
  (health, steps refused), then stops the server cleanly, starts it again and prints what the restart found
  (worlds, records, steps) against what had been acknowledged.
- ``body``: five JSON bodies just under 8 MiB (``{"kind": ..., "pad": [1.0 x 1.65M, 1e100]}``) to ``POST /api/worlds``,
  then three legal snapshot PUTs of a car learner of ``--agents`` (18,000) agents, while health is timed
  and another world's stream watched; prints each request's answer and time, health, the longest gap.
- ``export``: a pendulum world with a record of ``--records`` (200,000) steps, then 40 exports of it at once
  as a dataset (``POST .../dataset``), while health is timed and the server's memory sampled; prints the
  answers, one export's time, health, and the memory before, at its peak and after.
- ``kill``: the car with its ``--agents``-agent learner taught over REST by a tutor stepping as fast as it
  is answered, and the server killed (``kill -9``) a few seconds in, five times (started again on the same
  database each time); prints per kill the acknowledged steps the restart does not have and the age of
  the oldest of them (the promise: at most half a second), and how long the restart took.

Run: ``make bench`` or ``python bench/server_faults.py [--only slow|flood|deleted|body|export|kill] [--seconds 5]``.
Servers listen on 127.0.0.1 only; every wait is bounded; the server is always stopped.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import numpy as np
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

import server_load  # noqa: E402  (a sibling script: bench/ is on the path when it runs)

ROOT = Path(__file__).resolve().parents[1]
HEALTH_TIMEOUT_S = 5.0


def start_server(db: Path, log: Path, fds: int | None = None) -> tuple[subprocess.Popen, str]:
    """``alex-server --no-ui`` on a free loopback port (its descriptor limit ``fds``), once health answers;
    the log appended to (the deleted-database part starts a second server on it)."""
    return server_load.start_server(db, log, max_worlds=None, fds=fds, append=True)


def stop(proc: subprocess.Popen) -> None:
    """A clean stop (SIGINT, as Ctrl-C), killed after 20 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def percentiles(values: list[float]) -> str:
    if not values:
        return "none"
    a = np.asarray(values) * 1000
    return f"p50 {np.percentile(a, 50):.1f} ms, p99 {np.percentile(a, 99):.1f} ms, max {a.max():.1f} ms"


async def time_health(url: str, until: Callable[[], bool]) -> tuple[list[float], int]:
    """Health's latency every 50 ms until ``until()``; a timeout counts as :data:`HEALTH_TIMEOUT_S`."""
    out, ok = [], 0
    async with httpx.AsyncClient(timeout=HEALTH_TIMEOUT_S) as client:
        while not until():
            t = time.perf_counter()
            try:
                r = await client.get(f"{url}/api/health", headers={"connection": "close"})
                ok += r.status_code == 200
                out.append(time.perf_counter() - t)
            except httpx.HTTPError:
                out.append(HEALTH_TIMEOUT_S)
            await asyncio.sleep(0.05)
    return out, ok


# -- slow clients -------------------------------------------------------------------------------------------

async def slow_clients(url: str, port: int, half: int, seconds: float, reconnect: bool) -> dict[str, float]:
    end = time.monotonic() + seconds
    closed = 0

    async def one() -> None:
        nonlocal closed
        tries = 0
        while time.monotonic() < end and (reconnect or tries == 0):
            tries += 1
            try:
                reader, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), 5)
            except (OSError, asyncio.TimeoutError):
                await asyncio.sleep(0.05)
                continue
            writer.write(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")  # never finished
            try:
                left = end - time.monotonic()
                if left > 0 and await asyncio.wait_for(reader.read(1024), left) is not None:
                    closed += 1  # the server answered or closed it: open another
            except (OSError, asyncio.TimeoutError):
                pass
            finally:
                writer.close()

    attackers = [asyncio.create_task(one()) for _ in range(half)]
    await asyncio.sleep(1.0)  # let them all connect first
    latencies, ok = await time_health(url, lambda: time.monotonic() >= end)
    await asyncio.gather(*attackers, return_exceptions=True)
    return {"latencies": latencies, "ok": ok, "closed": closed}


def part_slow(args: argparse.Namespace, folder: Path) -> None:
    for reconnect in (False, True):
        slow_once(args, folder, reconnect)


def slow_once(args: argparse.Namespace, folder: Path, reconnect: bool) -> None:
    log = folder / f"slow-{reconnect}.log"
    proc, url = start_server(folder / f"slow-{reconnect}.db", log, fds=args.fds)
    try:
        port = int(url.rsplit(":", 1)[1])
        found = asyncio.run(slow_clients(url, port, args.half, args.seconds, reconnect))
    finally:
        stop(proc)
    text = log.read_text(errors="replace")
    print(f"slow clients: {args.half} half-sent requests against a server limited to {args.fds} descriptors, "
          f"{args.seconds:g} s, {'each opened again as soon as it is closed' if reconnect else 'held'}")
    print(f"  health: {percentiles(found['latencies'])}; {found['ok']} of {len(found['latencies'])} answered 200")
    print(f"  half-sent connections the server answered or closed: {found['closed']}")
    print(f"  log: {text.count('out of system resource')} 'out of system resource' lines "
          f"({text.count('could not accept')} 'could not accept' summaries), {len(text) / 1024:.0f} KB")


# -- a flooding WebSocket -----------------------------------------------------------------------------------

async def flood(url: str, seconds: float, payload: str, watch: str = "pendulum-3",
                flooded: str = "mountain-car-1") -> dict[str, object]:
    ws_url = url.replace("http://", "ws://")
    gaps: list[float] = []
    sent = connections = 0
    outcome = "still open"
    done = False

    async def watcher() -> None:
        async with connect(f"{ws_url}/api/worlds/{watch}/live", max_size=None) as ws:
            last = None
            while not done:
                try:
                    await asyncio.wait_for(ws.recv(), 10)
                except asyncio.TimeoutError:
                    gaps.append(10.0)
                    continue
                now = time.monotonic()
                if last is not None:
                    gaps.append(now - last)
                last = now

    async def flooder() -> None:
        nonlocal sent, outcome, connections
        end = time.monotonic() + seconds
        while time.monotonic() < end:  # closed: it connects again, for the whole flood
            connections += 1
            async with connect(f"{ws_url}/api/worlds/{flooded}/live", max_size=None, write_limit=2 ** 20) as ws:
                try:
                    while time.monotonic() < end:
                        await ws.send(payload)
                        sent += 1
                        if sent % 100 == 0:
                            await asyncio.sleep(0)  # let this process's watcher read too
                except ConnectionClosed as e:
                    outcome = f"closed {e.rcvd.code} ({e.rcvd.reason})" if e.rcvd else "closed without a code"

    watching = asyncio.create_task(watcher())
    await asyncio.sleep(1.0)
    start = time.monotonic()
    flooding = asyncio.create_task(flooder())
    latencies, _ = await time_health(url, flooding.done)
    await flooding
    elapsed = time.monotonic() - start
    done = True
    await asyncio.wait_for(watching, 15)
    return {"sent": sent, "outcome": outcome, "longest": max(gaps, default=float("nan")), "latencies": latencies,
            "elapsed": elapsed, "connections": connections}


def part_flood(args: argparse.Namespace, folder: Path) -> None:
    proc, url = start_server(folder / "flood.db", folder / "flood.log")
    try:
        before = rss_mb(proc.pid)
        valid = asyncio.run(flood(url, args.seconds, json.dumps({"tutor": {"motor": 1}})))
        after_valid = rss_mb(proc.pid)
        invalid = asyncio.run(flood(url, args.seconds, "x" * 60_000))
        after = rss_mb(proc.pid)
        time.sleep(3.0)
        later = rss_mb(proc.pid)
        alive = httpx.get(f"{url}/api/health", timeout=HEALTH_TIMEOUT_S).json()
    finally:
        stop(proc)
    for name, found in (("valid messages", valid), ("60 KB invalid messages", invalid)):
        print(f"flood of {name} on one world's WebSocket, {args.seconds:g} s: {found['sent']} sent "
              f"({found['sent'] / found['elapsed']:.0f}/s) over {found['connections']} connections (the flooder "
              f"connects again when closed), the last {found['outcome']}")
        print(f"  another world's stream: longest wait between two states {found['longest'] * 1000:.0f} ms "
              "(every 50 ms unflooded)")
        print(f"  health meanwhile: {percentiles(found['latencies'])}")
    print(f"  server memory: {before:.0f} MB before, {after_valid:.0f} MB after the valid flood, {after:.0f} MB "
          f"after the invalid one, {later:.0f} MB 3 s later; health then {alive}")


# -- the database removed -----------------------------------------------------------------------------------

def part_deleted(args: argparse.Namespace, folder: Path) -> None:
    db, log = folder / "deleted.db", folder / "deleted.log"
    proc, url = start_server(db, log)
    acknowledged = refused = 0
    try:
        with httpx.Client(base_url=url, timeout=10) as c:
            wid = c.post("/api/worlds", json={"kind": "mountain_car"}).json()["id"]
            for i in range(400):
                if i == 200:
                    for suffix in ("", "-wal", "-shm"):
                        Path(f"{db}{suffix}").unlink(missing_ok=True)
                    health = c.get("/api/health")
                    print(f"database removed after 200 steps: health {health.status_code} {health.json()}")
                r = c.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 1 if i % 40 < 20 else -1}})
                if r.status_code == 200:
                    acknowledged += 1
                else:
                    refused += 1
                    if refused == 1:
                        print(f"  first step refused: {r.status_code} {r.json()['detail']}")
            created = c.post("/api/worlds", json={"kind": "arena"})
            acknowledged_worlds = len(c.get("/api/worlds").json())
            health = c.get("/api/health")
            print(f"  then: {acknowledged} steps acknowledged, {refused} refused; a new world "
                  f"{created.status_code}; health {health.status_code}")
            t = time.monotonic()
            while c.get("/api/health").status_code != 200 and time.monotonic() - t < 5:
                time.sleep(0.05)
            back = c.get("/api/health").status_code == 200
            print(f"  the database back at its path {time.monotonic() - t:.2f} s later: {back and db.exists()}")
            for i in range(100):
                r = c.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 1 if i % 40 < 20 else -1}})
                acknowledged += r.status_code == 200
            print(f"  {acknowledged} steps acknowledged after 100 more")
    finally:
        stop(proc)
    proc, url = start_server(db, log)
    try:
        with httpx.Client(base_url=url, timeout=10) as c:
            worlds = c.get("/api/worlds").json()
            found = c.get(f"/api/worlds/{wid}/demonstrations", params={"limit": 1}).json()["total"] \
                if any(w["id"] == wid for w in worlds) else 0
            step_now = next((w["step"] for w in worlds if w["id"] == wid), None)
    finally:
        stop(proc)
    print(f"  after a clean stop and a restart: {len(worlds)} worlds ({acknowledged_worlds} acknowledged), "
          f"the taught world {'back' if step_now is not None else 'GONE'} at step {step_now} with {found} records "
          f"({acknowledged} acknowledged)")
    errors = [line for line in log.read_text(errors="replace").splitlines() if "database" in line]
    print(f"  the log said: {errors[:2]}")


# -- big bodies ---------------------------------------------------------------------------------------------

def big_car_learner(folder: Path, agents: int, url: str, world: str) -> dict[str, object]:
    """A snapshot of the car's learner with ``agents`` agents, as ``PUT .../snapshot`` takes it: the world's
    learner taught a few steps, its agents then laid out as a grid of boxes over the car's states, each
    with the action of a checkerboard (growing one by teaching takes minutes: agents merge, and a learner
    taught on random labels levels off at a few thousand). Kept in ``folder`` for the next part."""
    kept = folder / f"car-{agents}.json"
    if kept.exists():
        return json.loads(kept.read_text())
    from alex import Alex

    base = httpx.get(f"{url}/api/worlds/{world}/learners/motor/snapshot", timeout=30).json()
    learner = Alex.from_dict(base)
    for i in range(30):
        learner.step({"position": -1.2 + i * 0.06, "velocity": -0.07 + i * 0.0045}, (i // 5) % 3 - 1)
    snapshot = learner.to_dict()
    template = snapshot["agents"][0]
    side = int(np.ceil(np.sqrt(agents)))
    cells = []
    for k in range(agents):
        i, j = divmod(k, side)
        p0, v0 = -1.2 + 1.8 * i / side, -0.07 + 0.14 * j / side
        p1, v1 = p0 + 1.8 / side, v0 + 0.14 / side
        cells.append({**template, "id": k, "action": snapshot["actions"].index((i + j) % 3 - 1),
                      "ranges": {"position": [p0, p1, 1e-4, 1e-4, 2, 2], "velocity": [v0, v1, 1e-5, 1e-5, 2, 2]},
                      "origin": {"position": (p0 + p1) / 2, "velocity": (v0 + v1) / 2},
                      "tiebreak": float(np.random.default_rng(k).random())})
    snapshot.update(agents=cells, next_id=agents, previous_id=None)
    Alex.from_dict(snapshot)  # a learner it makes
    kept.write_text(json.dumps(snapshot))
    return snapshot


async def timed_requests(url: str, requests: list[tuple[str, str, bytes]], watch: str = "pendulum-3"
                         ) -> dict[str, object]:
    """``requests`` (method, path, body) one after the other while health is timed and ``watch``'s stream read."""
    answers: list[tuple[int, float]] = []
    gaps: list[float] = []
    done = False

    async def watcher() -> None:
        async with connect(f"{url.replace('http://', 'ws://')}/api/worlds/{watch}/live", max_size=None) as ws:
            last = None
            while not done:
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(ws.recv(), 10)
                    now = time.monotonic()
                    if last is not None:
                        gaps.append(now - last)
                    last = now

    async def sender() -> None:
        async with httpx.AsyncClient(base_url=url, timeout=120) as client:
            for method, path, body in requests:
                t = time.perf_counter()
                r = await client.request(method, path, content=body, headers={"content-type": "application/json"})
                answers.append((r.status_code, time.perf_counter() - t))

    watching = asyncio.create_task(watcher())
    await asyncio.sleep(1.0)
    sending = asyncio.create_task(sender())
    latencies, _ = await time_health(url, sending.done)
    await sending
    done = True
    await asyncio.wait_for(watching, 15)
    return {"answers": answers, "latencies": latencies, "longest": max(gaps, default=float("nan"))}


def part_body(args: argparse.Namespace, folder: Path) -> None:
    proc, url = start_server(folder / "body.db", folder / "body.log")
    try:
        pad = b'{"kind": "mountain_car", "pad": [' + b"1.0, " * 1_650_000 + b"1e100]}"  # just under 8 MiB
        bodies = asyncio.run(timed_requests(url, [("POST", "/api/worlds", pad)] * 5))
        snapshot = json.dumps(big_car_learner(folder, args.agents, url, "mountain-car-1")).encode()
        path = "/api/worlds/mountain-car-1/learners/motor/snapshot"
        puts = asyncio.run(timed_requests(url, [("PUT", path, snapshot)] * 3))
    finally:
        stop(proc)
    for name, found in ((f"5 bodies of {len(pad) / 2**20:.1f} MiB to POST /api/worlds", bodies),
                        (f"3 legal snapshot PUTs of {len(snapshot) / 2**20:.1f} MiB ({args.agents} agents)", puts)):
        answers = ", ".join(f"{code} in {t:.2f} s" for code, t in found["answers"])
        print(f"{name}: {answers}")
        print(f"  health meanwhile: {percentiles(found['latencies'])}; another world's stream: longest wait "
              f"between two states {found['longest'] * 1000:.0f} ms (every 50 ms undisturbed)")


# -- exports ------------------------------------------------------------------------------------------------

def part_export(args: argparse.Namespace, folder: Path) -> None:
    proc, url = start_server(folder / "export.db", folder / "export.log")
    try:
        with httpx.Client(base_url=url, timeout=120) as c:
            wid = c.post("/api/worlds", json={"kind": "pendulum"}).json()["id"]
            c.post(f"/api/worlds/{wid}/step", json={"tutor": {"torque": 1.0}})
            t = time.monotonic()
            while c.get(f"/api/worlds/{wid}/demonstrations", params={"limit": 1}).json()["total"] < args.records:
                c.post(f"/api/worlds/{wid}/step", json={"steps": 1000})  # the learner acts: one agent, fast
            print(f"exports: a pendulum world of {args.records} records made in {time.monotonic() - t:.0f} s")
        before = rss_mb(proc.pid)
        peak = [before]
        results: list[tuple[int, float]] = []

        async def exports() -> list[float]:
            async with httpx.AsyncClient(base_url=url, timeout=600) as client:
                async def one(i: int) -> None:
                    t0 = time.perf_counter()
                    r = await client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": f"bench/export-v{i}"})
                    results.append((r.status_code, time.perf_counter() - t0))

                async def sample() -> None:
                    while len(results) < 40:
                        peak.append(rss_mb(proc.pid))
                        await asyncio.sleep(0.2)

                tasks = [asyncio.create_task(one(i)) for i in range(40)]
                sampling = asyncio.create_task(sample())
                latencies, _ = await time_health(url, lambda: len(results) == 40)
                await asyncio.gather(*tasks, sampling)
                return latencies

        latencies = asyncio.run(exports())
        after = rss_mb(proc.pid)
    finally:
        stop(proc)
    codes = {code: sum(1 for c, _ in results if c == code) for code in sorted({c for c, _ in results})}
    written = [t for c, t in results if c == 201]
    print(f"  40 exports at once: answers {codes}; the export written took {max(written, default=float('nan')):.1f} s"
          f"; the others answered within {max((t for c, t in results if c != 201), default=float('nan')):.2f} s")
    print(f"  health meanwhile: {percentiles(latencies)}")
    print(f"  server memory: {before:.0f} MB before, {max(peak):.0f} MB at its peak, {after:.0f} MB after")


# -- kill -9 while a big learner is taught ------------------------------------------------------------------

def part_kill(args: argparse.Namespace, folder: Path) -> None:
    db, log = folder / "kill.db", folder / "kill.log"
    proc, url = start_server(db, log)
    snapshot = big_car_learner(folder, args.agents, url, "mountain-car-1")
    with httpx.Client(base_url=url, timeout=60) as c:
        wid = c.post("/api/worlds", json={"kind": "mountain_car"}).json()["id"]
        r = c.put(f"/api/worlds/{wid}/learners/motor/snapshot", json=snapshot)
        assert r.status_code == 200, r.text
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(args.kills):
        acked: list[tuple[int, float]] = []  # (records the world has after it, when it was answered)
        with httpx.Client(base_url=url, timeout=30) as c:
            total = c.get(f"/api/worlds/{wid}/demonstrations", params={"limit": 1}).json()["total"]
            end = time.monotonic() + rng.uniform(3.0, 6.0)
            i = 0
            while time.monotonic() < end:
                r = c.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 1 if i % 40 < 20 else -1}})
                i += 1
                if r.status_code == 409:  # at the goal
                    c.post(f"/api/worlds/{wid}/reset")
                    continue
                if r.status_code == 200:
                    total += 1
                    acked.append((total, time.monotonic()))
        killed_at = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        t = time.monotonic()
        proc, url = start_server(db, log)
        restart = time.monotonic() - t
        with httpx.Client(base_url=url, timeout=60) as c:
            kept = c.get(f"/api/worlds/{wid}/demonstrations", params={"limit": 1}).json()["total"]
            agents = c.get(f"/api/worlds/{wid}").json()["agents"]["motor"]
        lost = [at for n, at in acked if n > kept]
        rows.append((len(acked), len(lost), killed_at - min(lost) if lost else 0.0, restart, agents))
    stop(proc)
    print(f"kill -9 while a car learner of {args.agents} agents is taught over REST, {args.kills} times:")
    for n, (steps, lost, age, restart, agents) in enumerate(rows, 1):
        print(f"  kill {n}: {steps} steps acknowledged, {lost} of them not kept, the oldest {age:.2f} s old; "
              f"healthy again {restart:.1f} s after the restart began ({agents} agents)")
    print(f"  worst: {max(r[1] for r in rows)} acknowledged steps lost, the oldest {max(r[2] for r in rows):.2f} s old "
          "(the promise: at most half a second)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=["slow", "flood", "deleted", "body", "export", "kill"], default=None)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--fds", type=int, default=256)
    parser.add_argument("--half", type=int, default=300)
    parser.add_argument("--agents", type=int, default=18_000, help="agents of the big learner (body, kill)")
    parser.add_argument("--records", type=int, default=200_000, help="records of the exported world (export)")
    parser.add_argument("--kills", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(os.environ.get("BENCH_KEEP") or d)
        os.environ["MINARI_DATASETS_PATH"] = str(folder / "minari")  # the servers' exports go to the folder
        for name, part in (("slow", part_slow), ("flood", part_flood), ("deleted", part_deleted), ("body", part_body),
                           ("export", part_export), ("kill", part_kill)):
            if args.only in (None, name):
                part(args, folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
