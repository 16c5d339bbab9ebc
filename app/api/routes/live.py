"""``WS /api/worlds/{id}/live``: the state pushed at every tick, the live tutor's input taken."""

from __future__ import annotations

import asyncio
import contextlib
import itertools

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from .. import schemas as s
from ...ownership.owner import GONE
from ...ownership.tutoring import Seen
from ..security import close_reason, websocket_token_ok

router = APIRouter(tags=["live"])
#: Messages a live connection may send a second, on average (the drive page sends 30, a gamepad's as
#: many), and how many more at once (:class:`Budget`); past that it is closed, 1008, saying so.
MESSAGES_PER_S = 100
BURST = 200
#: Messages one client address may send a second over all its connections, and at once (:class:`Senders`):
#: a classroom behind one address, 15 pages at 30 a second, fits.
ADDRESS_MESSAGES_PER_S = 500
ADDRESS_BURST = 1000
#: What a refused message is told, at most this often (another page tutoring; a message that does not fit).
TELL_EVERY_S = 1.0
#: Each live connection's name, told to it in its first state (``"you"``): a page knows from the state's
#: ``tutor.by`` whether it is the one tutoring.
_names = itertools.count(1)


class Budget:
    """A token bucket: :meth:`take` says whether one more message fits ``rate`` a second on average with
    ``burst`` at once, at time ``now`` (seconds, any monotonic clock)."""

    def __init__(self, rate: float, burst: float, now: float) -> None:
        self.rate, self.burst = rate, burst
        self.tokens, self.at = burst, now

    def take(self, now: float) -> bool:
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < 1:
            return False
        self.tokens -= 1
        return True


class Sparingly:
    """What is said at most once every ``every`` seconds, with how many times it was not said meanwhile."""

    def __init__(self, every: float) -> None:
        self.every = every
        self.said_at: float | None = None
        self.held = 0

    def say(self, now: float) -> int | None:
        """``None``: not now (counted); else how many were held back since the last time it was said."""
        if self.said_at is not None and now - self.said_at < self.every:
            self.held += 1
            return None
        held, self.held, self.said_at = self.held, 0, now
        return held


def what_is_wrong(e: ValidationError) -> str:
    """A live message's validation errors as the REST routes word them: where, and what is wrong there."""
    return "; ".join(f"{'.'.join(str(p) for p in err['loc']) or 'message'}: {err['msg']}" for err in e.errors())


class Senders:
    """Per client address, a :class:`Budget` shared by all its connections (live and views): each one under
    its own limit, 200 connections from one address sent 18,000 messages a second, and health's p99 went to
    351 ms."""

    def __init__(self, rate: float | None = None, burst: float | None = None) -> None:
        self.rate = ADDRESS_MESSAGES_PER_S if rate is None else rate
        self.burst = ADDRESS_BURST if burst is None else burst
        self._budgets: dict[str, Budget] = {}

    def take(self, address: str, now: float) -> bool:
        """Whether one more message from ``address`` fits (an address unheard of for a while is forgotten)."""
        budget = self._budgets.get(address)
        if budget is None:
            if len(self._budgets) > 1024:  # the full ones refill in burst / rate seconds: drop the idle
                idle = self.burst / self.rate
                self._budgets = {a: b for a, b in self._budgets.items() if now - b.at < idle}
            budget = self._budgets[address] = Budget(self.rate, self.burst, now)
        return budget.take(now)


def senders(ws: WebSocket) -> Senders:
    """The server's :class:`Senders` (one per application, made at its first connection)."""
    state = ws.app.state
    if getattr(state, "senders", None) is None:
        state.senders = Senders()
    return state.senders


def address(ws: WebSocket) -> str:
    return ws.client.host if ws.client is not None else "?"


def too_many_from(where: str) -> str:
    """Why a connection sending past its address's budget is closed."""
    return close_reason(f"{where} sends more than {ADDRESS_MESSAGES_PER_S} messages a second over its connections")


async def closed_over_budget(ws: WebSocket, budget: Budget, shared: Senders, where: str, now: float) -> bool:
    """Count one message against the connection's budget and its address's; past either, the connection
    is closed (1008, saying which) and ``True`` returned."""
    if not budget.take(now):
        await close_quietly(ws, 1008, f"more than {MESSAGES_PER_S} messages a second (bursts of {BURST}): "
                                      "this connection is closed")
        return True
    if not shared.take(where, now):
        await close_quietly(ws, 1008, too_many_from(where))
        return True
    return False


async def close_quietly(ws: WebSocket, code: int, reason: str) -> None:
    """Close a connection that may be closing already, or whose client is gone (a best effort: the
    connection's own handler ends either way); the reason cut to fit a close frame (:func:`close_reason`)."""
    with contextlib.suppress(Exception):
        await ws.close(code=code, reason=close_reason(reason))


@router.websocket("/worlds/{world_id}/live")
async def live(ws: WebSocket, world_id: str) -> None:
    """Pushes the state at every tick; takes ``{"tutor": {learner: value | null} | null, "source"?, "take"?,
    "seen"?, "seen_ms"?, "reaction_ms"?}``: what the page's person holds now (:mod:`app.ownership.tutoring`),
    and what it answered (the step of the last state the page drew, how long it had been on screen: the
    command is learnt with the frame it answered, :mod:`app.ownership.reaction`). The first state has
    ``"you"``: the connection's name (a page tutors when the state's ``tutor.by`` is its name). An
    input not used, because another connection tutors, is answered ``{"ignored": ...}``, and one that does
    not fit ``{"error": ...}``, each at most once a second. Past :data:`MESSAGES_PER_S` messages a second
    (bursts of :data:`BURST`) the connection is closed with 1008 (policy violation), saying so."""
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
        await ws.close(code=4404, reason=close_reason(f"no world {world_id!r}"))
        return
    await ws.accept()
    me = f"page-{next(_names)}"
    # In a thread: the first state needs the world's lock, which a long operation may hold.
    sub = await asyncio.to_thread(owner.subscribe, asyncio.get_running_loop())
    clock = asyncio.get_running_loop().time
    budget, shared, where = Budget(MESSAGES_PER_S, BURST, clock()), senders(ws), address(ws)
    errors, ignored = Sparingly(TELL_EVERY_S), Sparingly(TELL_EVERY_S)

    async def push() -> None:
        first = True
        while True:
            state = await sub.queue.get()
            if state is GONE:
                await ws.close(code=4404, reason=close_reason(f"world {world_id!r} was deleted"))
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
            # The messages a client sent at once are all read without waiting: give the rest of the server
            # (the other worlds' streams, the routes) its turn after each one.
            await asyncio.sleep(0)
            if await closed_over_budget(ws, budget, shared, where, clock()):
                break
            text = message.get("text")
            if text is None:
                await ws.close(code=1003, reason="messages must be JSON text")
                break
            try:
                msg = s.LiveMessage.model_validate_json(text)
                if msg.take:
                    owner.take_controls(me)
                used = owner.live_input(msg.tutor, me, msg.source, Seen(msg.seen, msg.seen_ms, msg.reaction_ms))
            except (ValidationError, ValueError) as e:
                held = errors.say(clock())
                if held is not None:
                    why = what_is_wrong(e) if isinstance(e, ValidationError) else str(e)
                    await ws.send_json({"error": why + (f" ({held} more messages refused since the last "
                                                        "said so)" if held else "")})
                continue
            if not used and msg.tutor is not None and ignored.say(clock()) is not None:
                holder = owner.tutor.who() or {}
                await ws.send_json({"ignored": f"{holder.get('by', 'another page')} is tutoring this world; "
                                               'send {"take": true} to take over'})
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        sender.cancel()
        owner.unsubscribe(sub)
        owner.leave_controls(me)  # a tutor whose connection drops is idle, and the controls free
