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
