"""A live command is learnt with the frame its person answered (:mod:`app.ownership.reaction`): which frame
that is, how late each tutor answers (estimated from their commands), and what the record keeps of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from alex import Alex
from app.ownership.clock import Clock
from app.ownership.reaction import CANDIDATES_MS, DEFAULT_MS, MIN_SAMPLES, Frames, ReactionEstimate
from sim.arena import OBSERVATIONS, WHEELS, Arena
from sim.tutors import CollectorTutor

from .support import create, record, serve, sync

RATE = 20.0
TICK = 1.0 / RATE


def test_the_frame_answered_is_the_one_on_the_page_a_reaction_time_before() -> None:
    frames = Frames()
    for step in range(10):  # a decision every 250 ms
        frames.add(step, step * 0.25, {"x": float(step)})
    # The page drew step 8 (published at 2.0 s) and has shown it 100 ms: its person answers the frame on its
    # screen a reaction time before, published at or before 2.1 - R.
    assert frames.answered(8, 100, 0).step == 8
    assert frames.answered(8, 100, 100).step == 8
    assert frames.answered(8, 100, 101).step == 7
    assert frames.answered(8, 100, 350).step == 7
    assert frames.answered(8, 100, 351).step == 6
    assert frames.answered(8, 100, 10_000).step == frames.answered(8, 100, 3_000).step  # the oldest kept
    assert frames.answered(None, 100, 250) is None  # the page did not say what it drew
    assert frames.answered(42, 100, 250) is None  # a frame the world does not keep (another episode's)
    frames.clear()
    assert frames.answered(8, 100, 250) is None


def collector_at_the_page(delay: int, steps: int = 1200, seed: int = 0) -> ReactionEstimate:
    """The collector tutor driving the arena from a page that shows each decision 30 ms after it is
    published, answering the frame ``delay`` decisions before the one on its screen; its estimate."""
    arena, tutor = Arena(), CollectorTutor()
    obs, _ = arena.reset(seed=seed)
    frames, estimate = Frames(), ReactionEstimate(OBSERVATIONS, {w: 20.0 for w in WHEELS})
    shown: list[dict[str, float]] = []
    for step in range(steps):
        t = step * Arena.STEP_S
        if step:  # the page has drawn the previous decision for 220 ms when its input is sent
            answered = shown[max(0, len(shown) - 1 - delay)]
            command = dict(zip(WHEELS, tutor(answered)))
            estimate.add(t, command, frames.answering(step - 1, 220, CANDIDATES_MS))
        else:
            command = dict(zip(WHEELS, tutor(obs)))
        frames.add(step, t, obs)
        shown.append(obs)
        obs, *_ = arena.step((command["left"], command["right"]))
    return estimate


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_a_tutors_reaction_time_is_found_from_their_commands(delay: int) -> None:
    """The commands are most consistent with the frames when paired at the tutor's own delay: the estimate
    pairs each command with the frame it answered (one on screen 220 ms, each 250 ms apart)."""
    estimate = collector_at_the_page(delay)
    reaction = estimate.update(1e9, wait=True)
    assert reaction is not None
    # The frame a reaction R pairs with: the one on screen 220 - R ms before the send (250 ms apart).
    assert 220 + 250 * (delay - 1) < reaction <= 220 + 250 * delay, reaction


def test_too_few_commands_make_no_estimate() -> None:
    estimate = collector_at_the_page(1, steps=MIN_SAMPLES // 2)
    assert estimate.update(1e9, wait=True) is None


@pytest.fixture
def client(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr("app.api.routes.live.TELL_EVERY_S", 0.0)
    clock = Clock(manual=True)
    with serve(tmp_path, clock, rates={"mountain_car": RATE}) as c:
        c.clock = clock  # type: ignore[attr-defined]
        yield c


def test_a_live_command_is_learnt_with_the_frame_it_answered_and_the_record_says_which(client: TestClient) -> None:
    clock: Clock = client.clock  # type: ignore[attr-defined]
    wid = create(client, "mountain_car", realtime=True)["id"]
    clock.advance(TICK / 2)
    with client.websocket_connect(f"/api/worlds/{wid}/live") as ws:
        for _ in range(12):  # the car pushed right by a page that says what it drew: 40 ms on screen, 100 ms set
            step = client.get(f"/api/worlds/{wid}").json()["step"]
            ws.send_json({"tutor": {"motor": 1}, "seen": step, "seen_ms": 40, "reaction_ms": 100})
            sync(ws)
            clock.advance(TICK)
        state = client.get(f"/api/worlds/{wid}").json()
        assert state["tutor"]["reaction_ms"] == 100 and state["tutor"]["reaction_set"] is True
        ws.send_json({"tutor": {"motor": -1}})  # a script's input, which says nothing of a frame: its own
        sync(ws)
        clock.advance(TICK)
    steps = record(client, wid)
    paired = [s for s in steps if s["answered"] is not None]
    assert len(paired) >= 10 and all(s["step"] <= 1 or s in paired for s in steps[:-1])
    paired = [s for s in paired if s["step"] >= 2]  # (the first two have fewer frames before them)
    observed = {s["step"]: s["observations"] for s in steps}
    for s in paired:
        # The page showed the decision's own step for 40 ms: 100 ms before, two frames (50 ms apart) back.
        assert s["step"] - s["answered"] == 2 and s["learned"] == observed[s["answered"]], s
    assert steps[-1]["answered"] is None and steps[-1]["learned"] is None
    # A replay of the record learns each command with the frame it was learnt with: the same learner.
    live = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
    replayed = client.post(f"/api/worlds/{wid}/replay", json={})
    assert replayed.status_code == 200
    again = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
    assert again["agents"] == live["agents"]


def test_the_reaction_time_is_estimated_for_the_tutor_and_shown(client: TestClient,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Before a tutor's own is known the world uses the default; a page that does not set one is told the
    estimate in the state's ``tutor``."""
    clock: Clock = client.clock  # type: ignore[attr-defined]
    wid = create(client, "mountain_car", realtime=True)["id"]
    clock.advance(TICK / 2)
    with client.websocket_connect(f"/api/worlds/{wid}/live") as ws:
        step = client.get(f"/api/worlds/{wid}").json()["step"]
        ws.send_json({"tutor": {"motor": 1}, "seen": step, "seen_ms": 10})
        sync(ws)
        clock.advance(TICK)
        tutor = client.get(f"/api/worlds/{wid}").json()["tutor"]
        assert tutor["reaction_ms"] == DEFAULT_MS and tutor["reaction_set"] is False
    owner = client.app.state.registry.get(wid)
    assert len(owner.reactions) == 1 and isinstance(next(iter(owner.reactions.values())), ReactionEstimate)


def test_a_world_taught_through_paired_frames_exports_them_and_teaches_back_the_same_learner(
        client: TestClient, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    from app.datasets import teach_dataset

    clock: Clock = client.clock  # type: ignore[attr-defined]
    wid = create(client, "mountain_car", realtime=True)["id"]
    clock.advance(TICK / 2)
    with client.websocket_connect(f"/api/worlds/{wid}/live") as ws:
        for i in range(30):
            step = client.get(f"/api/worlds/{wid}").json()["step"]
            ws.send_json({"tutor": {"motor": 1 if i % 10 < 6 else -1}, "seen": step, "seen_ms": 40,
                          "reaction_ms": 100})
            sync(ws)
            clock.advance(TICK)
    assert client.put(f"/api/worlds/{wid}/paused", json={"paused": True}).status_code == 200
    r = client.post(f"/api/worlds/{wid}/dataset", json={"dataset_id": "alex/paired-v0"})
    assert r.status_code == 201, r.text
    episode = next(minari.load_dataset("alex/paired-v0").iterate_episodes())
    assert (episode.infos["answered"] >= 0).sum() >= 25
    taught = teach_dataset("alex/paired-v0")
    world = Alex.from_dict(client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json())
    probes = [{"position": p, "velocity": v} for p in np.linspace(-1.2, 0.5, 9) for v in np.linspace(-0.07, 0.07, 7)]
    assert [taught.learners["motor"].propose(x) for x in probes] == [world.propose(x) for x in probes]
