"""A world's episodes (the record cut at each reset or pause), discarded one at a time; and learners
started afresh."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path

from .. import schemas as s
from .deps import ERRORS, MUTATING, READ_ERRORS, STATE, World, learner

router = APIRouter(tags=["record"])


@router.get("/worlds/{world_id}/episodes", response_model=list[s.Episode], responses=READ_ERRORS)
def episodes(owner: World) -> list[dict[str, Any]]:
    """The recorded episodes, oldest first: length, demonstrated and corrected decisions, and tally."""
    return owner.episodes()


@router.delete("/worlds/{world_id}/episodes/{episode}", **STATE, responses=ERRORS, dependencies=MUTATING)
def discard_episode(owner: World, episode: Annotated[int, Path(ge=0, le=2**53)]) -> dict[str, Any]:
    """Remove an episode from the record; every learner is rebuilt from what remains (a replay)."""
    try:
        return owner.discard(episode)
    except KeyError as e:
        raise HTTPException(404, detail=e.args[0]) from None


@router.post("/worlds/{world_id}/learners/forget", **STATE, responses=ERRORS, dependencies=MUTATING)
def forget(owner: World, body: s.ForgetRequest | None = None) -> dict[str, Any]:
    """Fresh learners (all, or ``learner``): what they learned is gone, the record stays (a replay
    brings it back)."""
    name = body.learner if body else None
    if name is not None:
        learner(name, owner)
    return owner.forget(name)
