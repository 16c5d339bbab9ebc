"""Which world a view of the teaching UI shows, pushed to the pages listening to it
(``app.ownership.views`` and ``WS /api/views/{view}/live``)."""

from __future__ import annotations

import asyncio

import pytest
from starlette.websockets import WebSocketDisconnect

from app.ownership.views import Views
from tests.app.support import receive, serve


def test_a_listener_gets_the_world_now_then_each_change_and_only_the_latest():
    async def run() -> list:
        views = Views()
        view = views.open()
        views.show(view, "car-1")
        listener = views.listen(view, asyncio.get_running_loop())
        first = await asyncio.wait_for(listener.queue.get(), 1)
        views.show(view, "arena-2")
        views.show(view, "arena-2")  # the same again: nothing new to tell
        views.show(view, "pendulum-3")
        await asyncio.sleep(0)  # the offers, queued on this loop by call_soon_threadsafe
        later = [listener.queue.get_nowait() for _ in range(listener.queue.qsize())]
        views.close(view)
        await asyncio.sleep(0)
        return [first, later, listener.queue.get_nowait(), views.is_open(view)]

    assert asyncio.run(run()) == ["car-1", ["pendulum-3"], None, False]


def test_views_are_unguessable_and_bounded():
    views = Views()
    a, b = views.open(), views.open()
    assert a != b and len(a) >= 16
    with pytest.raises(KeyError):
        views.world("no-such-view")

    async def fill() -> None:
        loop = asyncio.get_running_loop()
        for _ in range(Views.LISTENERS):
            views.listen(a, loop)
        with pytest.raises(OverflowError):
            views.listen(a, loop)

    asyncio.run(fill())


def test_the_route_pushes_the_world_chosen_and_closes_with_the_tab(tmp_path):
    with serve(tmp_path) as client:
        views = client.app.state.views = Views()
        view = views.open()
        views.show(view, "car-1")
        with client.websocket_connect(f"/api/views/{view}/live") as ws:
            assert receive(ws) == {"world": "car-1"}
            views.show(view, "arena-2")
            assert receive(ws) == {"world": "arena-2"}
            ws.send_text("anything")  # read and dropped
            views.show(view, None)  # the tab shows no world
            assert receive(ws) == {"world": None}
            views.close(view)
            with pytest.raises(WebSocketDisconnect) as closed:
                receive(ws)
            assert closed.value.code == 4404


def test_an_unknown_view_is_refused_saying_so(tmp_path):
    with serve(tmp_path) as client:  # no UI: no views at all
        with client.websocket_connect("/api/views/nope/live") as ws:
            with pytest.raises(WebSocketDisconnect) as closed:
                receive(ws)
        assert closed.value.code == 4404 and "no view 'nope'" in closed.value.reason
        client.app.state.views = Views()
        with client.websocket_connect("/api/views/nope/live") as ws:
            with pytest.raises(WebSocketDisconnect) as closed:
                receive(ws)
        assert closed.value.code == 4404


def test_a_view_needs_the_token_when_the_server_has_one(tmp_path):
    with serve(tmp_path, token="s3cret") as client:
        views = client.app.state.views = Views()
        view = views.open()
        with client.websocket_connect(f"/api/views/{view}/live") as ws:
            with pytest.raises(WebSocketDisconnect) as closed:
                receive(ws)
        assert closed.value.code == 4401
        with client.websocket_connect(f"/api/views/{view}/live?token=s3cret") as ws:
            assert receive(ws) == {"world": None}
