"""Why a goal is unreachable: the narrowest point of the widest way to it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from planners.astar import astar
from planners.grid import OccupancyGrid


@dataclass(frozen=True)
class Gap:
    """The narrowest point of the widest free way between two cells.

    Attributes
    ----------
    width : float
        Clear width of the passage there, metres: the shortest run of free cells through the
        cell across it (along a row, a column or a diagonal), k cells of a row or column being
        k cells wide. The obstacles' own edges may add up to a cell (a cell an obstacle only
        touches counts as blocked).
    cell : (row, col)
        The cell at the narrowest point.
    """

    width: float
    cell: tuple[int, int]


def narrowest_gap(grid: OccupancyGrid, start: Sequence[int], goal: Sequence[int]) -> Gap | None:
    """Where the widest way from ``start`` to ``goal`` over free cells is narrowest.

    The widest way maximises its smallest distance to a blocked cell (the grid's outer edge
    counts as blocked). A robot whose inflated diameter exceeds the gap's width cannot pass, so
    this says why an inflated grid has no path where the bare one has. Found by bisection on
    that distance with :func:`scipy.ndimage.label`, then A* along the widest way.

    Parameters
    ----------
    grid : OccupancyGrid
        The bare map (not inflated).
    start, goal : (row, col)
        Free cells of ``grid``.

    Returns
    -------
    Gap or None
        None when no way over free cells joins them at all (the goal is enclosed).
    """
    s, g = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    free = ~grid.occupied
    for label, cell in (("start", s), ("goal", g)):
        if not grid.contains(cell) or not free[cell]:
            raise ValueError(f"{label} {cell} is not a free cell of the grid")
    # Cells to the nearest blocked cell's centre; the pad ring stands for the outer edge.
    dist = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    levels = np.unique(dist[free])

    def joined(level: float) -> bool:
        labels, _ = ndimage.label(dist >= level)
        return bool(labels[s] != 0 and labels[s] == labels[g])

    if not joined(float(levels[0])):
        return None
    lo, hi = 0, min(len(levels) - 1, int(np.searchsorted(levels, min(dist[s], dist[g]))))
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if joined(float(levels[mid])):
            lo = mid
        else:
            hi = mid - 1
    level = float(levels[lo])
    way = astar(OccupancyGrid(dist < level, grid.resolution, grid.origin), s, g)
    narrowest = way.cells[int(np.argmin(dist[way.cells[:, 0], way.cells[:, 1]]))]
    at = (int(narrowest[0]), int(narrowest[1]))
    return Gap(_run_width(free, at) * grid.resolution, at)


def _run_width(free: np.ndarray, cell: tuple[int, int]) -> float:
    """The shortest run of free cells through ``cell``, along a row, a column or either
    diagonal (a diagonal step counting sqrt(2)), in cells."""
    rows, cols = free.shape
    best = np.inf
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        count = 1
        for sign in (1, -1):
            r, c = cell[0] + sign * dr, cell[1] + sign * dc
            while 0 <= r < rows and 0 <= c < cols and free[r, c]:
                count += 1
                r, c = r + sign * dr, c + sign * dc
        best = min(best, count * float(np.hypot(dr, dc)))
    return float(best)
