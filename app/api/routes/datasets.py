"""A world's recorded episodes as a Minari dataset (``app.datasets``)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, HTTPException

from ...datasets import DatasetError, DatasetExists, MinariMissing, NothingToExport
from .. import schemas as s
from ..security import require_token
from .deps import ERRORS, World

router = APIRouter(tags=["record"])


@router.post("/worlds/{world_id}/dataset", status_code=201, response_model=s.DatasetExported,
             responses={**ERRORS, 501: {"model": s.Error, "description": "Minari is not installed"}},
             dependencies=[Depends(require_token)])
def export_dataset(owner: World, body: s.DatasetRequest) -> dict[str, Any]:
    """Write the world's recorded episodes as a Minari dataset under the server's Minari data root: one
    Minari episode per recorded one, with rewards, terminations and truncations, and per step whether a
    tutor acted (409: nothing recorded, or the id is taken; 422: not a Minari id; nothing is written)."""
    try:
        return owner.export_dataset(body.dataset_id).to_json()
    except KeyError as e:
        raise HTTPException(409, detail=e.args[0]) from None
    except MinariMissing as e:
        raise HTTPException(501, detail=str(e)) from None
    except (DatasetExists, NothingToExport) as e:
        raise HTTPException(409, detail=str(e)) from None
    except DatasetError as e:
        raise HTTPException(422, detail=str(e)) from None
