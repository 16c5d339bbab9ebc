"""Whether the server keeps its real-time worlds on time under live and scripted tutors at once.

Starts the real ``alex-server`` (a subprocess on a free loopback port, a temporary database, ``--no-ui``),
whose fresh database gets the default real-time worlds: a Mountain Car at 20 Hz and an arena at 4 Hz. For
``--seconds`` (30 by default) it then runs, together:

- 20 WebSocket clients, 10 on each real-time world, each sending its live tutor input at 30 Hz (Mountain Car
  ``{"motor": 1}``, arena ``{"left": 50, "right": 50}``) and counting the states pushed to it;
- 5 REST scripted tutors, each on a non-real-time Mountain Car of its own, looping ``POST step`` with the
  paper's tutor action (and ``reset`` when the car is at the goal), timing every request.

With ``--taught N`` the server also runs N more real-time worlds, arenas and Mountain Cars in turn, each
given taught learners before the load starts (``PUT`` of snapshots: the arena's two learners after the
collector's 5-minute demonstration, the car's after one demonstration of the paper's tutor), driven by
nobody (ALEX acts on its own, as a taught world left in autonomy); ``--max-worlds`` is raised to fit. A car
that reaches the goal stops (it is done) until reset: a thread resets the taught cars when it finds them
done (it looks every 0.1 s, so each episode of about 6 s loses at most two ticks of the rate).

``--big AGENTS`` adds one more real-time arena whose two learners hold that many Context agents each (a
taught learner's agents copied to random places of its domains), in autonomy: whether a world that big
keeps its rate, and lets the others keep theirs.

Prints per real-time world the decision periods the clock gave it against the expected rate x seconds
(``GET /api/clock``'s ticks before and after, over the kind's parts per period; a car waiting at the goal
for the resetter is still ticked, so this is the server's pace, not the resetter's) and whether within
the tolerance (``--tolerance``, 10% by default; the taught worlds summarised
as how many are within it, and the worst ratio); the REST latency p50/p95/p99/max and requests per
second; the states received per WebSocket client per second (min/mean) and the loops' jitter as the
WebSocket tutors see it (how late each state came after the one before, beyond the usual gap between
two: p50/p99/max); the errors (any refused request, error message or dropped connection: must be 0). Exits 1
if a world is off by more than the tolerance or there was an error. The server is always terminated.

Run: ``make bench`` or ``python bench/server_load.py [--seconds 30] [--taught 100 --tolerance 0.05]``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from websockets.asyncio.client import connect

from app.kinds import WORLDS
from devices.mosquitto import free_port

ROOT = Path(__file__).resolve().parents[1]
LIVE_HZ = 30.0
LIVE_INPUT = {"mountain_car": {"motor": 1}, "arena": {"left": 50, "right": 50}}
TOLERANCE = 0.10
MOUNTAIN_CAR_TUTOR = WORLDS["mountain_car"].scripted_tutor()
START_TIMEOUT_S = 30.0


def start_server(db: Path, log: Path, max_worlds: int | None = 16, fds: int | None = None,
                 append: bool = False, ui_port: int | None = None) -> tuple[subprocess.Popen, str]:
    """``alex-server --no-ui`` on a free loopback port, once ``/api/health`` answers. ``max_worlds``: its
    ``--max-worlds`` (None: the server's default); ``fds``: its descriptor limit, set in its own process;
    ``append``: the log goes on after what an earlier server wrote there; ``ui_port``: with the viser UI
    there instead of none."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("ALEX_TOKEN", "ALEX_DB")}
    extra = [] if max_worlds is None else ["--max-worlds", str(max_worlds)]
    extra += ["--no-ui"] if ui_port is None else ["--viser-port", str(ui_port)]

    def limit() -> None:
        if fds is not None:
            resource.setrlimit(resource.RLIMIT_NOFILE, (fds, fds))

    with log.open("ab" if append else "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "app.main", "--host", "127.0.0.1", "--port", str(port),
                                 "--db", str(db), *extra], cwd=ROOT, env=env,
                                stdout=out, stderr=subprocess.STDOUT, preexec_fn=limit)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"alex-server exited with {proc.returncode}:\n{log.read_text(errors='replace')}")
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"{url}/api/health", timeout=1.0).status_code == 200:
                return proc, url
        time.sleep(0.1)
    proc.kill()
    raise SystemExit(f"alex-server not healthy after {START_TIMEOUT_S} s:\n{log.read_text(errors='replace')}")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


class Errors:
    """Every error of the run, counted (and the first few kept to show)."""

    def __init__(self) -> None:
        self.count = 0
        self.first: list[str] = []
        self._lock = threading.Lock()

    def add(self, what: str) -> None:
        with self._lock:
            self.count += 1
            if len(self.first) < 5:
                self.first.append(what)


# -- the live tutors ----------------------------------------------------------------------------------------------


async def live_client(url: str, world_id: str, tutor: dict, start: asyncio.Event, stop: asyncio.Event,
                      counts: list[int], slot: int, errors: Errors, connected: asyncio.Semaphore,
                      arrivals: list[float]) -> None:
    """One WebSocket tutor: sends ``tutor`` at :data:`LIVE_HZ` from ``start`` to ``stop``, counts the states
    (and notes when each came, in ``arrivals``)."""
    ws_url = url.replace("http://", "ws://") + f"/api/worlds/{world_id}/live"
    try:
        async with connect(ws_url, open_timeout=10, close_timeout=2, max_size=1 << 20) as ws:
            connected.release()

            async def receive() -> None:
                async for raw in ws:
                    message = json.loads(raw)
                    if "error" in message:
                        errors.add(f"{world_id} live: {message['error']}")
                    elif start.is_set() and not stop.is_set():
                        counts[slot] += 1
                        arrivals.append(time.monotonic())

            receiver = asyncio.create_task(receive())
            period, text = 1.0 / LIVE_HZ, json.dumps({"tutor": tutor})
            next_at = time.monotonic()
            while not stop.is_set():
                await ws.send(text)
                next_at += period
                await asyncio.sleep(max(0.0, next_at - time.monotonic()))
            receiver.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await receiver
    except Exception as e:  # a dropped or refused connection
        errors.add(f"{world_id} live: {type(e).__name__}: {e}")
        connected.release()


# -- the scripted tutors ------------------------------------------------------------------------------------------


def rest_tutor(url: str, start: threading.Event, stop: threading.Event, latencies: list[float],
               errors: Errors) -> None:
    """One REST tutor on a Mountain Car of its own: ``POST step`` with the paper's tutor, timed, until ``stop``."""
    with httpx.Client(base_url=url, timeout=10.0) as client:
        r = client.post("/api/worlds", json={"kind": "mountain_car", "seed": 0})
        if r.status_code != 201:
            errors.add(f"create: {r.status_code} {r.text[:200]}")
            return
        state = r.json()
        path = f"/api/worlds/{state['id']}"
        start.wait()
        while not stop.is_set():
            t = time.perf_counter()
            try:
                if state["done"]:
                    r = client.post(f"{path}/reset", json={})
                else:
                    r = client.post(f"{path}/step", json={"tutor": MOUNTAIN_CAR_TUTOR(state["observations"])})
            except httpx.HTTPError as e:
                errors.add(f"rest: {type(e).__name__}: {e}")
                continue
            latencies.append(time.perf_counter() - t)
            if r.status_code != 200:
                errors.add(f"rest: {r.status_code} {r.text[:200]}")
                continue
            state = r.json()


# -- the taught worlds --------------------------------------------------------------------------------------------


def taught_snapshots() -> dict[str, dict[str, dict]]:
    """Per kind, its learners' snapshots after a demonstration (the arena: the collector's 5 minutes)."""
    from sim.experiments import mountain_car, rover

    session = rover.Session(seed=0, tutor="collector")
    session.demonstrate(5 * rover.STEPS_PER_MINUTE)
    _, car, _, _ = mountain_car.run_full(0)
    return {"arena": {w: learner.to_dict() for w, learner in session.learners.items()},
            "mountain_car": {"motor": car.to_dict()}}


def add_taught(client: httpx.Client, n: int, errors: Errors) -> list[dict]:
    """``n`` real-time worlds, arenas and cars in turn, their learners replaced by taught ones, in autonomy."""
    snaps = taught_snapshots() if n else {}
    out = []
    for i in range(n):
        kind = ("arena", "mountain_car")[i % 2]
        r = client.post("/api/worlds", json={"kind": kind, "seed": i, "realtime": True})
        if r.status_code != 201:
            errors.add(f"create taught {kind}: {r.status_code} {r.text[:200]}")
            continue
        wid = r.json()["id"]
        for name, snap in snaps[kind].items():
            r = client.put(f"/api/worlds/{wid}/learners/{name}/snapshot", json=snap)
            if r.status_code != 200:
                errors.add(f"taught {wid}/{name}: {r.status_code} {r.text[:200]}")
        client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
        out.append(client.get(f"/api/worlds/{wid}").json())
    return out


def big_snapshot(taught: dict, agents: int, seed: int) -> dict:
    """A taught arena learner's snapshot grown to ``agents`` Context agents: each a copy of a taught one
    at a random place of the observed domains, with a random action of its table (what a long, varied
    teaching leaves; it costs a decision what as many agents learned would)."""
    rng = np.random.default_rng(seed)
    snap = json.loads(json.dumps(taught))
    names, low, high = snap["signals"]["names"], snap["signals"]["low"], snap["signals"]["high"]
    template = snap["agents"][0]
    rows = []
    for i in range(agents):
        row = json.loads(json.dumps(template))
        row.update(id=i + 1, action=int(rng.integers(len(snap["actions"]))), selections=0, created_at=0,
                   tiebreak=float(rng.random()), confidence=0.5)
        for name, lo, hi in zip(names, low, high):
            width = (hi - lo) * 0.05
            centre = float(rng.uniform(lo, hi))
            row["ranges"][name][:2] = [centre - width / 2, centre + width / 2]
            row["origin"][name] = centre
        rows.append(row)
    snap.update(agents=rows, next_id=agents + 1, created_count=agents, destroyed_count=0, previous_id=None)
    snap.pop("stalls", None)
    return snap


def add_big(client: httpx.Client, agents: int, errors: Errors) -> dict | None:
    """A real-time arena whose two learners hold ``agents`` Context agents each, in autonomy."""
    taught = taught_snapshots()["arena"]
    r = client.post("/api/worlds", json={"kind": "arena", "seed": 999, "realtime": True})
    if r.status_code != 201:
        errors.add(f"create big arena: {r.status_code} {r.text[:200]}")
        return None
    wid = r.json()["id"]
    for i, (name, snap) in enumerate(taught.items()):
        r = client.put(f"/api/worlds/{wid}/learners/{name}/snapshot", json=big_snapshot(snap, agents, i), timeout=120)
        if r.status_code != 200:
            errors.add(f"big {wid}/{name}: {r.status_code} {r.text[:200]}")
    client.put(f"/api/worlds/{wid}/mode", json={"mode": "autonomy"})
    return client.get(f"/api/worlds/{wid}").json()


def resetter(url: str, worlds: list[dict], stop: threading.Event, resets: list[int], errors: Errors) -> None:
    """Reset the taught cars that reached the goal, until ``stop``."""
    cars = {w["id"] for w in worlds if w["kind"] == "mountain_car"}
    with httpx.Client(base_url=url, timeout=10.0) as client:
        while cars and not stop.wait(0.1):
            try:
                for w in client.get("/api/worlds").json():
                    if w["id"] in cars and w["done"]:
                        client.post(f"/api/worlds/{w['id']}/reset", json={})
                        resets[0] += 1
            except httpx.HTTPError as e:
                errors.add(f"resetter: {type(e).__name__}: {e}")


# -- the run ------------------------------------------------------------------------------------------------------


def rss_mb(pid: int | None) -> float | None:
    """The resident memory of process ``pid`` in MB (Linux's /proc; ``None`` elsewhere)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError):
        pass
    return None


async def run(url: str, seconds: float, clients_per_world: int, rest_tutors: int, taught: int = 0,
              tolerance: float = TOLERANCE, big: int = 0, pid: int | None = None) -> int:
    errors = Errors()
    memory = [rss_mb(pid)]
    with httpx.Client(base_url=url, timeout=30.0) as client:
        worlds = {w["kind"]: w for w in client.get("/api/worlds").json() if w["realtime"] and w["kind"] in LIVE_INPUT}
        if sorted(worlds) != ["arena", "mountain_car"]:
            raise SystemExit(f"expected the default real-time Mountain Car and arena, found {sorted(worlds)}")
        extra = add_taught(client, taught, errors)
        memory.append(rss_mb(pid))
        if extra:
            agents = extra[0]["agents"]
            print(f"{len(extra)} taught real-time worlds added (an arena's learners hold {agents})")
            if None not in memory:
                print(f"memory: the server's resident set {memory[0]:.0f} MB before them, {memory[1]:.0f} MB after: "
                      f"{(memory[1] - memory[0]) / len(extra):.2f} MB per taught world")
        heavy = add_big(client, big, errors) if big else None
        if heavy is not None:
            print(f"and {heavy['id']}, an arena whose learners hold {heavy['agents']}")
            extra.append(heavy)

    start, stop = asyncio.Event(), asyncio.Event()
    live = [(kind, w["id"]) for kind, w in worlds.items() for _ in range(clients_per_world)]
    counts = [0] * len(live)
    arrivals: list[list[float]] = [[] for _ in live]
    connected = asyncio.Semaphore(0)
    tasks = [asyncio.create_task(live_client(url, wid, LIVE_INPUT[kind], start, stop, counts, i, errors, connected,
                                             arrivals[i]))
             for i, (kind, wid) in enumerate(live)]
    rest_start, rest_stop = threading.Event(), threading.Event()
    latencies: list[list[float]] = [[] for _ in range(rest_tutors)]
    threads = [threading.Thread(target=rest_tutor, args=(url, rest_start, rest_stop, latencies[i], errors),
                                name=f"rest-{i}", daemon=True) for i in range(rest_tutors)]
    resets = [0]
    threads.append(threading.Thread(target=resetter, args=(url, extra, rest_stop, resets, errors), daemon=True))
    for t in threads:
        t.start()
    try:
        await asyncio.wait_for(asyncio.gather(*(connected.acquire() for _ in live)), timeout=20)
        async with httpx.AsyncClient(base_url=url, timeout=10.0) as aclient:
            parts = {k["kind"]: k["parts"] for k in (await aclient.get("/api/kinds")).json()}

            async def steps() -> dict[str, float]:
                """Per world, the decision periods the clock gave it (its ticks over its parts): a car at
                the goal still has its ticks (it waits for the resetter), so the ratio is the server's."""
                ticks = (await aclient.get("/api/clock")).json()["ticks"]
                of = lambda w: ticks[w["id"]] / parts[w["kind"]]  # noqa: E731
                return {**{kind: of(w) for kind, w in worlds.items()}, **{w["id"]: of(w) for w in extra}}

            before, t0 = await steps(), time.monotonic()
            start.set()
            rest_start.set()
            await asyncio.sleep(seconds)
            stop.set()
            rest_stop.set()
            after, elapsed = await steps(), time.monotonic() - t0
            clock = (await aclient.get("/api/clock")).json()
    finally:
        stop.set()
        rest_start.set()
        rest_stop.set()
        await asyncio.wait_for(asyncio.gather(*tasks, return_exceptions=True), timeout=15)
        for t in threads:
            t.join(timeout=15)

    ok = True
    print(f"{seconds:.0f} s: {len(live)} WebSocket tutors at {LIVE_HZ:.0f} Hz, {rest_tutors} REST tutors "
          f"(measured over {elapsed:.2f} s)")
    within_label = f"within {tolerance:.0%}"
    print(f"{'world':>14} {'rate Hz':>8} {'periods':>8} {'expected':>9} {'ratio':>6} {within_label:>10}")
    for kind, w in worlds.items():
        ticks, expected = after[kind] - before[kind], w["rate"] * elapsed
        within = abs(ticks / expected - 1.0) <= tolerance
        ok &= within
        print(f"{w['id']:>14} {w['rate']:>8.1f} {ticks:>8.0f} {expected:>9.1f} {ticks / expected:>6.3f} "
              f"{'yes' if within else 'NO':>10}")
    if extra:
        ratios = np.array([(after[w["id"]] - before[w["id"]]) / (w["rate"] * elapsed) for w in extra])
        inside = int((np.abs(ratios - 1.0) <= tolerance).sum())
        ok &= inside == len(extra)
        if heavy is not None:
            print(f"the big world {heavy['id']}: {ratios[-1]:.3f} of its rate")
        print(f"taught worlds: {inside}/{len(extra)} {within_label}; tick ratio min {ratios.min():.3f} "
              f"median {np.median(ratios):.3f} max {ratios.max():.3f} ({resets[0]} resets of cars at the goal)")
        for kind in ("arena", "mountain_car"):
            r = np.array([x for x, w in zip(ratios, extra) if w["kind"] == kind])
            if r.size:
                print(f"  {kind}: {int((np.abs(r - 1.0) <= tolerance).sum())}/{r.size} {within_label}, "
                      f"min {r.min():.3f} median {np.median(r):.3f}")
    lat = np.array([x for per in latencies for x in per]) * 1e3
    if lat.size:
        p50, p95, p99 = np.percentile(lat, [50, 95, 99])
        print(f"REST step: {lat.size} requests, {lat.size / elapsed:.1f} req/s; latency ms p50 {p50:.2f} "
              f"p95 {p95:.2f} p99 {p99:.2f} max {lat.max():.2f}")
    else:
        print("REST step: no request completed")
        ok = False
    for kind, w in worlds.items():
        per_s = np.array([c for c, (k, _) in zip(counts, live) if k == kind]) / elapsed
        gaps = [np.diff(a) for a, (k, _) in zip(arrivals, live) if k == kind and len(a) > 2]
        late = np.concatenate([g - np.median(g) for g in gaps] or [np.zeros(1)])  # beyond the usual period
        p50, p99 = np.percentile(late * 1e3, [50, 99])
        print(f"WebSocket {w['id']}: states per client per second min {per_s.min():.2f} mean {per_s.mean():.2f} "
              f"(ticks {w['rate']:.0f}/s); jitter ms p50 {p50:.1f} p99 {p99:.1f} max {late.max() * 1e3:.1f}")
    print(f"clock: {clock['threads']} threads; recent ticks late after their due time, ms p50 "
          f"{clock['late_ms']['p50']:.1f} p99 {clock['late_ms']['p99']:.1f} max {clock['late_ms']['max']:.1f}; "
          f"{clock['retried']} ticks found their world busy (retried), {clock['dropped']} dropped")
    print(f"errors: {errors.count}" + "".join(f"\n  {e}" for e in errors.first))
    return 0 if ok and errors.count == 0 else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="how long the load runs (default 30)")
    parser.add_argument("--clients", type=int, default=10, help="WebSocket tutors per real-time world (default 10)")
    parser.add_argument("--rest", type=int, default=5, help="REST scripted tutors (default 5)")
    parser.add_argument("--taught", type=int, default=0, help="taught real-time worlds added (default 0)")
    parser.add_argument("--tolerance", type=float, default=TOLERANCE, help="allowed tick ratio error (default 0.1)")
    parser.add_argument("--big", type=int, default=0, metavar="AGENTS",
                        help="add a real-time arena whose two learners hold AGENTS Context agents each (e.g. 10000)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="alex-load-") as tmp:
        proc, url = start_server(Path(tmp) / "alex.db", Path(tmp) / "server.log",
                                 max_worlds=max(16, 4 + args.rest + args.taught))
        try:
            code = asyncio.run(asyncio.wait_for(run(url, args.seconds, args.clients, args.rest, args.taught,
                                                    args.tolerance, args.big, proc.pid), timeout=args.seconds + 600))
        finally:
            stop_server(proc)
        if proc.returncode not in (0, -15):
            print(f"server exited with {proc.returncode}:\n{(Path(tmp) / 'server.log').read_text(errors='replace')}")
    return code


if __name__ == "__main__":
    sys.exit(main())
