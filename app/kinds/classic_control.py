"""The common part of the kinds on Gymnasium's classic-control environments (no kind itself: no ``WORLD``).

A kind here declares its environment (``env_id``, ``max_steps``), its controls and signals, how its
learners' actions become the environment's (:meth:`ClassicWorld.env_action`) and how it is drawn; the
stepping, the end of an episode and persistence are :class:`sim.classic_control.ClassicControl`'s.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from typing import Any, ClassVar

from sim.classic_control import ClassicControl

from ..worlds.world import World


class ClassicWorld(World, abstract=True):
    """A world on one of Gymnasium's classic-control environments (see the module docstring)."""

    #: Gymnasium's id of the environment.
    env_id: ClassVar[str] = ""
    #: Its time limit in steps (``None``: the registered one; ``0``: none, the world goes on until reset).
    max_steps: ClassVar[int | None] = 0

    def __init_subclass__(cls, abstract: bool = False, **kwargs: Any) -> None:
        super().__init_subclass__(abstract=abstract, **kwargs)
        if not abstract and not cls.env_id:
            raise TypeError(f"{cls.kind}: a classic-control kind names its Gymnasium env_id")

    def __init__(self, world_id: str, seed: int | None = None, realtime: bool = False) -> None:
        self.env = ClassicControl(self.env_id, self.signals, self.max_steps)
        super().__init__(world_id, seed, realtime)
        self.reset()

    def env_action(self, actions: Mapping[str, Hashable | None]) -> Any | None:
        """The environment's action for the learners' ``actions`` (``None``: no action, the world waits:
        a kind with no rest action, such as the cart-pole, has nothing to do for an idle learner)."""
        raise NotImplementedError

    def advance(self, actions: Mapping[str, Hashable | None], parts: int = 1) -> None:
        action = self.env_action(actions)
        if action is not None:
            self.observations, reward, *_ = self.env.step(action)
            self.reward += reward

    @property
    def terminated(self) -> bool:
        return self.env.terminated

    @property
    def truncated(self) -> bool:
        return self.env.truncated

    def env_state(self) -> dict[str, Any]:
        return {"state": self.env.state, "observations": dict(self.observations), "episode_steps": self.env.steps,
                "terminated": self.env.terminated, "actions": dict(self.actions)}

    def restore_env(self, state: Mapping[str, Any]) -> None:
        self.env.reset(seed=self.seed)
        self.env.restore(state["state"], state["observations"], int(state.get("episode_steps", 0)),
                         bool(state.get("terminated", False)))
        self.observations = dict(self.env.observation)
        self.actions = self.saved_actions(state)
