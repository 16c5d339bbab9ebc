"""The worlds: create, list, read, step, mode, pause, reset, delete."""

from __future__ import annotations

import contextlib
from typing import Any

from fastapi import APIRouter, HTTPException, Response

from .. import schemas as s
from ...ownership.owner import RecordFull
from ...ownership.registry import TooManyWorlds
from ...worlds.world import WorldDone
from .deps import ERRORS, MUTATING, READ_ERRORS, STATE, Reg, World, as_json, refused

router = APIRouter(tags=["worlds"])


@router.post("/worlds", status_code=201, **STATE, responses=ERRORS, dependencies=MUTATING)
def create_world(body: s.CreateWorld, reg: Reg) -> dict[str, Any]:
    """A new world of a kind, with fresh learners; ``realtime`` worlds are stepped by the server's clock."""
    try:
        owner = reg.create(body.kind, body.seed, body.realtime, devices=body.devices)
    except (ValueError, TooManyWorlds) as e:
        raise refused(e) from None
    except (ConnectionError, TimeoutError) as e:  # the broker or the devices cannot be reached: nothing made
        raise HTTPException(503, detail=f"the world's devices cannot be reached: {e}") from None
    return owner.state()


@router.get("/worlds", response_model=list[s.WorldState], response_model_exclude_unset=True)
def list_worlds(reg: Reg) -> Any:
    """Every world's state, oldest first."""
    return as_json([o.state() for o in reg.owners()])


@router.get("/worlds/{world_id}", **STATE, responses=READ_ERRORS)
def get_world(owner: World) -> Any:
    """The world's state now."""
    return as_json(owner.state())


@router.post("/worlds/{world_id}/step", **STATE, responses=ERRORS, dependencies=MUTATING)
def step_world(owner: World, body: s.StepRequest | None = None) -> Any:
    """Advance the world ``steps`` decisions; a tutor action given is a demonstration or a correction."""
    body = body or s.StepRequest()
    try:
        return as_json(owner.step(body.steps, body.tutor))
    except (ValueError, WorldDone, RecordFull) as e:
        raise refused(e) from None


@router.put("/worlds/{world_id}/mode", **STATE, responses=ERRORS, dependencies=MUTATING)
def set_mode(owner: World, body: s.ModeRequest) -> dict[str, Any]:
    """How a live tutor's input counts: every tick a demonstration, or (autonomy) only where it moves."""
    return owner.set_mode(body.mode)


@router.put("/worlds/{world_id}/paused", **STATE, responses=ERRORS, dependencies=MUTATING)
def set_paused(owner: World, body: s.PausedRequest) -> dict[str, Any]:
    """Pause or resume a real-time world (a paused world is still stepped by ``step``); a world whose record
    is full cannot resume (409)."""
    try:
        return owner.set_paused(body.paused)
    except RecordFull as e:
        raise refused(e) from None


@router.post("/worlds/{world_id}/reset", **STATE, responses=ERRORS, dependencies=MUTATING)
def reset_world(owner: World, body: s.ResetRequest | None = None) -> dict[str, Any]:
    """The world at its start again; the learners keep what they learned."""
    return owner.reset()


@router.delete("/worlds/{world_id}", status_code=204, responses=ERRORS, dependencies=MUTATING)
def delete_world(owner: World, reg: Reg) -> Response:
    """The world, its learners and its record, gone for good."""
    with contextlib.suppress(KeyError):  # deleted meanwhile by another request
        reg.delete(owner.world.id)
    return Response(status_code=204)
