"""A world reaches its learners one way (:mod:`app.worlds.learners`), in this process or on devices, and waits
for devices outside its lock and off the clock that the other real-time worlds share."""

from __future__ import annotations

import threading
import time
from collections.abc import Hashable, Mapping
from typing import Any

from alex import Alex
from app.worlds.device_team import DeviceLearner, DeviceTeam
from app.worlds.learners import Asked, Learner, LocalTeam, Team
from app.ownership.registry import Registry
from devices.topics import Broker
from tests.net import wait_until


class LateTeam(Team):
    """Learners that answer ``after`` seconds late, as devices over a slow broker do (each decides in this
    process once its answer is due)."""

    remote = True

    def __init__(self, learners: Mapping[str, Alex], after: float) -> None:
        self.local = LocalTeam(learners)
        self.after = after
        #: Set once a decision is being waited for; never set: the answers come ``after`` late.
        self.waiting = threading.Event()
        self.never = threading.Event()

    @property
    def learners(self) -> Mapping[str, Learner]:
        return self.local.learners

    def start(self) -> LateTeam:
        return self

    def ask(self, observations: Mapping[str, float], tutor: Mapping[str, Hashable | None],
            last: Mapping[str, Hashable | None], judge: Any = None) -> Asked:
        return LateAnswer(self, observations, tutor, last)

    def put(self, name: str, learner: Alex) -> None:
        self.local.put(name, learner)

    def status(self) -> dict[str, Any]:
        return {"late_s": self.after}


class LateAnswer(Asked):
    waits = True

    def __init__(self, team: LateTeam, *args: Any) -> None:
        super().__init__(*args)
        self.team = team

    def wait(self) -> None:
        self.team.waiting.set()
        self.team.never.wait(self.team.after)  # the devices' answer, ``after`` late

    def applied(self) -> dict[str, Hashable | None]:
        return self.team.local.ask(self.observations, self.tutor, self.last).applied()


def late_devices(after: float):
    """A registry's ``device_team``: every device world's learners answer ``after`` seconds late."""
    return lambda _broker, _world, learners, _folder, **_kw: LateTeam(learners, after)


def test_a_local_team_decides_at_once_as_its_learners_do():
    team = LocalTeam({"a": Alex(seed=1, action_space=(0, 1)), "b": Alex(seed=2, action_space=(0, 1))})
    twins = {"a": Alex(seed=1, action_space=(0, 1)), "b": Alex(seed=2, action_space=(0, 1))}
    for i in range(20):
        obs, tutor = {"x": i / 20}, {"a": i % 2, "b": None if i > 10 else 1}
        asked = team.ask(obs, tutor, {})
        assert not asked.waits
        asked.wait()
        assert asked.applied() == {n: twins[n].step(obs, tutor[n]) for n in twins}
    assert [a.to_dict() for a in team.learners.values()] == [a.to_dict() for a in twins.values()]


def test_in_process_and_device_learners_are_read_through_one_protocol():
    """No broker needed: the device team's link never connects; its learner reads its copy."""
    team = DeviceTeam(Broker.parse("mqtt://127.0.0.1:1"), "w", {"motor": Alex(seed=3, action_space=(-1, 0, 1))}, None)
    try:
        device = team.learners["motor"]
        assert isinstance(Alex(), Learner) and isinstance(device, Learner)
        assert "__getattr__" not in vars(DeviceLearner)  # no proxying: each member is its own
        assert device.action_space == frozenset({-1, 0, 1}) and device.agent_count == 0 and device.last_decision is None
        assert device.propose({"position": 0.0}) is None
        assert device.to_dict() == Alex(seed=3, action_space=(-1, 0, 1)).to_dict()
    finally:
        team.link.close()


def test_twenty_real_time_worlds_keep_their_rate_beside_four_device_worlds_answering_200_ms_late():
    """Before, a device world waited for its devices on the shared clock's threads and under its lock:
    four slow device worlds stalled every real-time world. Now each waits on a thread of its own, with
    its lock free: the twenty others keep their 20 decisions a second (within 10%), the slow worlds can
    be read while their devices think, and they decide when the answers come."""
    registry = Registry(store=None, max_worlds=24, broker=Broker.parse("mqtt://127.0.0.1:1"), spawn_devices=False,
                        device_team=late_devices(0.2))
    try:
        fast = [registry.create("mountain_car", seed=i, realtime=True) for i in range(20)]
        slow = [registry.create("mountain_car", seed=i, realtime=True, devices=True) for i in range(4)]
        for owner in fast + slow:
            owner.set_mode("autonomy")
        assert wait_until(lambda: all(o.world.team.waiting.is_set() for o in slow))
        start = {id(o): o.world.steps for o in fast}
        t0 = time.monotonic()
        assert wait_until(lambda: min(o.world.steps - start[id(o)] for o in fast) >= 60, timeout=15.0)
        elapsed = time.monotonic() - t0
        rates = [(o.world.steps - start[id(o)]) / elapsed for o in fast]
        assert min(rates) >= 0.9 * fast[0].rate, rates
        for owner in slow:  # read while its devices think (its lock free but for a moment)
            assert owner.lock.acquire(timeout=0.1)
            owner.lock.release()
            assert owner.state()["devices"] == {"late_s": 0.2}
        assert all(o.world.steps >= 3 for o in slow)  # one decision per late answer
        assert all(o.clock is not registry.clock for o in slow) and all(o.clock is registry.clock for o in fast)
    finally:
        registry.stop()
