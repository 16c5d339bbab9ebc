"""What a request may cost the server: a body bounded by its route (a snapshot's PUT alone takes
megabytes) and read off the event loop when large, exports one at a time and an episode at a time, close
frames that fit, domains that stay finite, and live messages bounded per client address too."""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from pathlib import Path
from typing import Any

import httpx
import pytest
import websockets
from websockets.sync.client import connect as ws_connect

import app.api.routes.learners
import app.api.security
from app.api.security import CLOSE_REASON_BYTES, SMALL_BODY_BYTES

from .support import create, everything, make_app, serve
from .support import teach_mountain_car as teach
from .test_live import real_server

JSON = {"content-type": "application/json"}


def test_a_body_past_its_routes_bound_is_a_413_before_it_is_read(tmp_path: Path) -> None:
    """An 8 MiB body to ``POST /api/worlds`` was parsed and walked on the event loop for seconds before its
    422: every route but a snapshot's PUT takes at most :data:`SMALL_BODY_BYTES`, refused unread."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        before = everything(client, wid)
        pad = b'{"kind": "mountain_car", "pad": [' + b"1.0, " * (SMALL_BODY_BYTES // 5) + b'1e100]}'
        r = client.post("/api/worlds", content=pad, headers=JSON)
        assert r.status_code == 413 and str(SMALL_BODY_BYTES) in r.json()["detail"], r.text
        r = client.post(f"/api/worlds/{wid}/step", content=pad, headers=JSON)
        assert r.status_code == 413
        assert everything(client, wid) == before and len(client.get("/api/worlds").json()) == 1
        # A snapshot's PUT takes far more: one of a megabyte (spaces are JSON) is read and used.
        snapshot = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
        big = json.dumps(snapshot).encode()[:-1] + b" " * (1 << 20) + b"}"
        assert client.put(f"/api/worlds/{wid}/learners/motor/snapshot", content=big, headers=JSON).status_code == 200


def test_a_large_body_is_read_and_parsed_off_the_event_loop(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A big legal snapshot (8 MB) held up health and every stream while it was parsed: its finite check and
    its parse run in worker threads, where no event loop runs."""
    where: list[str] = []

    def on_a_loop() -> bool:
        try:
            asyncio.get_running_loop()
        except RuntimeError:
            return False
        return True

    def watched(name: str, real: Any) -> Any:
        def call(body: bytes) -> Any:
            if len(body) > app.api.security.OFF_LOOP_BYTES:  # a small body is read where it is, at once
                where.append(f"{name} {'on the loop' if on_a_loop() else 'in a thread'}")
            return real(body)
        return call

    monkeypatch.setattr(app.api.security, "_non_finite", watched("check", app.api.security._non_finite))
    monkeypatch.setattr(app.api.routes.learners, "read_json_object",
                        watched("parse", app.api.routes.learners.read_json_object))
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        snapshot = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
        big = json.dumps(snapshot).encode()[:-1] + b" " * (1 << 20) + b"}"
        assert client.put(f"/api/worlds/{wid}/learners/motor/snapshot", content=big, headers=JSON).status_code == 200
    assert where == ["check in a thread", "parse in a thread"], where


def test_exports_run_one_at_a_time_and_health_answers_meanwhile(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """40 exports at once held every thread of the server, health timed out for a minute: one runs at a time,
    in a thread of its own, and the others are told to come back (503 with Retry-After)."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        owner = client.app.state.registry.get(wid)
        writing, go_on = threading.Event(), threading.Event()
        real = type(owner).export_dataset

        def slow(self: Any, dataset_id: str, directory: str | None = None) -> Any:
            writing.set()
            assert go_on.wait(30)
            return real(self, dataset_id, directory)

        monkeypatch.setattr(type(owner), "export_dataset", slow)
        first: list[httpx.Response] = []
        t = threading.Thread(target=lambda: first.append(
            client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v0"})))
        t.start()
        try:
            assert writing.wait(30)
            second = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v1"})
            assert second.status_code == 503 and "one at a time" in second.json()["detail"], second.text
            assert int(second.headers["retry-after"]) > 0
            assert client.get("/api/health").json() == {"status": "ok"}
            assert client.get(f"/api/worlds/{wid}").status_code == 200
        finally:
            go_on.set()
            t.join(60)
        assert first[0].status_code == 201, first[0].text
        # Over, the next one is written.
        assert client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/car-v1"}).status_code == 201


def test_an_export_reads_the_record_an_episode_at_a_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One export of a 200k-step world raised the server's memory by 240 MB: the whole record decoded at once.
    Now the first episode is written before the record's later episodes are read."""
    import minari

    from app.store import Store

    with serve(tmp_path) as client:
        wid = create(client, "pendulum")["id"]  # no time limit: 3,000 steps an episode
        for _ in range(3):
            for _ in range(3):
                client.post(f"/api/worlds/{wid}/step", json={"steps": 1000, "tutor": {"torque": 1.0}})
            client.post(f"/api/worlds/{wid}/reset")
        read = [0]
        records = Store.records

        def counted(self: Any, *args: Any, **kwargs: Any) -> Any:
            for r in records(self, *args, **kwargs):
                read[0] += 1
                yield r

        at_first_write: list[int] = []
        create_dataset = minari.create_dataset_from_buffers

        def written(*args: Any, **kwargs: Any) -> Any:
            at_first_write.append(read[0])
            return create_dataset(*args, **kwargs)

        monkeypatch.setattr(Store, "records", counted)
        monkeypatch.setattr(minari, "create_dataset_from_buffers", written)
        r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/long-v0"})
        assert r.status_code == 201 and r.json()["episodes"] == 3 and r.json()["steps"] == 9000, r.text
    assert at_first_write and at_first_write[0] <= 3000 + 2000, at_first_write  # one episode and a chunk, not 9,000


def test_a_close_that_names_a_long_id_fits_its_frame(tmp_path: Path) -> None:
    """A view or world id of 200 characters made the close reason longer than WebSocket's 123 bytes: the close
    failed (1006) with a stack trace for every connection. The reason is cut to fit."""
    application = make_app(tmp_path)
    with real_server(application) as port:
        for path in ("views/" + "v" * 200, "worlds/" + "字" * 70):
            with ws_connect(f"ws://127.0.0.1:{port}/api/{path}/live") as ws:
                with pytest.raises(websockets.ConnectionClosed) as closed:
                    ws.recv(timeout=10)
            rcvd = closed.value.rcvd
            assert rcvd is not None and rcvd.code == 4404, closed.value
            assert len(rcvd.reason.encode()) <= CLOSE_REASON_BYTES and rcvd.reason.endswith("...")


def test_a_snapshot_whose_domains_reach_past_the_doubles_is_a_422(tmp_path: Path) -> None:
    """Signal domains of +-1e308 loaded, then every policy map of the learner was a 500, and the learner was
    saved so. A width that is not finite is refused, naming it; nothing changes."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        teach(client, wid, 20)
        url = f"/api/worlds/{wid}/learners/motor"
        before = everything(client, wid)
        snapshot = client.get(f"{url}/snapshot").json()
        snapshot["signals"]["low"] = [-1e308, -1e308]
        snapshot["signals"]["high"] = [1e308, 1e308]
        r = client.put(f"{url}/snapshot", json=snapshot)
        assert r.status_code == 422 and "wider than a double" in r.json()["detail"], r.text
        assert everything(client, wid) == before
        policy = client.get(f"{url}/policy", params={"x": "position", "y": "velocity", "nx": 5, "ny": 5})
        assert policy.status_code == 200


def closed_by_server(ws: Any, seconds: float = 20) -> tuple[int | None, str]:
    """Read ``ws`` until the server closes it: its code and reason (``None`` if it did not, within ``seconds``)."""
    try:
        while True:
            ws.recv(timeout=seconds)
    except websockets.ConnectionClosed as e:
        return (e.rcvd.code, e.rcvd.reason) if e.rcvd else (None, "")
    except TimeoutError:
        return None, "not closed"


def test_the_views_socket_and_one_address_are_bounded_like_a_live_connection(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The views socket read whatever came (130,170 messages in 10 s from 3 connections); and 200 connections
    of one address, each under its own limit, took 18,000 messages a second. Both are bounded now: a
    connection past its own budget, or past its address's (over all its connections), is closed, 1008."""
    from app.ownership.views import Views

    application = make_app(tmp_path)
    with real_server(application) as port:
        views = application.state.views = Views()
        view = views.open()
        views.show(view, "car-1")
        with ws_connect(f"ws://127.0.0.1:{port}/api/views/{view}/live") as ws:
            assert json.loads(ws.recv(timeout=10)) == {"world": "car-1"}
            with contextlib.suppress(websockets.ConnectionClosed):  # closed while it sends
                for _ in range(300):  # past a burst of 200, sent at once
                    ws.send("x")
            code, reason = closed_by_server(ws)
        assert code == 1008 and "messages a second" in reason, (code, reason)
        monkeypatch.setattr("app.api.routes.live.ADDRESS_MESSAGES_PER_S", 1)
        monkeypatch.setattr("app.api.routes.live.ADDRESS_BURST", 50)
        application.state.senders = None  # made anew with the bounds above
        wid = httpx.post(f"http://127.0.0.1:{port}/api/worlds", json={"kind": "mountain_car"}).json()["id"]
        sockets = [ws_connect(f"ws://127.0.0.1:{port}/api/worlds/{wid}/live") for _ in range(3)]
        try:
            for ws in sockets:
                ws.recv(timeout=10)
            for ws in sockets:  # 30 each: within a connection's own budget, past the address's 50 together
                with contextlib.suppress(websockets.ConnectionClosed):
                    for _ in range(30):
                        ws.send(json.dumps({"tutor": None}))
            codes = [closed_by_server(ws) for ws in sockets[1:]]  # the second past it at its 21st, the third at once
        finally:
            for ws in sockets:
                ws.close()
    assert [code for code, _ in codes] == [1008, 1008] and all("over its connections" in r for _, r in codes), codes
