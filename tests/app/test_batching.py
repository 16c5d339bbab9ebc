"""What waits to be saved: a learner that was taught goes with the next batch; one that only acted, every
``SNAPSHOT_EVERY_S``, and less often the more agents it holds (writing it costs its size)."""

from __future__ import annotations

import time

import pytest

from alex import Alex
from app.ownership.batching import SNAPSHOT_AGENTS, SNAPSHOT_EVERY_S, Pending
from app.kinds import make_world


def acted(pending: Pending, world, seconds_ago: float) -> None:
    pending.record(world.step(world.check_tutor(None)), world)  # the learner acts: nothing taught
    pending.saved_at = time.monotonic() - seconds_ago


def test_a_taught_learner_goes_with_the_next_batch() -> None:
    world = make_world("mountain_car", "w", seed=0)
    pending = Pending("w")
    pending.record(world.step(world.check_tutor({"motor": 1})), world)
    batch = pending.batch(world, paused=False)
    assert batch.snapshots is not None and len(batch.records) == 1 and batch.env is not None


def test_a_record_completed_after_its_batch_is_written_again_and_one_still_waiting_is_replaced() -> None:
    world = make_world("mountain_car", "w", seed=0)
    pending = Pending("w")
    first = pending.record(world.decide(world.check_tutor({"motor": 1})), world)  # a real-time period begun
    assert pending.batch(world, paused=False, open_seq=first).records[0].reward == 0.0  # it went, incomplete
    world.advance(world.actions)
    done = world.finish()
    pending.complete(first, done)
    second = pending.record(world.decide(world.check_tutor({"motor": 1})), world)
    world.advance(world.actions)
    pending.complete(second, world.finish())
    batch = pending.batch(world, paused=False)
    assert batch.rewrites == [(0, done)] and done.reward < 0
    assert [r.step for r in batch.records] == [1] and batch.records[0].reward < 0 and batch.first_seq == 1


def test_an_acting_learner_is_saved_every_so_often_and_less_often_the_bigger_it_is(
        monkeypatch: pytest.MonkeyPatch) -> None:
    world = make_world("mountain_car", "w", seed=0)
    pending = Pending("w")
    acted(pending, world, SNAPSHOT_EVERY_S / 2)
    assert pending.batch(world, paused=False).snapshots is None
    acted(pending, world, SNAPSHOT_EVERY_S + 1)
    assert pending.batch(world, paused=False).snapshots is not None
    # A learner of 5 x SNAPSHOT_AGENTS agents: every 5 x SNAPSHOT_EVERY_S.
    monkeypatch.setattr(Alex, "agent_count", property(lambda self: 5 * SNAPSHOT_AGENTS))
    acted(pending, world, SNAPSHOT_EVERY_S + 1)
    assert pending.batch(world, paused=False).snapshots is None
    acted(pending, world, 5 * SNAPSHOT_EVERY_S + 1)
    assert pending.batch(world, paused=False).snapshots is not None
    # Taught, it goes at once whatever its size.
    pending.record(world.step(world.check_tutor({"motor": -1})), world)
    assert pending.batch(world, paused=False).snapshots is not None
