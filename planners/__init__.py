"""Grid path planning: occupancy grids, map files, A*, any-angle paths and costmaps.

This package knows grids, not controllers: it imports only numpy and scipy.
"""

from planners.anyangle import (
    drop_repeats,
    line_of_sight,
    shortcut,
    straighten_stairs,
    theta_star,
)
from planners.astar import ENGINES, HEURISTICS, GridPath, NoPathError, astar, path_length
from planners.costmap import inflation_costs
from planners.gaps import Gap, narrowest_gap
from planners.generate import write_scen
from planners.grid import OccupancyGrid
from planners.maps import (
    MapError,
    RosMap,
    ScenEntry,
    read_movingai,
    read_ros_yaml,
    read_scen,
    write_movingai,
    write_ros_map,
)

__all__ = [
    "ENGINES",
    "HEURISTICS",
    "Gap",
    "GridPath",
    "MapError",
    "NoPathError",
    "OccupancyGrid",
    "RosMap",
    "ScenEntry",
    "astar",
    "drop_repeats",
    "inflation_costs",
    "line_of_sight",
    "narrowest_gap",
    "path_length",
    "read_movingai",
    "read_ros_yaml",
    "read_scen",
    "shortcut",
    "straighten_stairs",
    "theta_star",
    "write_movingai",
    "write_ros_map",
    "write_scen",
]
