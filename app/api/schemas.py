"""The API's request and response models: their constraints are the first line of input checking.

Numbers are strict (a JSON string is not a number here) and must be finite; unknown fields are refused.
What depends on a world (which learners it has, which actions they take) is checked by the world
itself and refused with the same 422.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Optional

from pydantic import (AllowInfNan, BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StringConstraints,
                      create_model)

from ..kinds import KINDS, WORLDS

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
    kind: Literal[KINDS]  # type: ignore[valid-type]  (every kind of app.kinds)
    seed: Annotated[StrictInt, Field(ge=0, le=MAX_SEED)] | None = None
    realtime: StrictBool = False
    devices: StrictBool = Field(False, description="its learners are alex-device processes on the server's MQTT "
                                                   "broker (alex-server --broker), not in the server")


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


class ForgetRequest(Request):
    learner: Name | None = None


class LiveMessage(Request):
    """What a live tutor sends over the WebSocket: what its person holds now (``null``: nothing; a
    learner left out or ``null``: its control not held), what with, and whether to take the controls
    over from the page tutoring; what the page had drawn (``seen``: the step of the last state it drew,
    ``seen_ms``: how long that state had been on its screen) and, if its person set one, their reaction
    time (``reaction_ms``; else it is estimated from their commands): a command is learnt with the frame it
    answered."""

    tutor: TutorInput | None = None
    source: Annotated[str, StringConstraints(min_length=1, max_length=32)] | None = None
    take: StrictBool = False
    seen: Annotated[StrictInt, Field(ge=0, le=2**53)] | None = None
    seen_ms: Annotated[Number, Field(ge=0, le=60_000)] | None = None
    reaction_ms: Annotated[Number, Field(ge=0, le=2_000)] | None = None


# -- responses ----------------------------------------------------------------------------------------------


class Error(BaseModel):
    detail: str


class Tutoring(BaseModel):
    by: str = Field(description="the connection tutoring (each live connection is told its own name)")
    source: str | None = Field(description="what it drives with, as the page says: keyboard, pads, gamepad")
    holding: bool = Field(description="a control is held now (else hands off, for a few seconds)")
    reaction_ms: int | None = Field(None, description="how late its commands answer what its page showed, as "
                                                      "they are learnt (estimated from its commands, or set)")
    reaction_set: bool = Field(False, description="its person set the reaction time (else it is estimated)")


class DevicesState(BaseModel):
    broker: str = Field(description="the broker's URL (no password)")
    world: str = Field(description="the world's name on the broker (topics alex/<world>/...)")
    deadline_s: float = Field(description="a decision later than this keeps the learner's last command")
    late: dict[str, int] = Field(description="per learner, the decisions that came too late (or never)")
    offline_steps: int = Field(description="decisions taken while the broker was away")
    online: dict[str, bool] = Field(description="per learner, whether its device says it is online")
    connected: bool = Field(description="whether the server is connected to the broker now")


class CommonState(BaseModel):
    id: str
    kind: str
    seed: int
    realtime: bool
    step: int
    done: bool
    mode: str
    paused: bool
    paused_after_restart: bool = Field(False, description="paused at start-up because it was left in autonomy "
                                       "(it would have driven by itself): resume it to go on")
    rate: float = Field(description="decisions per second when real-time")
    observations: dict[str, float] = Field(description="the learners' current inputs")
    actions: dict[str, float | int | None] = Field(description="per learner, the action last applied")
    learners: list[str]
    agents: dict[str, int] = Field(description="per learner, how many Context agents live")
    caption: str = Field("", description="a line on where the world is")
    tutor: Tutoring | None = Field(None, description="the live connection holding the controls, if any")
    unsure: list[str] = Field(default_factory=list, description="learners whose last decision found no valid or "
                                                                "validable agent: ALEX asks the tutor")
    waiting: bool = Field(False, description="real time, in demonstration, with no control held: the world "
                                             "waits for its tutor")
    episode: int = Field(0, description="the episode the next recorded step belongs to")
    devices: DevicesState | None = Field(None, description="a device world's link to its learners' devices "
                                                           "(null: the learners are in the server)")
    drawing: list[dict[str, Any]] | None = Field(
        None, description="live states only (WebSocket): what moves, as 2-D shapes over the kind's scenery "
                          "(GET /api/kinds)")


def _kind_fields() -> dict[str, Any]:
    """Every kind's own fields (``World.fields``), each optional: a state has its own kind's only."""
    fields: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for kind, cls in WORLDS.items():
        for name, tp in cls.fields.items():
            if name in CommonState.model_fields or (name in fields and fields[name][0] != Optional[tp]):
                raise TypeError(f"world kind {kind!r}: field {name!r} clashes with {owner.get(name, 'the common state')}")
            fields[name] = (Optional[tp], Field(None, description=f"{cls.title} only"))
            owner[name] = f"kind {kind!r}'s"
    return fields


#: A world's state: the common fields, and its kind's (``World.fields``).
WorldState = create_model("WorldState", __base__=CommonState, **_kind_fields())


class Kind(BaseModel):
    """A kind of world as it declares itself (:meth:`app.worlds.World.describe`)."""

    kind: str
    title: str
    signals: list[str]
    units: dict[str, str] = Field(default_factory=dict, description="the signals' units, where they have one")
    rate: float = Field(description="decisions per second in real time, by default")
    parts: int = Field(description="a real-time decision period is shown this many times")
    policy_axes: list[str]
    rest: dict[str, float | int | None] = Field(description="each learner's action with its control untouched "
                                                            "(null: it has none, and waits for an action)")
    controls: dict[str, dict[str, Any]] = Field(description="per learner, its control (type choice or amount)")
    view: dict[str, Any] = Field(description="bounds (x0, y0, x1, y1), viewpoint and the fixed scenery's shapes")
    arcade: list[str] | None = Field(None, description="a differential drive's (left, right) learners: the drive "
                                                       "page's arcade mode mixes forward and turn into them")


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
    episode: int = 0
    mode: str | None = Field(None, description="the world's mode at this step (null: recorded before modes were)")
    tally: dict[str, int] = Field(default_factory=dict)
    reward: float = Field(0.0, description="what the simulation gave for the applied actions over the step's period")
    terminated: bool = Field(False, description="the step ended the simulation's episode in a terminal state")
    truncated: bool = Field(False, description="the step ended the simulation's episode at its time limit")
    answered: int | None = Field(None, description="the step of the frame a live tutor's command answered, which "
                                                   "the learners learnt it with (null: this step's own)")
    learned: dict[str, float] | None = Field(None, description="the observations the learners learnt this step "
                                                               "with, when not its own (the frame answered)")
    created: list[str] = Field(default_factory=list, description="the learners that created a Context agent here")
    followed: bool = Field(False, description="the learners' joint proposal was no command the tutor gave: told "
                                              "so, they followed the nearest demonstrated situation")


class Episode(BaseModel):
    """A stretch of the record between two resets or pauses."""

    episode: int
    current: bool = Field(description="the episode being recorded now")
    steps: int = Field(description="recorded decisions")
    seconds: float | None = Field(description="its length in real time (null for a world stepped by hand)")
    first_step: int
    last_step: int
    demonstrated: int = Field(description="decisions a tutor gave in demonstration mode")
    corrected: int = Field(description="decisions a tutor corrected in autonomy")
    tally: dict[str, int] = Field(description="what the kind counts over the episode, such as boxes")


class DemonstrationPage(BaseModel):
    total: int
    offset: int
    limit: int
    steps: list[DemonstrationStep]


Snapshot = dict[str, Any]
Health = dict[Literal["status"], Literal["ok"]]


class ClockState(BaseModel):
    """``GET /api/clock``: how the real-time worlds are kept on time."""

    threads: int
    late_ms: dict[Literal["p50", "p99", "max"], float] = Field(description="recent ticks, after their due time")
    retried: int = Field(description="ticks that found their world busy, tried again a moment later")
    dropped: int = Field(description="ticks given up: the world more than a period behind")
    ticks: dict[str, int] = Field(description="per real-time world, the ticks it was given since it started")


class Failing(BaseModel):
    """``GET /api/health`` when the database cannot be written."""

    status: Literal["failing"]
    detail: str


class DatasetRequest(Request):
    dataset_id: Annotated[str, StringConstraints(min_length=1, max_length=200)] = Field(
        description="Minari's (namespace/)name-v(version), such as alex/mountain-car-v0")


class DatasetExported(BaseModel):
    """A world's record written as a Minari dataset."""

    dataset_id: str
    path: str = Field(description="where it is, under Minari's data root (MINARI_DATASETS_PATH)")
    episodes: int
    steps: int
