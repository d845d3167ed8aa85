"""A* search on an occupancy grid.

Moves go to the 8 neighbours (4 with ``diagonal=False``), costing 1 cell straight and sqrt(2)
cells diagonally. Without corner cutting a diagonal step needs both cells it passes beside to be
free, so the path never squeezes between two blocked cells that touch at a corner.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.grid import OccupancyGrid

SQRT2 = math.sqrt(2.0)
HEURISTICS = ("octile", "euclidean", "manhattan", "zero")


class NoPathError(Exception):
    """No path joins the start and the goal on this grid."""


@dataclass(frozen=True)
class GridPath:
    """A path found on a grid.

    Attributes
    ----------
    cells : ndarray of int, shape (k, 2)
        (row, col) of every cell, start and goal included.
    length : float
        Length in metres: steps of 1 and sqrt(2) cells times the resolution.
    expanded : int
        Number of nodes the search expanded.
    """

    cells: NDArray[np.int64]
    length: float
    expanded: int


def _heuristic(name: str, diagonal: bool) -> Callable[[int, int], float]:
    if name == "octile":
        if not diagonal:
            return lambda dr, dc: float(dr + dc)
        return lambda dr, dc: dr + dc + (SQRT2 - 2.0) * min(dr, dc)
    if name == "euclidean":
        return lambda dr, dc: math.hypot(dr, dc)
    if name == "manhattan":
        return lambda dr, dc: float(dr + dc)
    return lambda dr, dc: 0.0


def _check_cell(grid: OccupancyGrid, name: str, cell: Sequence[int]) -> tuple[int, int]:
    try:
        row, col = (int(v) for v in cell)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (row, col) pair of ints, got {cell!r}") from None
    if not grid.contains((row, col)):
        raise ValueError(f"{name} {(row, col)} is outside the {grid.shape[0]}x{grid.shape[1]} grid")
    if grid.occupied[row, col]:
        raise ValueError(f"{name} {(row, col)} is a blocked cell")
    return row, col


def astar(
    grid: OccupancyGrid,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    heuristic: str = "octile",
    diagonal: bool = True,
    corner_cutting: bool = False,
    weight: float = 1.0,
) -> GridPath:
    """Shortest path between two cells by A*.

    Parameters
    ----------
    grid : OccupancyGrid
        The map; blocked cells are never entered.
    start, goal : (row, col)
        Cells to join; each must be inside the grid and free.
    heuristic : {"octile", "euclidean", "manhattan", "zero"}
        Estimate of the remaining cost. "euclidean" is the paper's; "zero" gives Dijkstra;
        "manhattan" is the heuristic of a 4-connected grid and implies ``diagonal=False``.
    diagonal : bool
        Allow the four diagonal moves.
    corner_cutting : bool
        Allow a diagonal move when a cell it passes beside is blocked.
    weight : float
        Heuristic inflation (>= 1). With weight w the path is at most w times the optimum.

    Returns
    -------
    GridPath

    Raises
    ------
    ValueError
        Bad arguments, or a start or goal outside the grid or blocked.
    NoPathError
        The goal cannot be reached from the start.
    """
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic must be one of {HEURISTICS}, got {heuristic!r}")
    w = float(weight)
    if not math.isfinite(w) or w < 1.0:
        raise ValueError(f"weight must be a finite number >= 1, got {weight!r}")
    if heuristic == "manhattan":
        diagonal = False
    s = _check_cell(grid, "start", start)
    g = _check_cell(grid, "goal", goal)
    cols = grid.shape[1]
    h_of = _heuristic(heuristic, diagonal)

    # Pad with a ring of blocked cells so neighbour look-ups need no bounds checks.
    W = cols + 2
    blocked = np.pad(grid.occupied, 1, constant_values=True).ravel().tolist()
    start_i = (s[0] + 1) * W + s[1] + 1
    goal_i = (g[0] + 1) * W + g[1] + 1
    gr, gc = g[0] + 1, g[1] + 1

    straight = [(-W, 1.0), (W, 1.0), (-1, 1.0), (1, 1.0)]
    # Each diagonal move with the two straight neighbours it passes beside.
    diagonals = [(-W - 1, -W, -1), (-W + 1, -W, 1), (W - 1, W, -1), (W + 1, W, 1)]

    inf = math.inf
    cost = [inf] * len(blocked)
    parent = [-1] * len(blocked)
    closed = bytearray(len(blocked))
    cost[start_i] = 0.0
    heap: list[tuple[float, float, int]] = [
        (w * h_of(abs(s[0] - g[0]), abs(s[1] - g[1])), 0.0, start_i)
    ]
    expanded = 0
    push, pop = heapq.heappush, heapq.heappop

    def relax(n: int, g_new: float) -> None:
        if g_new < cost[n]:
            cost[n] = g_new
            parent[n] = cur
            r, c = divmod(n, W)
            push(heap, (g_new + w * h_of(abs(r - gr), abs(c - gc)), g_new, n))

    while heap:
        _, g_cur, cur = pop(heap)
        if closed[cur]:
            continue
        closed[cur] = 1
        expanded += 1
        if cur == goal_i:
            break
        for off, step in straight:
            n = cur + off
            if not blocked[n] and not closed[n]:
                relax(n, g_cur + step)
        if diagonal:
            for off, side_a, side_b in diagonals:
                n = cur + off
                if blocked[n] or closed[n]:
                    continue
                if not corner_cutting and (blocked[cur + side_a] or blocked[cur + side_b]):
                    continue
                relax(n, g_cur + SQRT2)
    else:
        raise NoPathError(f"no path from start {s} to goal {g}")

    chain = [goal_i]
    while chain[-1] != start_i:
        chain.append(parent[chain[-1]])
    chain.reverse()
    idx = np.asarray(chain, dtype=np.int64)
    cells = np.column_stack([idx // W - 1, idx % W - 1])
    return GridPath(cells=cells, length=path_length(cells, grid.resolution), expanded=expanded)


def path_length(cells: NDArray[np.int64], resolution: float) -> float:
    """Length in metres of a chain of 8-adjacent cells: 1 per straight step, sqrt(2) diagonal.

    Parameters
    ----------
    cells : ndarray of int, shape (k, 2)
        Consecutive (row, col) cells.
    resolution : float
        Metres per cell.
    """
    steps = np.abs(np.diff(np.asarray(cells), axis=0))
    diag = int(np.count_nonzero((steps[:, 0] == 1) & (steps[:, 1] == 1)))
    return float((len(steps) - diag) + diag * SQRT2) * resolution
