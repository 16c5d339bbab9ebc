"""The clock that steps every real-time world: a busy world holds up no other, a removed one is ticked no
more, scripted work gives way while the clock is late, and ``GET /api/clock`` tells how it keeps up."""

from __future__ import annotations

import threading
import time

import pytest
from functools import partial
from pathlib import Path

from app.ownership import clock as clock_module
from app.ownership.clock import Clock
from tests.net import wait_until

from .support import create, serve

_until = partial(wait_until, timeout=10.0)


def test_a_busy_world_holds_up_no_other() -> None:
    clock = Clock(manual=True)
    busy = threading.Event()
    counts = {"free": 0, "busy": 0}

    def free() -> bool:
        counts["free"] += 1
        return True

    def blocked() -> bool:
        if busy.is_set():
            return False  # its lock is held by a long command: the clock comes back, it does not wait
        counts["busy"] += 1
        return True

    busy.set()
    clock.add("free", free, lambda: 0.01)
    clock.add("busy", blocked, lambda: 0.01)
    clock.advance(0.295)
    assert counts == {"free": 30, "busy": 0} and clock.retried > 0
    busy.clear()  # the command ends: its world is ticked again
    clock.advance(0.05)
    assert counts["busy"] >= 5 and counts["free"] == 35


def test_a_removed_world_is_ticked_no_more() -> None:
    clock = Clock(manual=True)
    ticks: list[float] = []
    clock.add("w", lambda: ticks.append(clock.now()) or True, lambda: 0.005)
    clock.advance(0.0225)
    assert ticks == [0.0, 0.005, 0.01, 0.015, 0.02]  # each at its time: the clock's own
    clock.remove("w")
    clock.advance(0.2)
    assert len(ticks) == 5


def test_a_manual_clock_moves_only_when_advanced() -> None:
    clock = Clock(manual=True)
    order: list[str] = []
    clock.add("slow", lambda: order.append("slow") or True, lambda: 0.1)
    clock.add("fast", lambda: order.append("fast") or True, lambda: 0.04)
    assert clock.now() == 0.0 and order == []  # nothing runs by itself
    clock.advance(0.1)
    assert order == ["slow", "fast", "fast", "fast", "slow"] and clock.now() == 0.1
    with pytest.raises(ValueError, match="back"):
        clock.advance(-1.0)
    with pytest.raises(RuntimeError, match="manual"):
        Clock().advance(1.0)


def test_scripted_work_gives_way_while_the_clock_is_late(monkeypatch) -> None:
    clock = Clock(threads=1)
    clock._workers = [threading.current_thread()]  # as if running; no tick to reset its lateness meanwhile
    monkeypatch.setattr(clock_module, "GIVE_WAY_S", 0.2)
    clock.late = 1.0  # its last tick ran a second late
    t0 = time.monotonic()
    clock.give_way()
    assert 0.19 <= time.monotonic() - t0  # waited, up to its bound
    threading.Timer(0.05, lambda: setattr(clock, "late", 0.0)).start()  # the clock catches up meanwhile
    t0 = time.monotonic()
    clock.give_way()
    assert time.monotonic() - t0 < 0.19  # it went on as soon as the clock was on time
    clock.late = 0.0
    clock._workers = []
    clock.give_way()  # and a clock that is not running never holds anyone up


def test_the_clock_route_counts_each_real_time_worlds_ticks(tmp_path: Path) -> None:
    with serve(tmp_path) as client:
        car = create(client, "mountain_car", realtime=True)["id"]
        create(client, "arena")  # stepped by hand: not the clock's
        first = client.get("/api/clock").json()
        assert set(first["ticks"]) == {car} and first["threads"] == clock_module.THREADS
        assert _until(lambda: client.get("/api/clock").json()["ticks"][car] >= first["ticks"][car] + 10)
        client.put(f"/api/worlds/{car}/paused", json={"paused": True})
        # A paused world is still ticked (it is served, it does nothing): its decisions stop, not its ticks.
        step = client.get(f"/api/worlds/{car}").json()["step"]
        at = client.get("/api/clock").json()["ticks"][car]
        assert _until(lambda: client.get("/api/clock").json()["ticks"][car] >= at + 5)
        assert client.get(f"/api/worlds/{car}").json()["step"] == step
        late = client.get("/api/clock").json()["late_ms"]
        assert set(late) == {"p50", "p99", "max"} and 0 <= late["p50"] <= late["p99"] <= late["max"]
