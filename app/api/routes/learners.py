"""A world's learners: their Context agents, their policy map, their snapshots."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request
from starlette.concurrency import run_in_threadpool

from .. import schemas as s
from ..security import read_json_object
from .deps import ERRORS, MUTATING, READ_ERRORS, STATE, Learner, World

router = APIRouter(tags=["learners"])


@router.get("/worlds/{world_id}/learners/{name}/agents", response_model=list[s.Agent], responses=READ_ERRORS)
def agents(owner: World, name: Learner) -> list[dict[str, Any]]:
    """The learner's Context agents: id, action, confidence, selections, creation step, validity and
    validable ranges."""
    return owner.read_learner(name, lambda learner: [
        {"id": a.id, "action": a.action, "confidence": a.confidence, "selections": a.selections,
         "created_at": a.created_at,
         "ranges": {k: {"lo": r.lo, "hi": r.hi, "validable_lo": r.validable_lo, "validable_hi": r.validable_hi}
                    for k, r in a.ranges.items()}}
        for a in learner.agents])


@router.get("/worlds/{world_id}/learners/{name}/policy", response_model=s.Policy, responses=READ_ERRORS)
def policy(owner: World, name: Learner, x: Annotated[str, Query(min_length=1, max_length=64)],
           y: Annotated[str, Query(min_length=1, max_length=64)],
           nx: Annotated[int, Query(ge=2, le=s.MAX_GRID)] = 50,
           ny: Annotated[int, Query(ge=2, le=s.MAX_GRID)] = 50) -> dict[str, Any]:
    """The proposed action on an ``nx`` x ``ny`` grid over the observed domain of signals ``x`` and ``y``.

    Only ``x`` and ``y`` are present in the situations asked about, so with signals that come and go
    (the arena) the map shows the agents made for exactly that pair. ``null``: no agent proposes.
    """
    if x == y:
        raise HTTPException(422, detail="x and y must be two different signals")
    # The grid is computed on a copy, without holding up the world.
    signals, copy = owner.read_learner(name, lambda learner: (list(learner.signals), learner.clone_state()))
    for signal in (x, y):
        if signal not in signals:
            raise HTTPException(422, detail=f"learner {name!r} has never observed {signal!r}; it knows {signals}")
    xs = np.linspace(*copy.domain(x), nx).tolist()
    ys = np.linspace(*copy.domain(y), ny).tolist()
    grid = [[copy.propose({x: a, y: b}, guess=False) for a in xs] for b in ys]
    return {"x": xs, "y": ys, "actions": grid}


@router.get("/worlds/{world_id}/learners/{name}/snapshot", response_model=s.Snapshot, responses=READ_ERRORS)
def get_snapshot(owner: World, name: Learner) -> dict[str, Any]:
    """The learner's ``to_dict()``: everything it learned, to be put back with ``PUT``."""
    return owner.read_learner(name, lambda learner: learner.to_dict())


#: The snapshot PUT's body, documented by hand: the route reads it itself, off the event loop.
SNAPSHOT_BODY = {"requestBody": {"required": True, "content": {"application/json": {"schema": {
    "type": "object", "additionalProperties": True, "title": "Snapshot",
    "description": "a learner's to_dict(), as GET .../snapshot gives it"}}}}}


@router.put("/worlds/{world_id}/learners/{name}/snapshot", **STATE, responses=ERRORS, dependencies=MUTATING,
            openapi_extra=SNAPSHOT_BODY)
async def put_snapshot(owner: World, name: Learner, request: Request) -> dict[str, Any]:
    """Replace the learner by one rebuilt from a snapshot (``to_dict`` of a learner with its action space).

    A snapshot may take megabytes: it is parsed and rebuilt in a worker thread, so the live streams and
    the other routes are served meanwhile."""
    snapshot = await run_in_threadpool(read_json_object, await request.body())
    try:
        return await run_in_threadpool(owner.replace_learner, name, snapshot)
    except (ValueError, TypeError) as e:
        raise HTTPException(422, detail=f"not a usable snapshot for {name!r}: {e}") from None
