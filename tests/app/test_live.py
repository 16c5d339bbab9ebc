"""The live WebSocket (``WS /api/worlds/{id}/live``): pushed states, and the live tutor of a real-time world.

A real-time Mountain Car runs at 50 decisions per second here, on a manual clock (:class:`Clock`, ``manual=True``):
nothing ticks unless the test advances it, so 0.1 s is exactly 5 ticks, and the live tutor's ages (how long ago
an input came, how long the hands have been off) are the clock's time too. A message sent is taken before the clock
moves on (:func:`sync`). Which tutor action each tick took is read back from the record
(``GET .../demonstrations``), each tick's ``step`` telling it apart from the others. Every wait on the server
(an answer, a close) is bounded.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
import websockets
from websockets.sync.client import connect as ws_connect
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

import app.ownership.tutoring
from app.ownership.clock import Clock

from tests.net import wait_until

from .support import create, make_app, pushed, receive, record, serve, step, sync

#: tests.net's poller, with 10 s for what waits on a flush or a redraw
_until = partial(wait_until, timeout=10.0)

RATE = 50.0
#: One tick of the real-time Mountain Car.
TICK = 1.0 / RATE


@pytest.fixture
def clock() -> Clock:
    """What steps the server's real-time worlds: only :meth:`Clock.advance`, called by the test."""
    return Clock(manual=True)


@pytest.fixture
def client(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, clock: Clock):
    # :func:`sync` waits for the answer to a bad message: here every one is answered, not one a second.
    monkeypatch.setattr("app.api.routes.live.TELL_EVERY_S", 0.0)
    with serve(tmp_path, clock, rates={"mountain_car": RATE, "arena": 4.0}) as c:
        yield c


def realtime_world(client: TestClient, clock: Clock, mode: str | None = None) -> str:
    """A new real-time Mountain Car (in ``mode``), the clock half a tick past its first tick: from then on
    advancing it ``n * TICK`` runs exactly ``n`` of its ticks, and what a page sends in between is taken half a
    tick before the next one (no age the live tutor compares falls on one of its bounds)."""
    wid = create(client, "mountain_car", realtime=True)["id"]
    if mode is not None:
        assert client.put(f"/api/worlds/{wid}/mode", json={"mode": mode}).status_code == 200
    clock.advance(TICK / 2)
    return wid


def live(client: TestClient, world_id: str):
    return client.websocket_connect(f"/api/worlds/{world_id}/live")


def current_step(client: TestClient, world_id: str) -> int:
    return client.get(f"/api/worlds/{world_id}").json()["step"]


def tutors_between(client: TestClient, world_id: str, first: int, end: int) -> list[Any]:
    """The motor tutor of every tick whose step is in [first, end)."""
    return [s["tutor"]["motor"] for s in record(client, world_id) if first <= s["step"] < end]


def hold(ws: Any, message: dict[str, Any], seconds: float, clock: Clock) -> None:
    """Send ``message`` every 0.1 s of ``clock`` for ``seconds`` (a live tutor holding the controls), each one
    taken before the clock moves on."""
    for _ in range(round(seconds / 0.1)):
        ws.send_json(message)
        sync(ws)
        clock.advance(0.1)


def test_an_unknown_world_closes_with_4404(client: TestClient) -> None:
    with pytest.raises(WebSocketDisconnect) as closed:
        with live(client, "no-such-world") as ws:
            ws.receive_json()
    assert closed.value.code == 4404


def test_the_state_is_pushed_on_connect_and_after_each_step(client: TestClient) -> None:
    """The pushed state is the REST one with the world's drawing (live connections draw the world)."""
    wid = create(client, "mountain_car")["id"]
    with live(client, wid) as ws:
        assert [d["shape"] for d in ws.receive_json()["drawing"]] == ["polygon", "circle", "circle"]  # body, wheels

    with live(client, wid) as ws:
        assert pushed(ws) == client.get(f"/api/worlds/{wid}").json()
        after = step(client, wid, {"motor": 1})
        assert pushed(ws) == after and after["step"] == 1
        after = step(client, wid, steps=3)
        assert pushed(ws) == after and after["step"] == 4
        after = client.post(f"/api/worlds/{wid}/reset").json()
        assert pushed(ws) == after and after["position"] == -0.5
    # a connection that comes later gets the state now
    with live(client, wid) as ws:
        assert pushed(ws) == client.get(f"/api/worlds/{wid}").json()


def test_a_real_time_world_pushes_every_tick(client: TestClient, clock: Clock) -> None:
    wid = realtime_world(client, clock, "autonomy")  # it runs without a tutor
    with live(client, wid) as ws:
        first = receive(ws)["step"]  # (subscribed from here)
        steps = []
        for _ in range(10):  # a tick at a time: the mailbox keeps only the latest state
            clock.advance(TICK)
            steps.append(receive(ws)["step"])
    assert steps == list(range(first + 1, first + 11)), (first, steps)


def test_the_live_tutor_teaches_while_it_holds_a_control_then_the_world_waits(client: TestClient,
                                                                              clock: Clock) -> None:
    """In demonstration, hands off is no demonstration: the world stops, it is neither taught "at rest"
    nor driven by ALEX, and its state says it waits."""
    wid = realtime_world(client, clock)
    with live(client, wid) as ws:
        clock.advance(0.3)
        idle = client.get(f"/api/worlds/{wid}").json()
        assert idle["waiting"] and idle["step"] == 0 and idle["tutor"] is None  # nobody came yet
        ws.send_json({"tutor": {"motor": 1}, "source": "keyboard"})
        sync(ws)
        start = current_step(client, wid)
        hold(ws, {"tutor": {"motor": 1}}, 0.6, clock)  # held for longer than IDLE_AFTER_S: it does not time out
        held = current_step(client, wid)
        ws.send_json({"tutor": None})  # the hands leave the controls
        sync(ws)
        clock.advance(0.4)
        let_go = client.get(f"/api/worlds/{wid}").json()
        clock.advance(0.4)
        end = current_step(client, wid)

    during = tutors_between(client, wid, start, held)
    assert held - start == 30 and during == [1] * 30, (start, held, during)  # every tick of the 0.6 s
    assert all(s["applied"]["motor"] == 1 for s in record(client, wid) if start <= s["step"] < held)
    # stopped at once, and stays stopped
    assert let_go["waiting"] and let_go["step"] == held and end == held, (let_go, held, end)
    assert let_go["tutor"]["by"].startswith("page-") and not let_go["tutor"]["holding"]
    assert [s for s in record(client, wid) if s["step"] >= held] == []  # nothing idle was recorded


def test_a_silent_page_is_hands_off_after_IDLE_AFTER_S(client: TestClient, clock: Clock) -> None:
    """A page that stops sending (its tab hidden, its network gone) does not hold a control for ever."""
    wid = realtime_world(client, clock, "autonomy")
    with live(client, wid) as ws:
        ws.send_json({"tutor": {"motor": 1}})
        sync(ws)
        start = current_step(client, wid)
        clock.advance(app.ownership.tutoring.IDLE_AFTER_S + 0.6)
        end = current_step(client, wid)
    after = tutors_between(client, wid, start, end)
    # held by every tick within IDLE_AFTER_S of the input (half a tick to 24.5 ticks old), idle from then on
    still = round(app.ownership.tutoring.IDLE_AFTER_S * RATE)
    assert end - start == still + 30 and after == [1] * still + [None] * 30, after


def test_a_held_control_at_rest_is_an_action_and_hands_off_is_idle(client: TestClient, clock: Clock) -> None:
    """The car's *neutral* held is taught in autonomy too (a correction); only hands off lets ALEX act."""
    wid = realtime_world(client, clock)
    with live(client, wid) as ws:
        phases = {}
        for mode, message in (("autonomy", {"motor": 0}), ("autonomy", {"motor": -1}), ("autonomy", None),
                              ("autonomy", {"motor": None}), ("demonstration", {"motor": 0})):
            assert client.put(f"/api/worlds/{wid}/mode", json={"mode": mode}).status_code == 200
            ws.send_json({"tutor": message})
            sync(ws)
            first = current_step(client, wid)
            hold(ws, {"tutor": message}, 0.3, clock)
            phases[mode, json.dumps(message)] = (first, current_step(client, wid))
    expected = {("autonomy", '{"motor": 0}'): 0,  # neutral held: a correction
                ("autonomy", '{"motor": -1}'): -1,
                ("autonomy", "null"): None,  # hands off: idle, the learner acts
                ("autonomy", '{"motor": null}'): None,  # no control held is hands off
                ("demonstration", '{"motor": 0}'): 0}  # neutral shown
    for phase, (first, end) in phases.items():
        tutors = tutors_between(client, wid, first, end)
        assert end - first == 15 and tutors == [expected[phase]] * 15, (phase, first, end, tutors)


def both_hold(first: Any, second: Any, clock: Clock) -> None:
    """Two pages holding opposite keys at once, for 0.4 s of ``clock``: the first right, the second left."""
    for _ in range(4):
        first.send_json({"tutor": {"motor": 1}})
        second.send_json({"tutor": {"motor": -1}})
        sync(first)
        sync(second)
        clock.advance(0.1)


def test_one_tutor_per_world_the_other_page_is_told_and_can_take_over(client: TestClient, clock: Clock) -> None:
    wid = realtime_world(client, clock)
    with live(client, wid) as first, live(client, wid) as second:
        me, other = receive(first)["you"], receive(second)["you"]
        assert me != other
        first.send_json({"tutor": {"motor": 1}, "source": "keyboard"})
        sync(first)
        # The second page's opposite keys are not used, and it is told so.
        second.send_json({"tutor": {"motor": -1}})
        while "ignored" not in (answer := receive(second)):
            pass
        assert me in answer["ignored"] and "take" in answer["ignored"]
        start = current_step(client, wid)
        both_hold(first, second, clock)
        held = current_step(client, wid)
        state = client.get(f"/api/worlds/{wid}").json()
        assert state["tutor"] == {"by": me, "source": "keyboard", "holding": True, "reaction_ms": None,
                                  "reaction_set": False}  # (it says no frame it drew: nothing to pair)
        # Taking over: from now on the second page tutors, the first is not used.
        second.send_json({"tutor": {"motor": -1}, "take": True, "source": "pads"})
        sync(second)
        taken = current_step(client, wid)
        both_hold(first, second, clock)
        end = current_step(client, wid)
        assert client.get(f"/api/worlds/{wid}").json()["tutor"]["by"] == other
    assert held - start == 20 and tutors_between(client, wid, start, held) == [1] * 20
    assert end - taken == 20 and tutors_between(client, wid, taken, end) == [-1] * 20
    assert client.get(f"/api/worlds/{wid}").json()["tutor"] is None  # both gone: the controls are free


def test_the_controls_are_free_after_the_tutor_lets_go_for_a_while(client: TestClient, clock: Clock,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(app.ownership.tutoring, "RELEASE_AFTER_S", 0.8)
    wid = realtime_world(client, clock)
    with live(client, wid) as first, live(client, wid) as second:
        me, other = receive(first)["you"], receive(second)["you"]
        first.send_json({"tutor": {"motor": 1}})
        sync(first)
        first.send_json({"tutor": None})
        sync(first)
        assert client.get(f"/api/worlds/{wid}").json()["tutor"] is not None  # hands off, but still its tutor
        second.send_json({"tutor": {"motor": -1}})
        while "ignored" not in receive(second):
            pass
        clock.advance(0.78)  # hands off for less than RELEASE_AFTER_S: still its tutor
        assert client.get(f"/api/worlds/{wid}").json()["tutor"]["by"] == me
        clock.advance(0.04)  # and for longer
        assert client.get(f"/api/worlds/{wid}").json()["tutor"] is None
        second.send_json({"tutor": {"motor": -1}})
        sync(second)
        assert client.get(f"/api/worlds/{wid}").json()["tutor"] == {"by": other, "source": None, "holding": True,
                                                                    "reaction_ms": None, "reaction_set": False}


def test_a_bad_message_is_answered_and_the_connection_stays(client: TestClient) -> None:
    wid = create(client, "mountain_car")["id"]
    with live(client, wid) as ws:
        ws.receive_json()
        for message, names in (({"tutor": {"motor": 5}}, "motor"), ({"tutor": {"motor": "left"}}, "motor"),
                               ({"tutor": {"wheel": 1}}, "wheel"), ({"steer": 1}, "steer"), ({"tutor": 3}, "tutor"),
                               ([1, 2], "message")):
            ws.send_json(message)
            answer = ws.receive_json()
            assert set(answer) == {"error"} and names in answer["error"], (message, answer)
        ws.send_text('{"tutor": {"motor": NaN}}')
        answer = ws.receive_json()
        assert set(answer) == {"error"} and "motor" in answer["error"], answer
        # still open, still pushing
        after = step(client, wid, {"motor": -1})
        assert pushed(ws) == after


def test_a_bad_message_leaves_the_live_input_alone(client: TestClient, clock: Clock) -> None:
    wid = realtime_world(client, clock)
    with live(client, wid) as ws:
        ws.send_json({"tutor": {"motor": -1}})
        sync(ws)  # a bad message itself
        first = current_step(client, wid)
        for _ in range(3):  # only bad messages now, every 0.1 s, for less than IDLE_AFTER_S
            ws.send_json({"tutor": {"motor": 7}})
            while "error" not in (answer := receive(ws)):
                pass  # (states pushed meanwhile)
            assert "motor" in answer["error"], answer  # taken, and refused
            clock.advance(0.1)
        end = current_step(client, wid)
    tutors = tutors_between(client, wid, first, end)
    assert end - first == 15 and tutors == [-1] * 15, tutors


def test_a_disconnect_makes_the_tutor_idle(client: TestClient, clock: Clock,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(app.ownership.tutoring, "IDLE_AFTER_S", 60.0)  # so that only the disconnect can make it idle
    wid = realtime_world(client, clock, "autonomy")  # idle: the learner acts, and is recorded
    with live(client, wid) as ws:
        ws.send_json({"tutor": {"motor": 1}})
        sync(ws)
        first = current_step(client, wid)
        clock.advance(0.2)
        held = current_step(client, wid)
    # Leaving the block waits for the server's handler to end: it has seen the connection close.
    gone = current_step(client, wid)
    clock.advance(0.4)
    end = current_step(client, wid)
    during = tutors_between(client, wid, first, held)
    assert held - first == 10 and during == [1] * 10, during
    after = tutors_between(client, wid, gone, end)
    assert gone == held and end - gone == 20 and after == [None] * 20, (held, gone, after)
    assert client.get(f"/api/worlds/{wid}").json()["tutor"] is None


def test_a_real_client_sees_why_it_was_closed(tmp_path: Path) -> None:
    """Over a real socket (uvicorn on 127.0.0.1, a ``websockets`` client): the refusals are close codes with
    a reason, not a failed handshake (which a browser cannot tell apart from a server that is down)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(make_app(tmp_path, token="s3cret"), log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()

    async def close_of(url: str) -> tuple[int | None, str]:
        async with websockets.connect(f"ws://127.0.0.1:{port}{url}", open_timeout=5) as ws:
            try:
                await asyncio.wait_for(ws.recv(), 5)
            except websockets.ConnectionClosed as closed:
                return closed.rcvd.code if closed.rcvd else None, closed.rcvd.reason if closed.rcvd else ""
        return None, "not closed"

    async def first_state(url: str) -> dict[str, Any]:
        async with websockets.connect(f"ws://127.0.0.1:{port}{url}", open_timeout=5) as ws:
            return json.loads(await asyncio.wait_for(ws.recv(), 5))

    try:
        started = wait_until(lambda: server.started or not thread.is_alive(), timeout=10)
        assert started and server.started, "uvicorn did not start"
        code, reason = asyncio.run(close_of("/api/worlds/none/live"))
        assert code == 4401 and "token" in reason
        code, reason = asyncio.run(close_of("/api/worlds/none/live?token=s3cret"))
        assert code == 4404 and "none" in reason
        r = httpx.post(f"http://127.0.0.1:{port}/api/worlds", json={"kind": "mountain_car"},
                       headers={"Authorization": "Bearer s3cret"}, timeout=10)
        assert r.status_code == 201, r.text
        wid = r.json()["id"]
        assert asyncio.run(first_state(f"/api/worlds/{wid}/live?token=s3cret"))["id"] == wid
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
    assert not thread.is_alive()


def test_a_full_world_drops_the_connection_that_read_least_recently(client: TestClient) -> None:
    """64 clients that connect and never read used to lock every other one out of the world (1013 "already has
    64 live connections"); now the newcomer gets in and the stalest of them is dropped."""
    from contextlib import ExitStack

    wid = create(client, "mountain_car")["id"]
    owner = client.app.state.registry.get(wid)
    with ExitStack() as idle:
        sockets = [idle.enter_context(live(client, wid)) for _ in range(owner.MAX_SUBSCRIBERS)]
        assert _until(lambda: len(owner.mailboxes) == owner.MAX_SUBSCRIBERS)
        subs = sorted(owner.mailboxes.members(), key=lambda s: s.delivered_at)
        for sub in subs[1:]:
            sub.delivered()  # every one but the first took a state since
        stalest = subs[0]
        with live(client, wid) as newcomer:
            assert newcomer.receive_json()["id"] == wid
            assert stalest not in owner.mailboxes and len(owner.mailboxes) == owner.MAX_SUBSCRIBERS
            assert _until(lambda: any(_closed_with(ws) == 1013 for ws in sockets))


def _closed_with(ws: Any) -> int | None:
    """The close code among what the server has sent a test socket so far, without waiting (``None``: open)."""
    import anyio

    while True:
        try:
            message = ws.portal.call(ws._send_rx.receive_nowait)  # the test session's queue from the server
        except anyio.WouldBlock:
            return None
        if message["type"] == "websocket.close":
            return message["code"]


@contextmanager
def real_server(application: Any) -> Iterator[int]:
    """``application`` served by uvicorn on 127.0.0.1 (a free port) in a thread; yields the port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    server = uvicorn.Server(uvicorn.Config(application, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        assert _until(lambda: server.started or not thread.is_alive()) and server.started, "uvicorn did not start"
        yield sock.getsockname()[1]
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
    assert not thread.is_alive()


FLOOD = 100_000  # valid live messages (about 3.5 MB), written at once


def frames(text: str, n: int) -> bytes:
    """``n`` copies of a client's WebSocket text frame holding ``text`` (short: under 126 bytes; masked, as a
    client's must be, with a zero key, so the payload reads as it is)."""
    data = text.encode()
    assert len(data) < 126
    return (bytes([0x81, 0x80 | len(data)]) + b"\0\0\0\0" + data) * n


def flood_beside_a_watched_stream(port: int, flooded: str, watched: str) -> tuple[list[int], int | None, str]:
    """Writes :data:`FLOOD` valid messages at once on ``flooded``'s live socket, then an invalid one, while
    another connection reads ``watched``'s stream; returns the watched states' steps from the flood's start
    until the flooded socket is done with (the server closed it, or answered the invalid message: it had
    read every message before it), and the flooded socket's close code and reason (``None``: not closed)."""
    base = f"ws://127.0.0.1:{port}/api/worlds"
    steps: list[int] = []
    done = threading.Event()
    with ws_connect(f"{base}/{watched}/live") as watcher, ws_connect(f"{base}/{flooded}/live") as flooder:
        watcher.recv(timeout=10)
        flooder.recv(timeout=10)

        def watch() -> None:
            while not done.is_set():
                with contextlib.suppress(TimeoutError):
                    steps.append(json.loads(watcher.recv(timeout=0.5))["step"])

        watching = threading.Thread(target=watch, daemon=True)
        watching.start()
        code, reason = None, ""
        try:
            flooder.socket.sendall(frames(json.dumps({"tutor": {"motor": 1}}), FLOOD) + frames("{not json", 1))
            while "error" not in json.loads(flooder.recv(timeout=60)):
                pass  # states of the flooded world
        except websockets.ConnectionClosed as closed:
            code, reason = (closed.rcvd.code, closed.rcvd.reason) if closed.rcvd else (None, "")
        except OSError:  # closed while the flood was being written: the close is read next
            with contextlib.suppress(websockets.ConnectionClosed, TimeoutError):
                flooder.recv(timeout=10)
            rcvd = flooder.close_rcvd
            code, reason = (rcvd.code, rcvd.reason) if rcvd else (None, "")
        done.set()
        watching.join(10)
    return steps, code, reason


def test_a_flooding_socket_neither_stalls_another_worlds_stream_nor_goes_unbounded(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One client sending valid messages as fast as it could took the whole server: its receive loop never
    gave the event loop back while messages were waiting (thousands a read), and another world's stream got
    nothing meanwhile. Now the loop yields after each message: no two of the flood's messages are acted on
    in the same turn of the event loop (a callback that re-arms itself counts the turns), and the watched
    world's stream goes on; and past :data:`app.api.routes.live.MESSAGES_PER_S` (bursts of
    :data:`app.api.routes.live.BURST`) the flooding connection is closed, 1008, saying why."""
    application = make_app(tmp_path, rates={"mountain_car": 10.0})
    with real_server(application) as port, httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as client:
        flooded, watched = (client.post("/api/worlds", json={"kind": "mountain_car", "realtime": True}).json()["id"]
                            for _ in range(2))
        client.put(f"/api/worlds/{watched}/mode", json={"mode": "autonomy"})  # it decides, step by step
        owner = application.state.registry.get(flooded)
        turns, seen = [0], []

        def turn(loop: asyncio.AbstractEventLoop) -> None:
            turns[0] += 1
            loop.call_soon(turn, loop)  # runs again at the loop's next turn, not in this one

        def counted(tutor: Any, who: str = "api", source: str | None = None, answered: Any = None) -> bool:
            if not seen:
                turn(asyncio.get_running_loop())
            seen.append(turns[0])
            return type(owner).live_input(owner, tutor, who, source, answered)

        monkeypatch.setattr(owner, "live_input", counted)
        monkeypatch.setattr("app.api.routes.live.MESSAGES_PER_S", 10 ** 9)  # unbounded: is it read fairly?
        monkeypatch.setattr("app.api.routes.live.BURST", 10 ** 9)
        monkeypatch.setattr("app.api.routes.live.ADDRESS_MESSAGES_PER_S", 10 ** 9)  # nor its address's
        monkeypatch.setattr("app.api.routes.live.ADDRESS_BURST", 10 ** 9)
        steps, code, _ = flood_beside_a_watched_stream(port, flooded, watched)
        assert code is None, "the flood was answered by a close"
        assert len(seen) == FLOOD
        shared = len(seen) - len(set(seen))
        assert shared == 0, f"{shared} of the flood's {FLOOD} messages were acted on in a turn of the loop taken"
        assert len(steps) >= 2, steps

        monkeypatch.undo()
        steps, code, reason = flood_beside_a_watched_stream(port, flooded, watched)
        assert code == 1008 and "messages a second" in reason, (code, reason)
        assert steps and client.get(f"/api/worlds/{watched}").json()["step"] >= steps[-1]
        assert client.get("/api/health").json() == {"status": "ok"}


def test_a_live_connections_budget_and_what_it_is_told_sparingly() -> None:
    """The bounds of the live loop, on a clock of the test's own: 100 messages a second on average, bursts
    of 200; a refusal said at most once a second, with how many went unsaid."""
    from app.api.routes.live import Budget, Sparingly

    budget = Budget(rate=100, burst=200, now=0.0)
    assert all(budget.take(0.0) for _ in range(200)) and not budget.take(0.0)
    assert budget.take(0.01) and not budget.take(0.01)  # 1 more after 10 ms
    # 99 saved up over the 0.99 s since, then one every 10 ms as they come back
    assert sum(budget.take(1.0 + i / 1000) for i in range(1000)) == 99 + 99
    errors = Sparingly(1.0)
    said = [errors.say(t / 100) for t in range(250)]  # 250 errors in 2.5 s
    assert [i for i, held in enumerate(said) if held is not None] == [0, 100, 200]
    assert [said[0], said[100], said[200]] == [0, 99, 99]
