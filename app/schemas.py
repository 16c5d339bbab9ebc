"""The API's request and response models: their constraints are the first line of input checking.

Numbers are strict (a JSON string is not a number here) and must be finite; unknown fields are refused.
What depends on a world (which learners it has, which actions they take) is checked by the world
itself and refused with the same 422.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StringConstraints

#: Bounds on what one request may ask for.
MAX_STEPS_PER_CALL = 1000
MAX_GRID = 100
MAX_PAGE = 1000
MAX_SEED = 2**31 - 1

Name = Annotated[str, StringConstraints(min_length=1, max_length=64)]
Number = StrictInt | Annotated[StrictFloat, AllowInfNan(False)]
Action = Number | None
TutorInput = Annotated[dict[Name, Action], Field(max_length=8)]


class Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class CreateWorld(Request):
    kind: Literal["mountain_car", "arena"]
    seed: Annotated[StrictInt, Field(ge=0, le=MAX_SEED)] | None = None
    realtime: StrictBool = False


class StepRequest(Request):
    steps: Annotated[StrictInt, Field(ge=1, le=MAX_STEPS_PER_CALL)] = 1
    tutor: TutorInput | None = None


class ModeRequest(Request):
    mode: Literal["demonstration", "autonomy"]


class PausedRequest(Request):
    paused: StrictBool


class ResetRequest(Request):
    pass


class ReplayRequest(Request):
    learner: Name | None = None


class LiveMessage(Request):
    """What a live tutor sends over the WebSocket."""

    tutor: TutorInput | None = None


# -- responses ----------------------------------------------------------------------------------------------


class Error(BaseModel):
    detail: str


class Point(BaseModel):
    x: float
    y: float


class Pose(Point):
    heading: float


class WorldState(BaseModel):
    id: str
    kind: str
    seed: int
    realtime: bool
    step: int
    done: bool
    mode: str
    paused: bool
    rate: float = Field(description="decisions per second when real-time")
    observations: dict[str, float] = Field(description="the learners' current inputs")
    actions: dict[str, float | int | None] = Field(description="per learner, the action last applied")
    learners: list[str]
    agents: dict[str, int] = Field(description="per learner, how many Context agents live")
    position: float | None = None
    velocity: float | None = None
    boxes: int | None = None
    time_s: float | None = None
    rover: Pose | None = None
    box: Point | None = None


class Range(BaseModel):
    lo: float
    hi: float
    validable_lo: float
    validable_hi: float


class Agent(BaseModel):
    id: int
    action: float | int | str
    confidence: float
    selections: int
    created_at: int
    ranges: dict[str, Range]


class Policy(BaseModel):
    x: list[float]
    y: list[float]
    actions: list[list[float | int | str | None]] = Field(description="actions[j][i] at (x[i], y[j])")


class DemonstrationStep(BaseModel):
    seq: int
    step: int
    observations: dict[str, float]
    tutor: dict[str, float | int | None]
    applied: dict[str, float | int | None]
    feedback: dict[str, str]


class DemonstrationPage(BaseModel):
    total: int
    offset: int
    limit: int
    steps: list[DemonstrationStep]


Snapshot = dict[str, Any]
Health = dict[Literal["status"], Literal["ok"]]


class Failing(BaseModel):
    """``GET /api/health`` when the database cannot be written."""

    status: Literal["failing"]
    detail: str
