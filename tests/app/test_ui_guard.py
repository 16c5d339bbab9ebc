"""The viser UI behind the API's rules: Host, Origin and the token checked when a connection opens; a refused
connection's messages never reach the panel."""

from __future__ import annotations

import asyncio
import time
from typing import Any

import pytest

viser = pytest.importorskip("viser")

import msgspec  # noqa: E402  (viser's own message encoding)
import websockets  # noqa: E402
from viser import _messages  # noqa: E402

from app.ownership.registry import Registry  # noqa: E402
from app.ui import TeachingUI  # noqa: E402
from app.ui.guard import refusal  # noqa: E402
from tests.net import free_port, until  # noqa: E402

OWN = {"http://127.0.0.1:8080", "http://localhost:8080", "http://127.0.0.1:8000"}


@pytest.mark.parametrize(("host", "origin", "path", "token", "code"), [
    ("127.0.0.1:8080", None, "/", None, None),  # a script
    ("127.0.0.1:8080", "http://127.0.0.1:8080", "/", None, None),  # the UI's own page
    ("localhost:8080", "http://localhost:8080", "/", None, None),
    ("127.0.0.1:8080", "http://127.0.0.1:8000", "/", None, None),  # the drive page's server
    ("127.0.0.1:8080", "null", "/", None, 4403),  # a sandboxed frame
    ("127.0.0.1:8080", "http://evil.example", "/", None, 4403),
    ("evil.example:8080", "http://evil.example:8080", "/", None, 4403),  # DNS rebinding
    ("127.0.0.1:8080", "http://127.0.0.1:8080", "/", "s3cret", 4401),
    ("127.0.0.1:8080", "http://127.0.0.1:8080", "/?token=wrong", "s3cret", 4401),
    ("127.0.0.1:8080", "http://127.0.0.1:8080", "/?token=s3cret", "s3cret", None),
])
def test_who_may_open_the_uis_websocket(host: str, origin: str | None, path: str, token: str | None,
                                        code: int | None) -> None:
    why = refusal(host, origin, path, loopback=True, allowed=OWN, token=token)
    assert (why[0] if why else None) == code


def test_off_loopback_any_host_but_still_only_own_pages_and_the_token() -> None:
    allowed = {"http://rover.lab:8080"}
    assert refusal("rover.lab:8080", "http://rover.lab:8080", "/?token=t", loopback=False, allowed=allowed,
                   token="t") is None
    assert refusal("rover.lab:8080", "http://evil.example", "/?token=t", loopback=False, allowed=allowed,
                   token="t")[0] == 4403
    assert refusal("rover.lab:8080", None, "/", loopback=False, allowed=allowed, token="t")[0] == 4401


@pytest.fixture
def ui():
    registry = Registry(store=None)
    registry.create("mountain_car", seed=0)
    ui = TeachingUI(registry, "127.0.0.1", free_port(), api_port=8000)
    # A tab on the server's own handles (every client's): its checkbox's id is known to the test, as an
    # attacker would learn it from the page.
    ui.tab = ui.open_tab(ui.server.gui, ui.server.scene)
    yield ui
    ui.stop()


def _tick_autonomy(ui: TeachingUI, origin: str, quiet_s: float = 3.0) -> tuple[int | None, int]:
    """Open viser's WebSocket as a page of ``origin`` and at once send what a viser client sends: its camera
    (after which viser counts it as a client) and the Autonomy checkbox ticked. Returns the close code
    (``None``: still open after ``quiet_s`` of silence) and the messages received."""
    port = ui.server.get_port()
    camera = _messages.ViewerCameraMessage((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 5.0), 1.0, 0.01, 100.0, 480, 640,
                                           (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)).as_serializable_dict([])
    update = _messages.GuiUpdateMessage(ui.tab.autonomy._impl.uuid, {"value": True}).as_serializable_dict([])

    async def attack() -> tuple[int | None, int]:
        received = 0
        async with websockets.connect(f"ws://127.0.0.1:{port}/", origin=origin, open_timeout=5,
                                      subprotocols=[f"viser-v{viser.__version__}"]) as ws:
            try:
                await ws.send(msgspec.msgpack.encode(camera))
                await ws.send(msgspec.msgpack.encode(update))
                while True:
                    await asyncio.wait_for(ws.recv(), quiet_s)
                    received += 1
            except websockets.ConnectionClosed as closed:
                return (closed.rcvd.code if closed.rcvd else None), received
            except asyncio.TimeoutError:
                return None, received

    return asyncio.run(attack())


def _mode(ui: TeachingUI) -> str:
    return ui.registry.get("mountain-car-1").state()["mode"]


def _mode_after(ui: TeachingUI, seconds: float) -> str:
    # sleep: what is proved is that nothing arrives: a message let through would be dispatched by viser's
    # own event loop and threads (no public hook says when that is done), so real time is given to it.
    time.sleep(seconds)
    return _mode(ui)


def test_a_page_of_another_site_cannot_use_the_ui(ui: Any) -> None:
    """It ticked Autonomy, paused, set the speed and reset worlds; now it is closed before anything is read."""
    assert _mode(ui) == "demonstration"
    for origin in ("http://evil.example", "null"):
        code, received = _tick_autonomy(ui, origin)
        assert code == 4403 and received == 0
        assert _mode_after(ui, 0.3) == "demonstration" and ui.tab.autonomy.value is False
    # Nothing was sent to it; a panel viser may have begun for it goes with its closed connection.
    until(lambda: len(ui.tabs) == 1, timeout=5, what="a refused connection's panel going")


def test_the_uis_own_page_can(ui: Any) -> None:
    """The same message from the UI's own page goes through (so the refusal above is the guard's doing)."""
    code, _ = _tick_autonomy(ui, f"http://127.0.0.1:{ui.server.get_port()}")
    assert code is None
    # Not a speed bound: the tick goes through viser's socket and the UI's threads, which a busy machine (the
    # browser tests on the other worker) delayed past 5 s once in four clean runs of the suite.
    until(lambda: _mode(ui) == "autonomy", timeout=20, what="the UI's own page ticking Autonomy")
