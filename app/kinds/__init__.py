"""Every kind of world: one module each, found here by name.

A module of this package that defines ``WORLD``, a subclass of :class:`app.worlds.World`, is a kind; adding
one is adding its file (see :mod:`app.worlds` for what it declares). Nothing else in the server names a
kind.
"""

from __future__ import annotations

import importlib
import pkgutil

from ..worlds.world import World


def _discover() -> dict[str, type[World]]:
    found: dict[str, type[World]] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):  # (``__main__``: the table of kinds)
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        cls = getattr(module, "WORLD", None)
        if cls is None:
            continue
        if not (isinstance(cls, type) and issubclass(cls, World)):
            raise TypeError(f"{module.__name__}.WORLD must be a subclass of app.worlds.World, not {cls!r}")
        if cls.kind in found:
            raise TypeError(f"two modules declare the world kind {cls.kind!r}")
        found[cls.kind] = cls
    return found


#: Every kind of world, by name (in the order of their modules' names).
WORLDS: dict[str, type[World]] = _discover()
KINDS = tuple(WORLDS)
#: The kind a newcomer is offered first (the paper's first experiment: one learner, three buttons), chosen
#: here rather than by the modules' order.
FIRST = "mountain_car"
#: Decisions per second of a real-time world of each kind (each kind's own ``World.rate``).
RATES = {kind: cls.rate for kind, cls in WORLDS.items()}


def make_world(kind: str, world_id: str, seed: int | None = None, realtime: bool = False) -> World:
    """A new world of ``kind`` (one of :data:`KINDS`)."""
    if kind not in WORLDS:
        raise ValueError(f"kind must be one of {list(KINDS)}, not {kind!r}")
    return WORLDS[kind](world_id, seed, realtime)
