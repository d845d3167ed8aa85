"""Grid path planning: occupancy grids, A* and path shortcutting.

This package knows grids, not controllers: it imports only numpy and scipy.
"""

from planners.anyangle import line_of_sight, shortcut
from planners.astar import HEURISTICS, GridPath, NoPathError, astar, path_length
from planners.grid import OccupancyGrid
from planners.maps import MapError, ScenEntry, read_scen

__all__ = [
    "HEURISTICS",
    "GridPath",
    "MapError",
    "NoPathError",
    "OccupancyGrid",
    "ScenEntry",
    "astar",
    "line_of_sight",
    "path_length",
    "read_scen",
    "shortcut",
]
