"""``WS /api/worlds/{id}/live``: the state pushed at every tick, the live tutor's input taken."""

from __future__ import annotations

import asyncio
import contextlib
import itertools

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from .. import schemas as s
from ..owner import GONE
from ..security import websocket_token_ok

router = APIRouter(tags=["live"])
#: Each live connection's name, told to it in its first state (``"you"``): a page knows from the state's
#: ``tutor.by`` whether it is the one tutoring.
_names = itertools.count(1)


def what_is_wrong(e: ValidationError) -> str:
    """A live message's validation errors as the REST routes word them: where, and what is wrong there."""
    return "; ".join(f"{'.'.join(str(p) for p in err['loc']) or 'message'}: {err['msg']}" for err in e.errors())


async def close_quietly(ws: WebSocket, code: int, reason: str) -> None:
    """Close a connection that may be closing already, or whose client is gone (a best effort: the
    connection's own handler ends either way)."""
    with contextlib.suppress(Exception):
        await ws.close(code=code, reason=reason)


@router.websocket("/worlds/{world_id}/live")
async def live(ws: WebSocket, world_id: str) -> None:
    """Pushes the state at every tick; takes ``{"tutor": {learner: value | null} | null, "source"?, "take"?}``:
    what the page's person holds now (:mod:`app.tutoring`). The first state has ``"you"``: the connection's
    name (a page tutors when the state's ``tutor.by`` is its name). An
    input not used, because another connection tutors, is answered ``{"ignored": ...}`` (at most once a
    second)."""
    # Refusals are closes after the handshake: a close before it is an HTTP 403 to the client, which never
    # sees the code (a browser only learns that the connection failed).
    if not websocket_token_ok(ws):
        await ws.accept()
        await ws.close(code=4401, reason="this server needs its access token (?token=...)")
        return
    try:
        owner = ws.app.state.registry.get(world_id)
    except KeyError:
        await ws.accept()
        await ws.close(code=4404, reason=f"no world {world_id!r}")
        return
    await ws.accept()
    me = f"page-{next(_names)}"
    # In a thread: the first state needs the world's lock, which a long operation may hold.
    sub = await asyncio.to_thread(owner.subscribe, asyncio.get_running_loop())
    told = 0.0

    async def push() -> None:
        first = True
        while True:
            state = await sub.queue.get()
            if state is GONE:
                await ws.close(code=4404, reason=f"world {world_id!r} was deleted")
                return
            await ws.send_json({**state, "you": me} if first else state)
            first = False
            sub.delivered()

    sender = asyncio.create_task(push())

    def evict() -> None:  # on this loop: the sender may be stuck writing to a client that never reads
        sender.cancel()
        asyncio.ensure_future(close_quietly(ws, 1013, f"world {world_id!r} is full and this connection read the "
                                                      "slowest"))

    sub.on_evict = evict
    try:
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                break
            text = message.get("text")
            if text is None:
                await ws.close(code=1003, reason="messages must be JSON text")
                break
            try:
                msg = s.LiveMessage.model_validate_json(text)
                if msg.take:
                    owner.take_controls(me)
                used = owner.live_input(msg.tutor, me, msg.source)
            except (ValidationError, ValueError) as e:
                await ws.send_json({"error": what_is_wrong(e) if isinstance(e, ValidationError) else str(e)})
                continue
            now = asyncio.get_running_loop().time()
            if not used and msg.tutor is not None and now - told >= 1.0:
                told = now
                holder = owner.tutor.who() or {}
                await ws.send_json({"ignored": f"{holder.get('by', 'another page')} is tutoring this world; "
                                               'send {"take": true} to take over'})
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        sender.cancel()
        owner.unsubscribe(sub)
        owner.leave_controls(me)  # a tutor whose connection drops is idle, and the controls free
