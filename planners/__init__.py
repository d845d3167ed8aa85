"""Grid path planning: occupancy grids, A* and path shortcutting.

This package knows grids, not controllers: it imports only numpy and scipy.
"""

from planners.anyangle import line_of_sight, shortcut
from planners.astar import HEURISTICS, GridPath, NoPathError, astar, path_length
from planners.grid import OccupancyGrid

__all__ = [
    "HEURISTICS",
    "GridPath",
    "NoPathError",
    "OccupancyGrid",
    "astar",
    "line_of_sight",
    "path_length",
    "shortcut",
]
