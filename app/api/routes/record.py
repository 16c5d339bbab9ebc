"""A world's record: every step demonstrated or decided, paged; and replayed into fresh learners."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query

from .. import schemas as s
from .deps import ERRORS, MUTATING, READ_ERRORS, STATE, Reg, World, learner

router = APIRouter(tags=["record"])


@router.get("/worlds/{world_id}/demonstrations", response_model=s.DemonstrationPage, responses=READ_ERRORS)
def demonstrations(owner: World, reg: Reg, offset: Annotated[int, Query(ge=0, le=2**53)] = 0,
                   limit: Annotated[int, Query(ge=1, le=s.MAX_PAGE)] = 100) -> dict[str, Any]:
    """A page of the recorded steps: observations, tutor action, applied action and feedback per learner."""
    store = reg.store
    if store is None:
        return {"total": 0, "offset": offset, "limit": limit, "steps": []}
    owner.flush()
    world_id = owner.world.id
    return {"total": store.count(world_id), "offset": offset, "limit": limit,
            "steps": store.page(world_id, offset, limit)}


@router.post("/worlds/{world_id}/replay", **STATE, responses=ERRORS, dependencies=MUTATING)
def replay(owner: World, body: s.ReplayRequest | None = None) -> dict[str, Any]:
    """Feed the recorded demonstration to fresh learners (with the same parameters) that replace the old."""
    name = body.learner if body else None
    if name is not None:
        learner(name, owner)
    return owner.replay(name)
