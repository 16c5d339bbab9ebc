"""The REST routes and the live WebSocket, a router per resource (each its tag in ``/docs``).

Every route goes through the world's owner. Errors: 404 for an unknown world or learner, 422 for input
that does not fit (the model's constraints, or the world's learners and actions), 409 for a request the
world cannot take now (done, too many worlds), 401 without the server's token, 503 for a change while
the database cannot be written; always a JSON ``detail``, and a refused request changes nothing.
"""

from __future__ import annotations

from fastapi import APIRouter

from . import datasets, episodes, health, kinds, learners, live, record, views, worlds

router = APIRouter(prefix="/api")
for _part in (health, kinds, worlds, learners, record, episodes, datasets, live, views):
    router.include_router(_part.router)

__all__ = ["router"]
