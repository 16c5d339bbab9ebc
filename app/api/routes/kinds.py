"""``GET /api/kinds``: the kinds of world, as each declares itself (what the drive page builds its
controls and its drawing from)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from .. import schemas as s
from ...kinds import WORLDS

router = APIRouter(tags=["kinds"])


@router.get("/kinds", response_model=list[s.Kind])
def list_kinds() -> list[dict[str, Any]]:
    """Every kind a world may be created as: its learners' controls, signals, rate, rest action, policy-map
    axes and view (bounds, viewpoint, the fixed scenery as 2-D shapes)."""
    return [cls.describe() for cls in WORLDS.values()]
