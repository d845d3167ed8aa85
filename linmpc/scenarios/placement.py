"""Where the robot may stand: a scenario's start and goal inside the arena and clear of the
known obstacles, and on a map why a point is blocked and the nearest one that is not (see
docs/scenario-format.md)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from linmpc.errors import ScenarioError
from planners import OccupancyGrid

if TYPE_CHECKING:
    from linmpc.scenarios.scenario import Scenario


def check_placement(sc: Scenario) -> None:
    """Start and goal must lie in the arena, and neither disc may touch a known obstacle.

    Parameters
    ----------
    sc : Scenario
        The scenario as read.

    Raises
    ------
    ScenarioError
        The start or the goal where the robot cannot stand; the message says why, and on a
        map the nearest point where it can.
    """
    from linmpc.obstacles import ObstacleSet

    shapes = ObstacleSet(sc.known_obstacles[: len(sc.known_obstacles) - len(sc.map_boxes)])
    names = [
        f"{table}[{i}]"
        for table, items in (
            ("obstacles", sc.obstacles),
            ("rectangles", sc.rectangles),
            ("polygons", sc.polygons),
        )
        for i in range(len(items))
    ] + [f"points[{i}]" for i, cloud in enumerate(sc.points) for _ in range(len(cloud))]
    cells = ObstacleSet(sc.map_boxes)
    x0, y0, x1, y1 = sc.bounds
    r = sc.radius
    for label, (x, y) in (("start", sc.start[:2]), ("goal", sc.goal)):
        if not (x0 + r <= x <= x1 - r and y0 + r <= y <= y1 - r):
            raise ScenarioError(
                f"{sc.source}: {label} ({x:g}, {y:g}) is outside the arena "
                f"[{x0:g}, {x1:g}] x [{y0:g}, {y1:g}] m "
                f"(the robot's {r:g} m disc must fit inside)"
            )
        if len(shapes):
            clear = shapes.clearance([[x, y]], [0.0])[0] - r
            worst = int(clear.argmin())
            if clear[worst] < 0:
                raise ScenarioError(
                    f"{sc.source}: {label} ({x:g}, {y:g}) is inside {names[worst]} (the robot's "
                    f"{r:g} m disc overlaps it by {-clear[worst]:.3g} m)"
                )
        if sc.map_grid is not None and len(cells) and cells.clearance([[x, y]], [0.0]).min() < r:
            fits = sc.map_grid.inflate(r + 0.5 * math.sqrt(2.0) * sc.resolution, border=True)
            raise ScenarioError(
                f"{sc.source}: {label} ({x:g}, {y:g}) {blocked_point(sc.map_grid, fits, x, y, r)}"
            )


def blocked_point(grid: OccupancyGrid, fits: OccupancyGrid, x: float, y: float, r: float) -> str:
    """Why the robot cannot stand at (x, y) on a map, and the nearest point where it can.

    Parameters
    ----------
    grid : OccupancyGrid
        The map (its ``unknown`` mask tells unknown cells from occupied ones).
    fits : OccupancyGrid
        The same grid inflated so that its free cells are where the robot fits.
    x, y : float
        The point, metres.
    r : float
        The robot's radius, metres.
    """
    row, col = grid.cell_of(x, y)
    row = min(max(row, 0), grid.shape[0] - 1)
    col = min(max(col, 0), grid.shape[1] - 1)
    unknown = grid.unknown is not None and bool(grid.unknown[row, col])
    if grid.occupied[row, col]:
        where = (
            "is on an unknown cell of arena.map (arena.unknown decides how those are read)"
            if unknown
            else "is on an occupied cell"
        )
    else:
        where = f"is too close to an occupied cell for the robot's {r:g} m disc"
    rows, cols = grid.shape
    free = fits.nearest_free((row, col), math.hypot(rows, cols) * grid.resolution)
    if free is None:
        return f"{where}; the robot's {r:g} m disc fits nowhere on the map"
    fx, fy = fits.centers([free])[0]
    return (
        f"{where}; the nearest point where the robot's {r:g} m disc fits is "
        f"{math.hypot(fx - x, fy - y):.2f} m away, at ({fx:.2f}, {fy:.2f})"
    )
