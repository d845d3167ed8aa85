"""Obstacles seen by the controller: their geometry (what the MPC asks of them is
:mod:`linmpc.constraints`).

Three kinds: a disc (:class:`Circle`), which may move at constant velocity; an axis-aligned box
(:class:`Box`); a convex polygon (:class:`Polygon`). For a point p, each obstacle gives its
nearest surface point q, the unit normal n from q towards p and the clearance ``|p - q|``
(negative inside), and the half-plane tangent there, grown by the robot's radius and margin:
``n' p >= n' q + r_robot + margin`` (each group's ``tangents``).

The package, a module each:

- :mod:`~linmpc.obstacles.base`: the :class:`Obstacle` protocol, and a kind's group of packed
  arrays (:class:`~linmpc.obstacles.base.Group`);
- :mod:`~linmpc.obstacles.points`: obstacle points as a sensor gives them (a cloud, a laser
  scan), and the few lines that bound the free space among them;
- :mod:`~linmpc.obstacles.circle`, :mod:`~linmpc.obstacles.box`,
  :mod:`~linmpc.obstacles.polygon`: each kind, its geometry vectorised, its CasADi distance for
  the NMPC and its cells for the planner;
- :mod:`~linmpc.obstacles.set`: :class:`ObstacleSet`, the kinds' groups in one column order,
  and :mod:`~linmpc.obstacles.window`, the spatial window that skips what is out of reach;
- :mod:`~linmpc.obstacles.distance`: least clearances in bounded memory;
- :mod:`~linmpc.obstacles.nlp`: what the NMPC's smooth distances share;
- :mod:`~linmpc.obstacles.raster`: the planner's raster.
"""

from linmpc.obstacles.base import Obstacle
from linmpc.obstacles.box import Box
from linmpc.obstacles.circle import Circle
from linmpc.obstacles.nlp import SHARPNESS
from linmpc.obstacles.points import LaserScan, Points
from linmpc.obstacles.polygon import Polygon
from linmpc.obstacles.set import KINDS, ObstacleSet

__all__ = [
    "KINDS",
    "SHARPNESS",
    "Box",
    "Circle",
    "LaserScan",
    "Obstacle",
    "ObstacleSet",
    "Points",
    "Polygon",
]
