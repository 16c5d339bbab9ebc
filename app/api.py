"""The REST routes and the live WebSocket (the project's public surface, listed in the README).

Every route goes through the world's owner. Errors: 404 for an unknown world or learner, 422 for input
that does not fit (the model's constraints, or the world's learners and actions), 409 for a request the
world cannot take now (done, too many worlds), 401 without the server's token; always a JSON ``detail``,
and a refused request changes nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated, Any

import numpy as np
from fastapi.responses import JSONResponse
from fastapi import APIRouter, Body, Depends, HTTPException, Query, Request, Response, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from . import schemas as s
from .owner import GONE, WorldOwner
from .registry import Registry, TooManyWorlds
from .security import require_token, websocket_token_ok
from .worlds import WorldDone

ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": s.Error, "description": "the server's access token is missing or wrong"},
    404: {"model": s.Error, "description": "no such world or learner"},
    409: {"model": s.Error, "description": "the world cannot take this now"},
    413: {"model": s.Error, "description": "request body too large"},
    422: {"model": s.Error, "description": "the request does not fit"},
    503: {"model": s.Error, "description": "the database cannot be written: nothing was changed"},
}
READ_ERRORS = {k: ERRORS[k] for k in (404, 422)}
#: A world's state has the fields of its kind only (the other kind's are left out, not null), as the WebSocket
#: pushes it.
STATE: dict[str, Any] = {"response_model": s.WorldState, "response_model_exclude_unset": True}

router = APIRouter(prefix="/api")


def writable(request: Request) -> None:
    """Dependency of every mutating route: a change the database cannot keep is refused (503), not lost."""
    store = request.app.state.registry.store
    why = store.failing() if store is not None else None
    if why is not None:
        raise HTTPException(503, detail=f"{why}: nothing was changed; try again once it can")


mutating = [Depends(require_token), Depends(writable)]


def registry(request: Request) -> Registry:
    return request.app.state.registry


Reg = Annotated[Registry, Depends(registry)]


def owner_of(reg: Registry, world_id: str) -> WorldOwner:
    try:
        return reg.get(world_id)
    except KeyError:
        raise HTTPException(404, detail=f"no world {world_id!r}") from None


def learner_name(owner: WorldOwner, name: str) -> str:
    if name not in owner.world.learner_names:
        raise HTTPException(404, detail=f"world {owner.world.id!r} has no learner {name!r}; "
                                        f"its learners are {list(owner.world.learner_names)}")
    return name


def refused(e: Exception) -> HTTPException:
    if isinstance(e, (WorldDone, TooManyWorlds)):
        return HTTPException(409, detail=str(e))
    return HTTPException(422, detail=str(e))


@router.get("/health", response_model=s.Health, responses={503: {"model": s.Failing,
                                                                "description": "the database cannot be written"}})
def health(reg: Reg) -> Any:
    """``ok`` when the server can keep what it is taught; 503 naming why when its database cannot be written."""
    why = reg.store.failing() if reg.store is not None else None
    if why is not None:
        return JSONResponse(status_code=503, content={"status": "failing", "detail": why})
    return {"status": "ok"}


@router.post("/worlds", status_code=201, **STATE, responses=ERRORS, dependencies=mutating)
def create_world(body: s.CreateWorld, reg: Reg) -> dict[str, Any]:
    try:
        owner = reg.create(body.kind, body.seed, body.realtime)
    except (ValueError, TooManyWorlds) as e:
        raise refused(e) from None
    return owner.state()


@router.get("/worlds", response_model=list[s.WorldState], response_model_exclude_unset=True)
def list_worlds(reg: Reg) -> list[dict[str, Any]]:
    return [o.state() for o in reg.owners()]


@router.get("/worlds/{world_id}", **STATE, responses=READ_ERRORS)
def get_world(world_id: str, reg: Reg) -> dict[str, Any]:
    return owner_of(reg, world_id).state()


@router.post("/worlds/{world_id}/step", **STATE, responses=ERRORS, dependencies=mutating)
def step_world(world_id: str, reg: Reg, body: s.StepRequest | None = None) -> dict[str, Any]:
    """Advance the world ``steps`` decisions; a tutor action given is a demonstration or a correction."""
    body = body or s.StepRequest()
    owner = owner_of(reg, world_id)
    try:
        return owner.step(body.steps, body.tutor)
    except (ValueError, WorldDone) as e:
        raise refused(e) from None


@router.put("/worlds/{world_id}/mode", **STATE, responses=ERRORS, dependencies=mutating)
def set_mode(world_id: str, body: s.ModeRequest, reg: Reg) -> dict[str, Any]:
    return owner_of(reg, world_id).set_mode(body.mode)


@router.put("/worlds/{world_id}/paused", **STATE, responses=ERRORS, dependencies=mutating)
def set_paused(world_id: str, body: s.PausedRequest, reg: Reg) -> dict[str, Any]:
    """Pause or resume a real-time world (a paused world is still stepped by ``step``)."""
    return owner_of(reg, world_id).set_paused(body.paused)


@router.post("/worlds/{world_id}/reset", **STATE, responses=ERRORS, dependencies=mutating)
def reset_world(world_id: str, reg: Reg, body: s.ResetRequest | None = None) -> dict[str, Any]:
    """The world at its start again; the learners keep what they learned."""
    return owner_of(reg, world_id).reset()


@router.delete("/worlds/{world_id}", status_code=204, responses=ERRORS, dependencies=mutating)
def delete_world(world_id: str, reg: Reg) -> Response:
    owner_of(reg, world_id)
    with contextlib.suppress(KeyError):
        reg.delete(world_id)
    return Response(status_code=204)


@router.get("/worlds/{world_id}/learners/{name}/agents", response_model=list[s.Agent], responses=READ_ERRORS)
def agents(world_id: str, name: str, reg: Reg) -> list[dict[str, Any]]:
    owner = owner_of(reg, world_id)
    learner_name(owner, name)
    with owner.lock:
        return [{"id": a.id, "action": a.action, "confidence": a.confidence, "selections": a.selections,
                 "created_at": a.created_at,
                 "ranges": {k: {"lo": r.lo, "hi": r.hi, "validable_lo": r.validable_lo, "validable_hi": r.validable_hi}
                            for k, r in a.ranges.items()}}
                for a in owner.learner(name).agents]


@router.get("/worlds/{world_id}/learners/{name}/policy", response_model=s.Policy, responses=READ_ERRORS)
def policy(world_id: str, name: str, reg: Reg, x: Annotated[str, Query(min_length=1, max_length=64)],
           y: Annotated[str, Query(min_length=1, max_length=64)],
           nx: Annotated[int, Query(ge=2, le=s.MAX_GRID)] = 50,
           ny: Annotated[int, Query(ge=2, le=s.MAX_GRID)] = 50) -> dict[str, Any]:
    """The proposed action on an ``nx`` x ``ny`` grid over the observed domain of signals ``x`` and ``y``.

    Only ``x`` and ``y`` are present in the situations asked about, so with signals that come and go
    (the arena) the map shows the agents made for exactly that pair. ``null``: no agent proposes.
    """
    owner = owner_of(reg, world_id)
    learner_name(owner, name)
    if x == y:
        raise HTTPException(422, detail="x and y must be two different signals")
    with owner.lock:
        learner = owner.learner(name)
        for signal in (x, y):
            if signal not in learner.signals:
                raise HTTPException(422, detail=f"learner {name!r} has never observed {signal!r}; "
                                                f"it knows {list(learner.signals)}")
        xs = np.linspace(*learner.domain(x), nx).tolist()
        ys = np.linspace(*learner.domain(y), ny).tolist()
        learner = learner.clone_state()  # the grid is computed on a copy, without holding up the world
    grid = [[learner.propose({x: a, y: b}, guess=False) for a in xs] for b in ys]
    return {"x": xs, "y": ys, "actions": grid}


@router.get("/worlds/{world_id}/learners/{name}/snapshot", response_model=s.Snapshot, responses=READ_ERRORS)
def get_snapshot(world_id: str, name: str, reg: Reg) -> dict[str, Any]:
    owner = owner_of(reg, world_id)
    learner_name(owner, name)
    with owner.lock:
        return owner.learner(name).to_dict()


@router.put("/worlds/{world_id}/learners/{name}/snapshot", **STATE, responses=ERRORS,
            dependencies=mutating)
def put_snapshot(world_id: str, name: str, reg: Reg, snapshot: Annotated[s.Snapshot, Body()]) -> dict[str, Any]:
    """Replace the learner by one rebuilt from a snapshot (``to_dict`` of a learner with its action space)."""
    owner = owner_of(reg, world_id)
    learner_name(owner, name)
    try:
        return owner.replace_learner(name, snapshot)
    except (ValueError, TypeError) as e:
        raise HTTPException(422, detail=f"not a usable snapshot for {name!r}: {e}") from None


@router.get("/worlds/{world_id}/demonstrations", response_model=s.DemonstrationPage, responses=READ_ERRORS)
def demonstrations(world_id: str, reg: Reg, offset: Annotated[int, Query(ge=0, le=2**53)] = 0,
                   limit: Annotated[int, Query(ge=1, le=s.MAX_PAGE)] = 100) -> dict[str, Any]:
    """A page of the recorded steps: observations, tutor action, applied action and feedback per learner."""
    owner = owner_of(reg, world_id)
    store = reg.store
    if store is None:
        return {"total": 0, "offset": offset, "limit": limit, "steps": []}
    owner.flush()
    return {"total": store.count(world_id), "offset": offset, "limit": limit,
            "steps": store.page(world_id, offset, limit)}


@router.post("/worlds/{world_id}/replay", **STATE, responses=ERRORS, dependencies=mutating)
def replay(world_id: str, reg: Reg, body: s.ReplayRequest | None = None) -> dict[str, Any]:
    """Feed the recorded demonstration to fresh learners (with the same parameters) that replace the old."""
    owner = owner_of(reg, world_id)
    name = body.learner if body else None
    if name is not None:
        learner_name(owner, name)
    return owner.replay(name)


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
    """Pushes the state at every tick; takes ``{"tutor": {learner: value | null}}`` as the live tutor input."""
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
    # In a thread: the first state needs the world's lock, which a long operation may hold.
    sub = await asyncio.to_thread(owner.subscribe, asyncio.get_running_loop())

    async def push() -> None:
        while True:
            state = await sub.queue.get()
            if state is GONE:
                await ws.close(code=4404, reason=f"world {world_id!r} was deleted")
                return
            await ws.send_json(state)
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
                owner.live_input(s.LiveMessage.model_validate_json(text).tutor)
            except (ValidationError, ValueError) as e:
                await ws.send_json({"error": what_is_wrong(e) if isinstance(e, ValidationError) else str(e)})
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        sender.cancel()
        owner.unsubscribe(sub)
        owner.live_input(None)  # a tutor whose connection drops is idle
