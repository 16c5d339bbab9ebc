"""What waits to be saved: the records go with the next batch, never a snapshot; a learner that was taught
is due to be saved every ``SNAPSHOT_TAUGHT_S``, one that only acted every ``SNAPSHOT_EVERY_S``, each less
often the more agents it holds (writing it costs its size)."""

from __future__ import annotations

import time

import pytest

from alex import Alex
from app.ownership.batching import SNAPSHOT_AGENTS, SNAPSHOT_EVERY_S, SNAPSHOT_TAUGHT_S, Pending
from app.kinds import make_world


def acted(pending: Pending, world, seconds_ago: float) -> None:
    pending.record(world.step(world.check_tutor(None)), world)  # the learner acts: nothing taught
    pending.saved_at = time.monotonic() - seconds_ago


def test_a_taught_learner_is_due_within_its_time_and_its_records_go_at_once() -> None:
    world = make_world("mountain_car", "w", seed=0)
    now = [100.0]
    pending = Pending("w", now=lambda: now[0])
    assert not pending.snapshot_due(world)  # nothing done
    pending.record(world.step(world.check_tutor({"motor": 1})), world)
    batch = pending.batch(world, paused=False)
    assert len(batch.records) == 1 and batch.env is not None and pending.next_seq == 1
    assert not pending.snapshot_due(world)
    now[0] += SNAPSHOT_TAUGHT_S
    assert pending.snapshot_due(world)
    pending.snapshot_taken()
    assert not pending.snapshot_due(world)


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
    assert not pending.snapshot_due(world)
    acted(pending, world, SNAPSHOT_EVERY_S + 1)
    assert pending.snapshot_due(world)
    # A learner of 5 x SNAPSHOT_AGENTS agents: every 5 x SNAPSHOT_EVERY_S.
    monkeypatch.setattr(Alex, "agent_count", property(lambda self: 5 * SNAPSHOT_AGENTS))
    acted(pending, world, SNAPSHOT_EVERY_S + 1)
    assert not pending.snapshot_due(world)
    acted(pending, world, 5 * SNAPSHOT_EVERY_S + 1)
    assert pending.snapshot_due(world)
    # Taught, it is due sooner, as much sooner per agent.
    pending.record(world.step(world.check_tutor({"motor": -1})), world)
    pending.saved_at = time.monotonic() - 5 * SNAPSHOT_TAUGHT_S - 0.01
    assert pending.snapshot_due(world)
    pending.saved_at = time.monotonic() - 4 * SNAPSHOT_TAUGHT_S
    assert not pending.snapshot_due(world)
