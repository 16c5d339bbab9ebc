"""A world kind's view (:class:`app.worlds.View`) drawn in the viser scene.

Every kind is drawn from its own declaration: the fixed scenery once, the moving shapes of
:meth:`app.worlds.World.drawing` at each refresh, all in the scene's ground plane (``z`` up, towards the
camera), scaled so that the drawing's bounds fill :data:`SIZE` x :data:`SIZE` scene units from the origin
(the policy map sits beside it). A side view (the car on its hill) is drawn the same way: its ``y`` is
height, seen from the front.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import viser

from ..worlds.world import Shape, View

SIZE = 2.0
CIRCLE_SIDES = 24
LAYER = 0.002  # height between shapes drawn one over the other
#: Creation marks are drawn one per cell of this side (scene units: 1.25% of the view), full colour from
#: this many agents made in a cell.
MARK_CELL = 0.025
MARK_FULL = 6


def rgb(colour: str) -> tuple[int, int, int]:
    """``#rrggbb`` as viser's (r, g, b)."""
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16)


class SceneDrawer:
    """Draws one view; :meth:`show` puts a world's moving shapes over it."""

    def __init__(self, scene: viser.SceneApi, view: View) -> None:
        self.scene = scene
        self.viewpoint = view.viewpoint
        x0, y0, x1, y1 = view.bounds
        self.origin = (x0, y0)
        self.scale = SIZE / max(x1 - x0, y1 - y0)
        self._moving = 0
        #: The scene's nodes by name, as last drawn.
        self.handles: dict[str, Any] = {}
        #: Per node, what it was made with (its kind, colour, width; a mesh's vertex count: its faces
        #: follow from it) and the points it holds:
        #: a node drawn again with the same points is left alone, and one whose points only moved gets
        #: them (an update of its geometry) instead of being made anew. Making every moving node anew 20
        #: times a second kept a browser without a GPU so busy that switching worlds took seconds.
        self._made: dict[str, tuple[Any, np.ndarray]] = {}
        scene.reset()
        # A flat drawing, lit flat: no shadows and no environment map. Both cost a browser without a GPU
        # most of a core while the world moved (its WebGL in software: 0.65 of a core for the arena, 0.2
        # without them), which slowed everything else on the page; and the map's light washed out the
        # kinds' declared colours.
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(None)
        for i, shape in enumerate(view.scenery):
            self._draw(f"/world/scenery/{i}", shape, LAYER * i)
        self._top = LAYER * (len(view.scenery) + 1)

    def at(self, x: float, y: float) -> tuple[float, float]:
        """A point of the drawing in the scene."""
        return (x - self.origin[0]) * self.scale, (y - self.origin[1]) * self.scale

    def show(self, shapes: Sequence[Shape]) -> None:
        for i, shape in enumerate(shapes):
            self._draw(f"/world/moving/{i}", shape, self._top + LAYER * i)
        for i in range(len(shapes), self._moving):  # fewer shapes than last time: the rest go
            name = f"/world/moving/{i}"
            self.handles.pop(name).remove()
            self._made.pop(name, None)
        self._moving = len(shapes)

    def path(self, name: str, points: Iterable[tuple[float, float]], colour: tuple[int, int, int],
             width: float) -> None:
        """A polyline through places of the world (its trail), ``width`` in scene units."""
        pts = np.array([self.at(x, y) for x, y in points], dtype=float)
        if len(pts) < 2:
            return
        z = np.full((len(pts) - 1, 1), self._top - LAYER / 2)
        segments = np.stack([np.hstack([pts[:-1], z]), np.hstack([pts[1:], z])], axis=1)
        self._lines(name, segments, colour, width)

    def points(self, name: str, places: Sequence[tuple[float, float]], colour: tuple[int, int, int]) -> None:
        """Marks at places of the world (where Context agents were created), one per cell of
        :data:`MARK_CELL` of the drawing, the darker the more were made there: a taught rover's thousand
        marks, one each, covered the arena (rover and box included); aggregated they are the paper's
        Figure 8, agents made where the tutor changed what it did. Drawn under the moving shapes."""
        if not places:
            return
        cells: dict[tuple[int, int], int] = {}
        for x, y in places:
            sx, sy = self.at(x, y)
            key = (int(math.floor(sx / MARK_CELL)), int(math.floor(sy / MARK_CELL)))
            cells[key] = cells.get(key, 0) + 1
        keys = sorted(cells)
        z = self._top - LAYER / 4
        pts = np.array([((i + 0.5) * MARK_CELL, (j + 0.5) * MARK_CELL, z) for i, j in keys], dtype=np.float32)
        counts = np.array([cells[k] for k in keys], dtype=np.float32)
        share = np.clip((counts - 1) / (MARK_FULL - 1), 0.0, 1.0)[:, None]
        light = np.array([235, 215, 240], dtype=np.float32)
        colours = (light + share * (np.array(colour, dtype=np.float32) - light)).astype(np.uint8)
        if self._same(name, ("points", colour, colours.tobytes()), pts):
            return
        if name in self.handles:
            self.handles.pop(name).remove()
        self.handles[name] = self.scene.add_point_cloud(name, pts, colours, point_size=MARK_CELL * 0.8,
                                                        point_shape="circle")

    def _draw(self, name: str, shape: Shape, z: float) -> None:
        kind = shape["shape"]
        if kind == "polygon":
            self._polygon(name, shape["points"], rgb(shape["fill"]), z)
        elif kind == "circle":
            cx, cy, r = shape["x"], shape["y"], shape["r"]
            ring = [(cx + r * math.cos(a), cy + r * math.sin(a))
                    for a in np.linspace(0, 2 * math.pi, CIRCLE_SIDES, endpoint=False)]
            self._polygon(name, ring, rgb(shape["fill"]), z)
        elif kind == "line":
            pts = np.array([(*self.at(x, y), z) for x, y in shape["points"]], dtype=float)
            segments = np.stack([pts[:-1], pts[1:]], axis=1)
            self._lines(name, segments, rgb(shape["stroke"]), shape["width"] * self.scale)
        else:
            raise ValueError(f"no way to draw a {kind!r}")

    def _polygon(self, name: str, points: Any, colour: tuple[int, int, int], z: float) -> None:
        vertices = np.array([(*self.at(x, y), z) for x, y in points], dtype=np.float32)
        if self._same(name, ("mesh", vertices.shape, colour), vertices, "vertices"):
            return
        n = len(vertices)
        faces = np.array([(0, i, i + 1) for i in range(1, n - 1)], dtype=np.uint32)  # a fan: convex shapes
        self.handles[name] = self.scene.add_mesh_simple(name, vertices, faces, color=colour, side="double",
                                                        flat_shading=True, cast_shadow=False, receive_shadow=False)

    def _lines(self, name: str, segments: np.ndarray, colour: tuple[int, int, int], width: float) -> None:
        segments = segments.astype(np.float32)
        if self._same(name, ("lines", colour, width), segments, "points"):  # (any number of segments)
            return
        self.handles[name] = self.scene.add_line_segments(name, segments, colour, thickness=width)

    def _same(self, name: str, made: Any, points: np.ndarray, prop: str | None = None) -> bool:
        """Whether node ``name`` needs no new node: made the same way (then, if its points moved and it
        can take new ones, ``prop``, they are given to it). Otherwise what it will be made with is kept."""
        kept = self._made.get(name)
        if kept is not None and kept[0] == made and name in self.handles:
            if not np.array_equal(kept[1], points):
                if prop is None:
                    self._made[name] = (made, points)
                    return False
                setattr(self.handles[name], prop, points)
                self._made[name] = (made, points)
            return True
        self._made[name] = (made, points)
        return False
