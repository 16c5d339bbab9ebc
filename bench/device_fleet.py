"""ALEX's effectors as devices on a real broker: what the broker costs a decision, and how many rovers it carries.

Both parts on one Mosquitto (Debian's, started here on a loopback port), measured in one run:

1. **Round trip.** One rover of the arena, its two wheels two ``alex-device`` processes, driven in
   lock-step by the collector tutor (5 simulated minutes of demonstration, then autonomy): the time from
   the step's camera reading published to both wheels' decisions received, p50 and p99, beside the
   in-process cycle on the same readings (two ``Alex.step`` calls, learners with the same seeds), and
   the ratio.
2. **Many rovers.** ``--rovers`` rovers (default 100: 200 devices) at 4 decisions per second each, in
   real time: each rover a thread with its own arena, tutor and link, its wheels' device loops shared
   among ``--hosts`` processes (paho threads). The collector demonstrates for the first half, then
   the wheels drive. A decision not received within one period (0.25 s) is late (the wheel keeps its
   last command); the bench prints the share of late decisions, round trips under load, and how far
   behind its 4 Hz the slowest rover fell.

Run: ``python bench/device_fleet.py`` (about 4 minutes; ``--quick``: 10 rovers for 20 s).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import tempfile
import threading
import time
from pathlib import Path

from devices import mosquitto, processes
from devices.device import AlexDevice
from devices.link import Link
from devices.mosquitto import Mosquitto
from sim.arena import WHEELS, Arena
from sim.experiments import rover_devices
from sim.experiments.rover import LEARNER_PARAMS, STEPS_PER_MINUTE, make_learners
from sim.experiments.rover_devices import DeviceSession, percentiles_ms
from sim.tutors import CollectorTutor

PERIOD_S = Arena.STEP_S


def round_trip(broker: Mosquitto, folder: Path, minutes: float) -> dict:
    """Part 1: one rover, two device processes, lock-step as fast as it goes."""
    procs = rover_devices.spawn(broker.broker(), "rt", 0, folder)
    link = Link(broker.broker(), "rt", WHEELS, deadline=1.0).start()
    try:
        link.wait_online(check=lambda: processes.check_alive(procs))
        session = DeviceSession(0, "collector", link)
        readings = []
        demo = round(minutes * STEPS_PER_MINUTE)
        # The same readings for the in-process contender: record what the camera gave at each step.
        original = session._step

        def recording(command, trace):
            readings.append((dict(session.obs), command))
            return original(command, trace)

        session._step = recording  # type: ignore[method-assign]
        session.demonstrate(demo)
        session.autonomy(demo)
        broker_ms = percentiles_ms(link.round_trips)
        late = dict(link.late)
    finally:
        processes.stop(link, procs)
        link.close()
    learners = make_learners(0)
    times = []
    for obs, command in readings:
        t = time.perf_counter()
        for i, w in enumerate(WHEELS):
            learners[w].step(obs, None if command is None else command[i])
        times.append(time.perf_counter() - t)
    local_ms = percentiles_ms(times)
    return {"steps": len(readings), "broker_ms": broker_ms, "in_process_ms": local_ms, "late": late,
            "ratio_p50": round(broker_ms["p50"] / local_ms["p50"], 1),
            "ratio_p99": round(broker_ms["p99"] / local_ms["p99"], 1)}


def host(url: str, worlds: list[str], ready: mp.Event, stop: mp.Event) -> None:
    """A process holding the device loops of ``worlds`` (both wheels of each)."""
    from devices.topics import Broker

    broker = Broker.parse(url)
    devices = [AlexDevice(broker, w, wheel, params={**LEARNER_PARAMS, "seed": i}, agents_every_s=0,
                          status_every_s=30, client_id=f"{w}-{wheel}").start()
               for w in worlds for i, wheel in enumerate(WHEELS)]
    for d in devices:
        d.connected.wait(30)
    ready.set()
    stop.wait()
    for d in devices:
        d.close()


def drive(url: str, worlds: list[str], seconds: float, results: mp.Queue, go_at: float) -> None:
    """A process running the rovers of ``worlds`` in real time, one thread each."""
    from devices.topics import Broker

    broker = Broker.parse(url)
    out: dict = {}

    def rover(world: str, k: int) -> None:
        link = Link(broker, world, WHEELS, deadline=PERIOD_S, client_id=f"world-{world}").start()
        link.wait_online(60)
        arena, tutor = Arena(), CollectorTutor()
        obs, _ = arena.reset(seed=k)
        held = [0.0, 0.0]
        steps, behind = 0, 0.0
        start = go_at + (k % 40) * PERIOD_S / 40  # phases spread over the period, as independent rovers
        while (wait := start - time.time()) > 0:
            time.sleep(wait)
        while True:
            due = start + steps * PERIOD_S
            now = time.time()
            if now - start >= seconds:
                break
            if due > now:
                time.sleep(due - now)
            behind = max(behind, time.time() - due)
            command = tutor(obs) if time.time() - start < seconds / 2 else None
            got = link.decide({"camera": obs}, {w: None if command is None else command[i] for i, w in enumerate(WHEELS)})
            for i, w in enumerate(WHEELS):
                if got[w] is not None and got[w]["action"] is not None:
                    held[i] = float(got[w]["action"])
            obs, *_ = arena.step((held[0], held[1]))
            steps += 1
        out[world] = {"steps": steps, "late": sum(link.late.values()), "round_trips": link.round_trips,
                      "behind_s": behind, "boxes": arena.boxes}
        link.close()

    threads = [threading.Thread(target=rover, args=(w, int(w.split("-")[1]))) for w in worlds]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    results.put(out)


def many(broker: Mosquitto, rovers: int, hosts: int, drivers: int, seconds: float, lead_s: float = 10.0) -> dict:
    """Part 2: ``rovers`` rovers at 4 Hz, their 2 x ``rovers`` devices over ``hosts`` processes (all
    start ``lead_s`` after the devices are up, once every rover's link has connected)."""
    ctx = mp.get_context("spawn")
    worlds = [f"fleet-{k}" for k in range(rovers)]
    stop = ctx.Event()
    readies, hosting = [], []
    for h in range(hosts):
        ready = ctx.Event()
        p = ctx.Process(target=host, args=(broker.url(), worlds[h::hosts], ready, stop))
        p.start()
        readies.append(ready)
        hosting.append(p)
    for r in readies:
        if not r.wait(120):
            raise RuntimeError("a device host did not connect within 120 s")
    results: mp.Queue = ctx.Queue()
    go_at = time.time() + lead_s  # every driver connects its links first
    drivers_p = [ctx.Process(target=drive, args=(broker.url(), worlds[d::drivers], seconds, results, go_at))
                 for d in range(drivers)]
    for p in drivers_p:
        p.start()
    out: dict = {}
    for _ in drivers_p:
        out.update(results.get(timeout=seconds + 180))
    for p in drivers_p:
        p.join(30)
    stop.set()
    for p in hosting:
        p.join(60)
    steps = sum(r["steps"] for r in out.values())
    late = sum(r["late"] for r in out.values())
    trips = [t for r in out.values() for t in r["round_trips"]]
    return {"rovers": rovers, "devices": 2 * rovers, "hosts": hosts, "seconds": seconds, "steps": steps,
            "decisions": 2 * steps, "late": late, "late_share": round(late / max(1, 2 * steps), 5),
            "rate_per_rover_hz": round(steps / rovers / seconds, 2),
            "fewest_steps": min(r["steps"] for r in out.values()), "rovers_done": len(out),
            "round_trip_ms": percentiles_ms(trips),
            "slowest_rover_behind_s": round(max(r["behind_s"] for r in out.values()), 3),
            "boxes": sum(r["boxes"] for r in out.values())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rovers", type=int, default=100)
    ap.add_argument("--hosts", type=int, default=2, help="processes sharing the device loops")
    ap.add_argument("--drivers", type=int, default=2, help="processes running the rovers (threads)")
    ap.add_argument("--seconds", type=float, default=120.0, help="real time the fleet runs")
    ap.add_argument("--minutes", type=float, default=5.0, help="part 1: simulated minutes of demonstration")
    ap.add_argument("--quick", action="store_true", help="10 rovers for 20 s, 1 simulated minute")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.quick:
        args.rovers, args.seconds, args.minutes = 10, 20.0, 1.0
    if not mosquitto.available():
        raise SystemExit("bench/device_fleet.py needs Debian's mosquitto (apt-get install mosquitto)")
    with tempfile.TemporaryDirectory() as folder, Mosquitto(Path(folder) / "broker") as broker:
        rt = round_trip(broker, Path(folder), args.minutes)
        fleet = many(broker, args.rovers, args.hosts, args.drivers, args.seconds)
    if args.json:
        print(json.dumps({"round_trip": rt, "fleet": fleet}))
        return
    print(f"1. round trip, one rover ({rt['steps']} lock-step decisions of both wheels, devices in 2 processes)")
    print(f"   through the broker   p50 {rt['broker_ms']['p50']:.3f} ms   p99 {rt['broker_ms']['p99']:.3f} ms"
          f"   (late {rt['late']})")
    print(f"   in process           p50 {rt['in_process_ms']['p50']:.3f} ms   p99 {rt['in_process_ms']['p99']:.3f} ms")
    print(f"   ratio                p50 {rt['ratio_p50']}x   p99 {rt['ratio_p99']}x")
    f = fleet
    print(f"2. {f['rovers']} rovers, {f['devices']} devices in {f['hosts']} processes, {f['seconds']:g} s at 4 Hz each")
    print(f"   decisions {f['decisions']}   late {f['late']} ({100 * f['late_share']:.2f}%)   "
          f"rate {f['rate_per_rover_hz']} Hz per rover   slowest rover behind by {f['slowest_rover_behind_s']} s")
    print(f"   round trip under load p50 {f['round_trip_ms']['p50']} ms   p99 {f['round_trip_ms']['p99']} ms"
          f"   boxes {f['boxes']}")


if __name__ == "__main__":
    main()
