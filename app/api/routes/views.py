"""``WS /api/views/{view}/live``: which world a view of the teaching UI shows, pushed as it changes.

The drive page embedded in a viser tab listens here (:mod:`app.ownership.views`) and moves its own
connection to the world the tab chose, instead of a new page being loaded for every choice.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, WebSocket

from ..security import close_reason, websocket_token_ok
from .live import BURST, MESSAGES_PER_S, Budget, address, close_quietly, closed_over_budget, senders

router = APIRouter(tags=["live"])


@router.websocket("/views/{view}/live")
async def view_live(ws: WebSocket, view: str) -> None:
    """Sends ``{"world": id}`` (``null``: the view shows no world) now and at every change; closes 4404 when
    the view is not open, or when it closes (its tab gone); 1013 past the view's listeners. What the page
    sends here is read and dropped, within the live connections' limits (closed 1008 past them)."""
    await ws.accept()  # refusals are closes after the handshake (see ``live``): the page sees the code
    if not websocket_token_ok(ws):
        await ws.close(code=4401, reason="this server needs its access token (?token=...)")
        return
    views = getattr(ws.app.state, "views", None)
    try:
        if views is None:  # a server without the UI has no views
            raise KeyError(view)
        listener = views.listen(view, asyncio.get_running_loop())
    except KeyError:
        await ws.close(code=4404, reason=close_reason(f"no view {view!r} (the teaching UI's tab is gone, or it never was)"))
        return
    except OverflowError:
        await ws.close(code=1013, reason=close_reason(f"view {view!r} has {views.LISTENERS} pages listening already"))
        return
    receiver = asyncio.ensure_future(ws.receive())
    getter: asyncio.Future | None = None
    clock = asyncio.get_running_loop().time
    budget, shared, where = Budget(MESSAGES_PER_S, BURST, clock()), senders(ws), address(ws)
    try:
        while True:
            getter = asyncio.ensure_future(listener.queue.get())
            done, _ = await asyncio.wait({getter, receiver}, return_when=asyncio.FIRST_COMPLETED)
            if receiver in done:
                if receiver.result()["type"] == "websocket.disconnect":
                    return
                # Read and dropped, but counted as the live connections' are: a page has nothing to say here.
                if await closed_over_budget(ws, budget, shared, where, clock()):
                    return
                await asyncio.sleep(0)  # the other connections' turn
                receiver = asyncio.ensure_future(ws.receive())
            if getter in done:
                world_id = getter.result()
                if world_id is None and not views.is_open(view):
                    await close_quietly(ws, 4404, f"view {view!r} is closed (its tab is gone)")
                    return
                await ws.send_json({"world": world_id})
            else:
                getter.cancel()
    except RuntimeError:  # the client went away while a message was sent
        pass
    finally:
        for task in (receiver, getter):
            if task is not None:
                task.cancel()
        views.unlisten(view, listener)
