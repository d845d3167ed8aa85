"""Any-angle paths: line of sight on a grid, shortcutting a cell path, straightening its
staircases, and Lazy Theta*."""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners import compiled
from planners.astar import SQRT2, GridPath, NoPathError, _check_cell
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
    r0, c0 = (int(v) for v in np.asarray(a).ravel()[:2])
    r1, c1 = (int(v) for v in np.asarray(b).ravel()[:2])
    cols = grid.shape[1]
    return compiled.sees(grid.occupied.ravel(), cols, r0 * cols + c0, r1 * cols + c1)


def shortcut(
    grid: OccupancyGrid, cells: ArrayLike, costs: ArrayLike | None = None
) -> NDArray[np.int64]:
    """Drop the waypoints of a cell path that line of sight makes unnecessary.

    Greedy string pulling: from each kept waypoint, go as far along the path as stays visible.
    With ``costs`` a straight segment must also cost no more than the stretch of path it
    replaces (each measured as length times the cells' mean cost factor), so the result keeps
    what a costmap search gained, such as room from the walls.

    Parameters
    ----------
    grid : OccupancyGrid
        The map to check visibility on (usually the inflated one).
    cells : array of int, shape (k, 2)
        The path, e.g. :attr:`GridPath.cells`.
    costs : array of float, shape (rows, cols), optional
        The cell cost factors the path was searched with.

    Returns
    -------
    ndarray of int, shape (m, 2)
        A subsequence of ``cells`` that keeps the first and the last.
    """
    path: NDArray[np.int64] = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(path) <= 2:
        return np.array(path, dtype=np.int64)
    accept = _visible_and_cheaper(grid, path, costs)
    kept = [0]
    anchor = 0
    for i in range(2, len(path)):
        if not accept(anchor, i):
            anchor = i - 1
            kept.append(anchor)
    kept.append(len(path) - 1)
    return path[kept]


def straighten_stairs(points: ArrayLike, cell: float) -> NDArray[np.float64]:
    """Cut the corners next to single-cell steps, so that a staircase becomes its diagonal.

    Where a diagonal gap is one cell wide, A* (which cuts no corner) can only zigzag through it
    in single-cell steps, and line of sight cannot straighten them: every shortcut crosses a
    blocked corner. A reference through such a staircase stops and turns on the spot at every
    step. Here each corner with a step (a segment no longer than a cell's diagonal) on either
    side is cut: at the middle of a step, half a cell along a longer segment. A regular
    staircase then runs straight through the middles of its steps, and collinear vertices are
    dropped. Each cut joins two points of the corner's own cell (the middle of an edge or a
    point half a cell from the centre, or a corner that A* passed through diagonally and so one
    with four free cells), so the path stays within the free cells it crossed before; a corner
    between two longer segments is kept.

    Parameters
    ----------
    points : array (k, 2)
        A polyline through cell centres, e.g. a shortcut path's, in any unit.
    cell : float
        The cell side in the same unit.

    Returns
    -------
    ndarray (m, 2)
        The polyline with the same ends.
    """
    p: NDArray[np.float64] = np.array(points, dtype=float).reshape(-1, 2)
    if len(p) < 3:
        return p
    seg = np.diff(p, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    step = length <= cell * SQRT2 * (1.0 + 1e-9)
    cut = np.where(step, 0.5 * length, 0.5 * cell) / np.maximum(length, 1e-300)
    out = [p[0]]
    for i in range(1, len(p) - 1):
        if step[i - 1] or step[i]:
            out += [p[i] - cut[i - 1] * seg[i - 1], p[i] + cut[i] * seg[i]]
        else:
            out.append(p[i])
    out.append(p[-1])
    return _drop_collinear(np.array(out), 1e-9 * cell)


def drop_repeats(points: ArrayLike, tol: float = 1e-9) -> NDArray[np.float64]:
    """The polyline without the points that repeat the one before (within ``tol``).

    Parameters
    ----------
    points : array (k, 2)
        A polyline, in any unit.
    tol : float
        The distance, in the same unit, within which two consecutive points are one.
    """
    p: NDArray[np.float64] = np.asarray(points, dtype=float).reshape(-1, 2)
    return p[np.r_[True, np.hypot(*np.diff(p, axis=0).T) > tol]]


def _drop_collinear(path: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
    """The polyline without repeated points and without vertices on a straight run."""
    path = drop_repeats(path, tol)
    keep = [0]
    for i in range(1, len(path) - 1):
        a, b = path[i] - path[keep[-1]], path[i + 1] - path[i]
        if abs(a[0] * b[1] - a[1] * b[0]) > tol * np.hypot(*a) or a @ b < 0:
            keep.append(i)
    keep.append(len(path) - 1)
    return path[keep]


def _visible_and_cheaper(
    grid: OccupancyGrid, path: NDArray[np.int64], costs: ArrayLike | None
) -> Callable[[int, int], bool]:
    """A test of whether the segment from waypoint i to j may replace the path between them."""
    if costs is None:
        return lambda i, j: line_of_sight(grid, path[i], path[j])
    factor = np.asarray(costs, dtype=float)
    c = factor[path[:, 0], path[:, 1]]
    step = np.linalg.norm(np.diff(path, axis=0), axis=1) * 0.5 * (c[:-1] + c[1:])
    along = np.concatenate([[0.0], np.cumsum(step)])

    def segment_cost(a: NDArray[np.int64], b: NDArray[np.int64]) -> float:
        length = float(np.hypot(*(b - a)))
        t = np.linspace(0.0, 1.0, max(2, int(2 * length) + 1))
        rc = np.rint(a + t[:, None] * (b - a)).astype(np.int64)
        return length * float(factor[rc[:, 0], rc[:, 1]].mean())

    return lambda i, j: (
        segment_cost(path[i], path[j]) <= along[j] - along[i] + 1e-9
        and line_of_sight(grid, path[i], path[j])
    )


def theta_star(
    grid: OccupancyGrid,
    start: Sequence[int],
    goal: Sequence[int],
) -> GridPath:
    """Any-angle shortest path by Lazy Theta* (Nash, Koenig and Tovey, 2010).

    Like A* on the 8-connected grid, but a node may take its parent's parent as its own parent
    when the two see each other, so paths turn at any angle, only at obstacle corners. Line of
    sight is checked lazily, once per expansion. The path is not guaranteed to be the true
    Euclidean shortest path, but is never longer than the 8-connected optimum in practice and is
    usually within a fraction of a percent of the true one.

    With numba (the ``fast`` extra) the loop runs compiled (:func:`planners.compiled.theta_search`),
    step for step the same as the Python loop, which runs without it (or with ``LINMPC_JIT=0``).

    Parameters
    ----------
    grid : OccupancyGrid
        The map (usually inflated): blocked cells are never entered or seen through.
    start, goal : (row, col)
        Cells to join; each must be inside the grid and free.

    Returns
    -------
    GridPath
        ``cells`` are the turning points only (start and goal included), so consecutive cells
        are not adjacent; ``length`` is the polyline's length in metres and ``cost`` the same in
        cells.

    Raises
    ------
    ValueError
        A start or goal outside the grid or blocked.
    NoPathError
        The goal cannot be reached from the start.
    """
    s = _check_cell(grid, "start", start)
    g = _check_cell(grid, "goal", goal)
    occ = grid.occupied
    rows, cols = occ.shape
    blocked = occ.ravel().tolist()

    def dist(a: int, b: int) -> float:  # a square root of integers: the compiled loop's too
        return math.sqrt((a // cols - b // cols) ** 2 + (a % cols - b % cols) ** 2)

    def sees(a: int, b: int) -> bool:
        return line_of_sight(grid, divmod(a, cols), divmod(b, cols))

    start_i, goal_i = s[0] * cols + s[1], g[0] * cols + g[1]
    kernel = compiled.theta_search()
    if kernel is not None:
        costs = np.empty(rows * cols)
        parents = np.empty(rows * cols, dtype=np.int64)
        blocked_flat = np.ascontiguousarray(occ.ravel())
        expanded = int(kernel(blocked_flat, rows, cols, start_i, goal_i, costs, parents))
        if expanded < 0:
            raise NoPathError(f"no path from start {s} to goal {g}")
        return _any_angle_path(parents, start_i, goal_i, cols, float(costs[goal_i]), grid, expanded)
    cost: dict[int, float] = {start_i: 0.0}
    parent: dict[int, int] = {start_i: start_i}
    closed: set[int] = set()
    heap: list[tuple[float, int]] = [(dist(start_i, goal_i), start_i)]
    expanded = 0
    while heap:
        _, cur = heapq.heappop(heap)
        if cur in closed:
            continue
        r, c = divmod(cur, cols)
        moves = _moves(blocked, rows, cols, r, c)
        # Lazy Theta*: the parent was assumed visible when cur was pushed; repair it if not.
        if not sees(parent[cur], cur):
            options = [(cost[n] + step, n) for n, step in moves if n in closed]
            cost[cur], parent[cur] = min(options)
        closed.add(cur)
        expanded += 1
        if cur == goal_i:
            break
        top = parent[cur]
        for n, _ in moves:
            if n in closed:
                continue
            new = cost[top] + dist(top, n)
            if new < cost.get(n, math.inf):
                cost[n], parent[n] = new, top
                heapq.heappush(heap, (new + dist(n, goal_i), n))
    else:
        raise NoPathError(f"no path from start {s} to goal {g}")
    return _any_angle_path(parent, start_i, goal_i, cols, cost[goal_i], grid, expanded)


def _any_angle_path(
    parent: Any,
    start_i: int,
    goal_i: int,
    cols: int,
    cost: float,
    grid: OccupancyGrid,
    expanded: int,
) -> GridPath:
    """The turning points from the start to the goal by the ``parent`` links (a dict or an
    array of flat cells), as a GridPath of ``cost`` cells."""
    chain = [goal_i]
    while chain[-1] != start_i:
        chain.append(int(parent[chain[-1]]))
    idx = np.asarray(chain[::-1], dtype=np.int64)
    cells = np.column_stack([idx // cols, idx % cols])
    return GridPath(cells=cells, length=cost * grid.resolution, expanded=expanded, cost=cost)


def _moves(blocked: list[bool], rows: int, cols: int, r: int, c: int) -> list[tuple[int, float]]:
    """The allowed 8-connected moves from (r, c) as (flat index, length in cells)."""
    cells, lengths = [0] * 8, [0.0] * 8
    count = compiled.neighbours(blocked, rows, cols, r * cols + c, cells, lengths)
    return list(zip(cells[:count], lengths[:count], strict=True))
