"""Two wheels, one command: a world of several learners judges their joint proposal against the commands
the tutor gave, and when it is none of them tells each learner so, which then follows the nearest
demonstrated situation (:meth:`app.worlds.World.judge`, :meth:`alex.Alex.step`'s ``follow``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.kinds import make_world
from app.kinds.arena import ArenaWorld

from .support import create, record, serve, step


def test_the_world_judges_a_joint_proposal_by_the_commands_the_tutor_gave() -> None:
    world = make_world("arena", "a", seed=0)
    assert world.judge({"left": 100.0, "right": 100.0}) is False  # nothing shown yet: the world asks nothing
    world.decided(world.ask({"left": 100.0, "right": 50.0}))  # a command given for both wheels
    world.decided(world.ask({"left": 100.0, "right": None}))  # one wheel only: no joint command
    assert world.shown == {(100.0, 50.0)}
    assert world.judge({"left": 90.0, "right": 60.0})  # within each wheel's tolerance (20)
    assert not world.judge({"left": 100.0, "right": 100.0})
    assert not world.judge({"left": None, "right": 50.0})


def test_in_autonomy_the_rovers_wheels_pair_into_commands_the_tutor_gave_and_a_replay_says_the_same(
        tmp_path: Path) -> None:
    tutor = ArenaWorld.scripted_tutor()
    with serve(tmp_path) as client:
        wid = create(client, "arena")["id"]
        state = client.get(f"/api/worlds/{wid}").json()
        for _ in range(600):  # two and a half minutes of the collector's demonstration
            state = step(client, wid, tutor(state["observations"]))
        for _ in range(3):
            client.post(f"/api/worlds/{wid}/step", json={"steps": 200})  # ALEX alone
        steps = record(client, wid)
        shown = np.array(sorted({(s["applied"]["left"], s["applied"]["right"]) for s in steps
                                 if s["tutor"]["left"] is not None}))
        alone = [s for s in steps if s["tutor"]["left"] is None]
        pairs = np.array([[s["applied"]["left"], s["applied"]["right"]] for s in alone])
        unshown = ~(np.abs(pairs[:, None, :] - shown[None, :, :]) <= 20 + 1e-9).all(axis=2).any(axis=1)
        assert unshown.mean() <= 0.01, unshown.mean()
        assert any(s["followed"] for s in alone)  # the world had to tell them, now and then
        before = {n: client.get(f"/api/worlds/{wid}/learners/{n}/snapshot").json() for n in ("left", "right")}
        assert client.post(f"/api/worlds/{wid}/replay", json={}).status_code == 200
        for n in ("left", "right"):
            assert client.get(f"/api/worlds/{wid}/learners/{n}/snapshot").json()["agents"] == before[n]["agents"]
