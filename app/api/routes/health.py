"""``GET /api/health``."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from .. import schemas as s
from .deps import Reg

router = APIRouter(tags=["server"])


@router.get("/health", response_model=s.Health, responses={503: {"model": s.Failing,
                                                                "description": "the database cannot be written"}})
def health(reg: Reg) -> Any:
    """``ok`` when the server can keep what it is taught; 503 naming why when its database cannot be written."""
    why = reg.store.failing() if reg.store is not None else None
    if why is not None:
        return JSONResponse(status_code=503, content={"status": "failing", "detail": why})
    return {"status": "ok"}


@router.get("/clock", response_model=s.ClockState)
def clock(reg: Reg) -> dict[str, Any]:
    """How the real-time worlds are kept on time: the ticks each was given since it started (paused and
    done ones too), how late the recent ticks ran after their due time, and the ticks that found their
    world busy (tried again a moment later) or were dropped (more than a period behind)."""
    c = reg.clock
    return {"threads": c.threads, "late_ms": c.lateness(), "retried": c.retried, "dropped": c.dropped,
            "ticks": {o.world.id: o.ticks for o in reg.owners() if o.world.realtime}}
