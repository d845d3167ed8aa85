"""The planner's raster: the cells of an occupancy grid that obstacles cover."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from linmpc.obstacles.base import Obstacle

if TYPE_CHECKING:
    from planners import OccupancyGrid


def rasterise(obstacles: Iterable[Obstacle], grid: OccupancyGrid) -> NDArray[np.bool_]:
    """The cells of ``grid`` (rows x cols, True = covered) whose squares any of ``obstacles``
    overlaps, each at its position at t = 0 (its own :meth:`~Obstacle.cells`).

    Parameters
    ----------
    obstacles : iterable of Obstacle
        Circles, boxes, polygons.
    grid : planners.OccupancyGrid
        The grid (its size, resolution and origin; its cells are not read).
    """
    covered = np.zeros(grid.shape, dtype=bool)
    for ob in obstacles:
        covered |= ob.cells(grid)
    return covered
