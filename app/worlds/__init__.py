"""What a world is: a simulation and the ALEX instances that control its effectors, stepped as one.

- :mod:`app.worlds.world`: :class:`World`, the base a kind declares itself on (controls, signals, view
  and drawing), with its controls (:class:`Choice`, :class:`Amount`) and shapes;
- :mod:`app.worlds.step`: :class:`Step`, the typed record of one decision;
- :mod:`app.worlds.learners`: the one interface to a world's learners (:class:`Team`), in this process;
- :mod:`app.worlds.device_team`: the same, for learners that are ``alex-device`` processes on a broker;
- :mod:`app.worlds.limits`: what a learner put into a world may hold.

The names a kind's module uses are importable from here.
"""

from .step import MODES, Step
from .world import Amount, Choice, Control, Shape, View, World, WorldDone, circle, line, polygon, rectangle

__all__ = ["MODES", "Amount", "Choice", "Control", "Shape", "Step", "View", "World", "WorldDone", "circle",
           "line", "polygon", "rectangle"]
