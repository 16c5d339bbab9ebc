"""What the routes share: the world and the learner a path names (as dependencies), the guards of every
change, and the documented error answers."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request
from fastapi.responses import JSONResponse

from .. import schemas as s
from ...ownership.owner import RecordFull, WorldOwner
from ...ownership.registry import Registry, TooManyWorlds
from ..security import require_token
from ...worlds.world import WorldDone

ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": s.Error, "description": "the server's access token is missing or wrong"},
    404: {"model": s.Error, "description": "no such world or learner"},
    409: {"model": s.Error, "description": "the world cannot take this now"},
    413: {"model": s.Error, "description": "request body too large"},
    422: {"model": s.Error, "description": "the request does not fit"},
    503: {"model": s.Error, "description": "the database cannot be written: nothing was changed"},
}
READ_ERRORS = {k: ERRORS[k] for k in (404, 422)}
#: A world's state has the fields of its kind only (the other kind's are left out, not null), as the WebSocket
#: pushes it.
STATE: dict[str, Any] = {"response_model": s.WorldState, "response_model_exclude_unset": True}


def as_json(content: Any) -> JSONResponse:
    """A world's state (or a list of them) sent as it is built, for the routes a tutor calls in a loop:
    ``World.state()`` already has exactly the schema's fields (``tests/app/test_openapi_fuzz.py`` checks
    every answer against it), and validating it again cost 14 of the 19 ms of listing 100 worlds."""
    return JSONResponse(content)


def registry(request: Request) -> Registry:
    return request.app.state.registry


Reg = Annotated[Registry, Depends(registry)]


def world(world_id: str, reg: Reg) -> WorldOwner:
    """The owner of the world the path names (404 if there is none)."""
    try:
        return reg.get(world_id)
    except KeyError:
        raise HTTPException(404, detail=f"no world {world_id!r}") from None


World = Annotated[WorldOwner, Depends(world)]


def learner(name: str, owner: World) -> str:
    """The learner the path names, one of the world's (404 if not)."""
    if name not in owner.world.learner_names:
        raise HTTPException(404, detail=f"world {owner.world.id!r} has no learner {name!r}; "
                                        f"its learners are {list(owner.world.learner_names)}")
    return name


Learner = Annotated[str, Depends(learner)]


def writable(request: Request) -> None:
    """A change the database cannot keep is refused (503), not lost."""
    store = request.app.state.registry.store
    why = store.failing() if store is not None else None
    if why is not None:
        raise HTTPException(503, detail=f"{why}: nothing was changed; try again once it can")


def clock_first(reg: Reg) -> None:
    """A scripted change waits while the real-time worlds are late (at most :data:`app.ownership.clock.GIVE_WAY_S`):
    closed-loop REST tutors would otherwise take every cycle the interpreter has from the worlds' loops."""
    reg.clock.give_way()


#: The dependencies of every route that changes something: the token, a database that can keep it, and
#: the real-time worlds served first.
MUTATING = [Depends(require_token), Depends(writable), Depends(clock_first)]


def refused(e: Exception) -> HTTPException:
    """A command's refusal as its answer: 409 for what the world cannot take now, else 422."""
    if isinstance(e, (WorldDone, TooManyWorlds, RecordFull)):
        return HTTPException(409, detail=str(e))
    return HTTPException(422, detail=str(e))
