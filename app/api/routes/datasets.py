"""A world's recorded episodes as a Minari dataset (``app.datasets``)."""

from __future__ import annotations

import asyncio
from typing import Any

from fastapi import APIRouter, Depends, HTTPException, Request

from ...datasets import DatasetError, DatasetExists, MinariMissing, NothingToExport
from .. import schemas as s
from ..security import require_token
from .deps import ERRORS, World

router = APIRouter(tags=["record"])

#: Seconds a client refused for an export under way is told to wait (``Retry-After``).
RETRY_AFTER_S = 5


@router.post("/worlds/{world_id}/dataset", status_code=201, response_model=s.DatasetExported,
             responses={**ERRORS, 501: {"model": s.Error, "description": "Minari is not installed"}},
             dependencies=[Depends(require_token)])
async def export_dataset(owner: World, body: s.DatasetRequest, request: Request) -> dict[str, Any]:
    """Write the world's recorded episodes as a Minari dataset under the server's Minari data root: one
    Minari episode per recorded one, with rewards, terminations and truncations, and per step whether a
    tutor acted (409: nothing recorded, or the id is taken; 422: not a Minari id; 503: another export is
    under way, one runs at a time; nothing is written).

    An export reads and writes the whole record (a million steps at most): it runs in a thread of its own,
    never on the threads every other route shares, and the server runs one at a time, so that health, the
    live streams and the worlds never wait behind a queue of exports."""
    gate = request.app.state.exports
    if not gate.acquire(blocking=False):
        raise HTTPException(503, detail="another dataset is being exported: the server writes one at a time; try "
                                        f"again in {RETRY_AFTER_S} s", headers={"Retry-After": str(RETRY_AFTER_S)})

    def export() -> Any:
        try:
            return owner.export_dataset(body.dataset_id)
        finally:  # released when the export is over, even if the client went away before
            gate.release()

    try:
        return (await asyncio.to_thread(export)).to_json()
    except KeyError as e:
        raise HTTPException(409, detail=e.args[0]) from None
    except MinariMissing as e:
        raise HTTPException(501, detail=str(e)) from None
    except (DatasetExists, NothingToExport) as e:
        raise HTTPException(409, detail=str(e)) from None
    except DatasetError as e:
        raise HTTPException(422, detail=str(e)) from None
