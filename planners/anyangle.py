"""Line of sight on a grid, and shortcutting a cell path into a shorter polyline."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.grid import OccupancyGrid


def line_of_sight(grid: OccupancyGrid, a: ArrayLike, b: ArrayLike) -> bool:
    """Whether the segment between the centres of cells ``a`` and ``b`` crosses only free cells.

    Every cell the segment passes through is checked (a supercover traversal). Where the segment
    goes exactly through a cell corner, both cells beside that corner must be free, which matches
    A*'s rule against cutting corners.

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    a, b : (row, col)
        End cells, inside the grid.
    """
    occ = grid.occupied
    r0, c0 = (int(v) for v in np.asarray(a).ravel()[:2])
    r1, c1 = (int(v) for v in np.asarray(b).ravel()[:2])
    dr, dc = r1 - r0, c1 - c0
    step_r = (dr > 0) - (dr < 0)
    step_c = (dc > 0) - (dc < 0)
    # Parametric distance (0..1) to the next row and column boundary, from the cell centre.
    t_dr = 1.0 / abs(dr) if dr else math.inf
    t_dc = 1.0 / abs(dc) if dc else math.inf
    t_r = 0.5 * t_dr
    t_c = 0.5 * t_dc
    r, c = r0, c0
    eps = 1e-12
    while True:
        if occ[r, c]:
            return False
        if r == r1 and c == c1:
            return True
        if abs(t_r - t_c) < eps:
            if occ[r + step_r, c] or occ[r, c + step_c]:
                return False
            r += step_r
            c += step_c
            t_r += t_dr
            t_c += t_dc
        elif t_r < t_c:
            r += step_r
            t_r += t_dr
        else:
            c += step_c
            t_c += t_dc


def shortcut(grid: OccupancyGrid, cells: ArrayLike) -> NDArray[np.int64]:
    """Drop the waypoints of a cell path that line of sight makes unnecessary.

    Greedy string pulling: from each kept waypoint, go as far along the path as stays visible.

    Parameters
    ----------
    grid : OccupancyGrid
        The map to check visibility on (usually the inflated one).
    cells : array of int, shape (k, 2)
        The path, e.g. :attr:`GridPath.cells`.

    Returns
    -------
    ndarray of int, shape (m, 2)
        A subsequence of ``cells`` that keeps the first and the last.
    """
    path: NDArray[np.int64] = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(path) <= 2:
        return np.array(path, dtype=np.int64)
    kept = [0]
    anchor = 0
    for i in range(2, len(path)):
        if not line_of_sight(grid, path[anchor], path[i]):
            anchor = i - 1
            kept.append(anchor)
    kept.append(len(path) - 1)
    return path[kept]
