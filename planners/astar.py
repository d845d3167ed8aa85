"""A* search on an occupancy grid, vectorised over whole frontiers.

Moves go to the 8 neighbours (4 with ``diagonal=False``), costing 1 cell straight and sqrt(2)
cells diagonally, optionally scaled by per-cell costs. Without corner cutting a diagonal step
needs both cells it passes beside to be free, so the path never squeezes between two blocked
cells that touch at a corner.

The search is A* with buckets (a Delta-stepping variant). Instead of popping one node at a time
from a heap, each round takes every open node whose f = g + w h lies within ``BUCKET`` of the
smallest f and expands them together with numpy; nodes improved into the same bucket are expanded
again until the bucket is stable (label correcting). The search stops once the goal's g is no
larger than every open f. With a consistent heuristic (w = 1) that is exactly A*'s optimality
argument, so the length is optimal; with w > 1 nodes may be reopened, which keeps the classic
bound g <= w x optimum. A Python loop pays per round, not per node, which is what makes this
faster than a compiled one-node-at-a-time search on large maps.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csgraph, csr_matrix

from planners import compiled
from planners.grid import OccupancyGrid, derived_from

SQRT2 = math.sqrt(2.0)
HEURISTICS = ("octile", "euclidean", "manhattan", "zero")
BUCKET = 2.0
"""Width of an f bucket, in cells of path cost: wider means fewer rounds but more re-expansions."""
PROBE_ROUNDS = 160
"""Rounds after which ``engine="auto"`` judges whether the frontier is broad or thin."""
THIN_FRONTIER = 10.0
"""Mean expansions per round below which the map is corridor-like and the compiled search wins."""
COMPILED_MAX_CELLS = 1 << 21
"""Largest grid (cells) on which ``engine="auto"`` hands over: the move graph it builds and caches
keeps about 100 bytes per cell, and needs about 360 per cell while it is built."""
ENGINES = ("auto", "heap", "frontier", "compiled")

HEAP_MIN_CELLS = 1 << 20
"""Smallest grid (cells) on which ``engine="auto"`` takes the compiled heap search: loading numba
and the kernel takes about half a second, once per process, which a search on a smaller grid
does not win back (docs/benchmarks/planners.md)."""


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
        Number of node expansions the search made.
    cost : float
        The cost the search minimised, in cells: the length in cells when no cell costs are
        given, otherwise each step's length times the mean cost of the two cells it joins.
    """

    cells: NDArray[np.int64]
    length: float
    expanded: int
    cost: float = math.nan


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


def _check_costs(grid: OccupancyGrid, costs: ArrayLike | None) -> NDArray[np.float64] | None:
    if costs is None:
        return None
    arr = np.asarray(costs, dtype=float)
    if arr.shape != grid.shape:
        raise ValueError(f"costs must have the grid's shape {grid.shape}, got {arr.shape}")
    free = ~grid.occupied
    bad = free & ~(arr >= 1.0)
    if bad.any():
        r, c = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(
            f"costs must be >= 1 (and not NaN) on free cells; cell {(r, c)} has {arr[r, c]!r}"
        )
    return arr


def _estimate(name: str, dr: NDArray[np.int64], dc: NDArray[np.int64]) -> NDArray[np.float64]:
    """Heuristic remaining cost in cells for row and column offsets to the goal."""
    if name == "octile":
        return dr + dc + (SQRT2 - 2.0) * np.minimum(dr, dc)
    if name == "euclidean":
        return np.hypot(dr, dc)
    if name == "manhattan":
        return (dr + dc).astype(float)
    return np.zeros(dr.shape)


def _first_of_each(idx: NDArray[np.int64], stamp: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Mask keeping one occurrence of every value of ``idx``, in linear time (no sort)."""
    pos = np.arange(idx.size)
    stamp[idx] = pos
    return np.asarray(stamp[idx] == pos)


def astar(
    grid: OccupancyGrid,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    heuristic: str = "octile",
    diagonal: bool = True,
    corner_cutting: bool = False,
    weight: float = 1.0,
    costs: ArrayLike | None = None,
    engine: str = "auto",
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
        Heuristic inflation (>= 1). With weight w the path costs at most w times the optimum.
    costs : array of float, shape (rows, cols), optional
        Per-cell cost factors (>= 1 on free cells), e.g. from :func:`planners.inflation_costs`.
        A step then costs its length times the mean factor of the two cells it joins, so the
        path trades length for distance from walls. The heuristics stay admissible.
    engine : {"auto", "heap", "frontier", "compiled"}
        "heap" is A* with a binary heap compiled with numba (:mod:`planners.compiled`; the ``fast``
        extra), the fastest everywhere; without numba (or with ``LINMPC_JIT=0``) it falls back to
        "auto"'s numpy and scipy engines. "frontier" is the bucketed A* vectorised over frontiers.
        "compiled" is scipy.sparse.csgraph's Dijkstra on the grid's move graph, which is built once
        per grid and cached; it is exact too, and wins in mazes and corridors, where the frontier is
        a few cells wide and a round costs more than it expands. "auto" uses "heap" where numba is,
        on grids of ``HEAP_MIN_CELLS`` cells or more; otherwise it starts with the frontier search
        and hands over when the frontier turns out thin, on grids of up to ``COMPILED_MAX_CELLS``
        cells. Without numba, ``weight > 1`` always uses the frontier search. All give optimal paths
        at weight 1; ties between equally short ones may be broken differently.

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
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    w = float(weight)
    if not math.isfinite(w) or w < 1.0:
        raise ValueError(f"weight must be a finite number >= 1, got {weight!r}")
    if w > 1.0 and engine == "compiled":
        raise ValueError("engine='compiled' is an exact Dijkstra; it cannot take weight > 1")
    if heuristic == "manhattan":
        diagonal = False
    s = _check_cell(grid, "start", start)
    g = _check_cell(grid, "goal", goal)
    cell_cost = _check_costs(grid, costs)
    rule = Rule(diagonal, corner_cutting)
    found = None
    if engine == "heap" or (engine == "auto" and grid.occupied.size >= HEAP_MIN_CELLS):
        found = _heap_search(grid, s, g, rule, heuristic, w, cell_cost)
    if found is None and engine != "compiled":
        found = _frontier_search(
            grid,
            s,
            g,
            rule,
            heuristic,
            w,
            cell_cost,
            probe=engine == "auto" and w == 1.0 and grid.occupied.size <= COMPILED_MAX_CELLS,
        )
    if found is None:
        found = _compiled_search(grid, s, g, rule, cell_cost)
    cells, cost, expanded = found
    return GridPath(
        cells=cells, length=path_length(cells, grid.resolution), expanded=expanded, cost=cost
    )


@dataclass(frozen=True)
class Rule:
    """Which moves are allowed: diagonals, and diagonals past a blocked cell.

    Attributes
    ----------
    diagonal : bool
        Allow the four diagonal moves.
    corner_cutting : bool
        Allow a diagonal move past a blocked cell.
    """

    diagonal: bool
    corner_cutting: bool


_Found = tuple[NDArray[np.int64], float, int]
"""Cells, cost and expansions of a search."""


def _heap_search(
    grid: OccupancyGrid,
    s: tuple[int, int],
    g: tuple[int, int],
    rule: Rule,
    heuristic: str,
    w: float,
    cell_cost: NDArray[np.float64] | None,
) -> _Found | None:
    """The compiled heap A* (:mod:`planners.compiled`) on the padded grid, or None without it."""
    p = _Padded.of(grid, s, g, rule, cell_cost)
    out = compiled.search(
        _move_bits(grid, rule), p.offsets, p.steps, p.masks, p.half_cost, p.start, p.goal, p.W,
        p.off_r, p.off_c, heuristic, w,
    )  # fmt: skip
    if out is None:
        return None
    g_cost, parent, expanded = out
    if expanded < 0:
        raise NoPathError(f"no path from start {s} to goal {g}")
    return _chain(parent, p.start, p.goal, p.W), float(g_cost[p.goal]), expanded


@dataclass(frozen=True)
class _Padded:
    """A search's set-up on the grid padded by a ring of blocked cells (see _move_bits): its
    width, the moves' flat offsets, lengths and bits, half of each cell's cost factor, the flat
    start and goal, and the goal's offsets by padded row and column, so that a node's estimate
    is two look-ups."""

    W: int
    offsets: NDArray[np.int64]
    steps: NDArray[np.float64]
    masks: NDArray[np.uint8]
    half_cost: NDArray[np.float64] | None
    start: int
    goal: int
    off_r: NDArray[np.int64]
    off_c: NDArray[np.int64]

    @classmethod
    def of(
        cls,
        grid: OccupancyGrid,
        s: tuple[int, int],
        g: tuple[int, int],
        rule: Rule,
        cell_cost: NDArray[np.float64] | None,
    ) -> _Padded:
        W = grid.shape[1] + 2
        offsets, steps, masks = _move_table(W, rule.diagonal)
        half_cost = (
            None if cell_cost is None else 0.5 * np.pad(cell_cost, 1, constant_values=1.0).ravel()
        )
        return cls(
            W,
            offsets,
            steps,
            masks,
            half_cost,
            (s[0] + 1) * W + s[1] + 1,
            (g[0] + 1) * W + g[1] + 1,
            np.abs(np.arange(grid.shape[0] + 2) - (g[0] + 1)),
            np.abs(np.arange(W) - (g[1] + 1)),
        )


def _chain(parent: NDArray[np.int64], start_i: int, goal_i: int, W: int) -> NDArray[np.int64]:
    """The (row, col) cells from the start to the goal, by the ``parent`` links of a search on
    the padded grid ``W`` cells wide."""
    chain = [goal_i]
    while chain[-1] != start_i:
        chain.append(int(parent[chain[-1]]))
    idx = np.asarray(chain[::-1], dtype=np.int64)
    return np.column_stack([idx // W - 1, idx % W - 1])


def _frontier_search(
    grid: OccupancyGrid,
    s: tuple[int, int],
    g: tuple[int, int],
    rule: Rule,
    heuristic: str,
    w: float,
    cell_cost: NDArray[np.float64] | None,
    *,
    probe: bool,
) -> _Found | None:
    """The bucketed A*; with ``probe``, None once the frontier proves thin (see ``engine``)."""
    p = _Padded.of(grid, s, g, rule, cell_cost)
    W, offsets, steps, masks, half_cost = p.W, p.offsets, p.steps, p.masks, p.half_cost
    start_i, goal_i, off_r, off_c = p.start, p.goal, p.off_r, p.off_c
    bits = _move_bits(grid, rule)
    n = bits.size

    # Only g needs initialising: f and parent are read only where g has been set.
    g_cost = np.full(n, np.inf)
    f_cost = np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    is_open = np.zeros(n, dtype=bool)
    stamp = np.empty(n, dtype=np.int64)
    g_cost[start_i] = 0.0
    f_cost[start_i] = w * float(
        _estimate(heuristic, np.array(abs(s[0] - g[0])), np.array(abs(s[1] - g[1])))
    )
    is_open[start_i] = True
    frontier = np.array([start_i], dtype=np.int64)
    expanded = rounds = 0

    while frontier.size:
        f_open = f_cost[frontier]
        f_min = float(f_open.min())
        # The goal is done once expanded and no open node could still lead to a cheaper way in.
        if not is_open[goal_i] and g_cost[goal_i] <= f_min:
            break
        if probe and rounds >= PROBE_ROUNDS:
            if expanded < THIN_FRONTIER * rounds:
                return None
            probe = False
        f_top = f_min + BUCKET
        in_bucket = f_open < f_top
        active = frontier[in_bucket]
        waiting = [frontier[~in_bucket]]
        while active.size:
            rounds += 1
            is_open[active] = False
            expanded += active.size
            rows, moves = np.nonzero(bits[active][:, None] & masks)
            src = active[rows]
            dst = src + offsets[moves]
            step = steps[moves]
            if half_cost is not None:
                step = step * (half_cost[src] + half_cost[dst])
            cand = g_cost[src] + step
            before = g_cost[dst]
            np.minimum.at(g_cost, dst, cand)
            won = (cand < before) & (g_cost[dst] == cand)
            src, dst = src[won], dst[won]
            # Two sources may tie for a cell; keep one, so no cell is expanded twice in a round.
            keep = _first_of_each(dst, stamp)
            src, dst = src[keep], dst[keep]
            parent[dst] = src
            r, c = np.divmod(dst, W)
            h = _estimate(heuristic, off_r[r], off_c[c])
            f_new = g_cost[dst] + (h if w == 1.0 else w * h)
            f_cost[dst] = f_new
            soon = f_new < f_top
            # Cells already waiting may be listed again: the frontier is deduplicated below.
            waiting.append(dst[~soon])
            is_open[dst] = True
            active = dst[soon]
        frontier = np.concatenate(waiting)
        frontier = frontier[is_open[frontier]]
        frontier = frontier[_first_of_each(frontier, stamp)]

    if not math.isfinite(g_cost[goal_i]):
        raise NoPathError(f"no path from start {s} to goal {g}")
    return _chain(parent, start_i, goal_i, W), float(g_cost[goal_i]), expanded


_BITS: weakref.WeakKeyDictionary[OccupancyGrid, dict[Rule, NDArray[np.uint8]]] = (
    weakref.WeakKeyDictionary()
)
_STRAIGHT = ((-1, 0), (1, 0), (0, -1), (0, 1))
_DIAGONAL = ((-1, -1), (-1, 1), (1, -1), (1, 1))


def _move_table(
    W: int, diagonal: bool
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.uint8]]:
    """Flat offsets, lengths and bit masks of the moves, on a padded grid ``W`` cells wide."""
    moves = _STRAIGHT + _DIAGONAL if diagonal else _STRAIGHT
    offsets = np.array([dr * W + dc for dr, dc in moves], dtype=np.int64)
    steps = np.array([SQRT2 if dr and dc else 1.0 for dr, dc in moves])
    masks = (np.uint8(1) << np.arange(len(moves), dtype=np.uint8)).astype(np.uint8)
    return offsets, steps, masks


def _move_bits(grid: OccupancyGrid, rule: Rule) -> NDArray[np.uint8]:
    """Per padded cell, bit k set when move k is allowed; built once per grid and rule.

    The grid is padded by a ring of blocked cells, so no move leaves it and neighbour look-ups
    need no bounds checks. A grid that :meth:`OccupancyGrid.inflate_added` made from another
    takes that one's bits with only its changed window done again (on a 4000 x 4000 map the
    whole grid's bits take about 0.1 s a replan).
    """
    cached = _BITS.setdefault(grid, {})
    if rule not in cached:
        origin = derived_from(grid)
        base = None if origin is None else _BITS.get(origin[0], {}).get(rule)
        if origin is not None and base is not None:
            cached[rule] = _patched_bits(grid, rule, base, origin[1])
        else:
            free = np.pad(~grid.occupied, 1, constant_values=False)
            out = np.zeros(free.shape, dtype=np.uint8)
            out[1:-1, 1:-1] = _bits(free, rule)
            cached[rule] = out.ravel()
    return cached[rule]


def _bits(free: NDArray[np.bool_], rule: Rule) -> NDArray[np.uint8]:
    """The move bits of the inner cells of ``free``, a block of free cells with a one-cell
    ring round it for the neighbours."""
    rows, cols = free.shape[0] - 2, free.shape[1] - 2
    out = np.zeros((rows, cols), dtype=np.uint8)
    inner = free[1:-1, 1:-1]

    def beside(dr: int, dc: int) -> NDArray[np.bool_]:
        return free[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]

    moves = _STRAIGHT + _DIAGONAL if rule.diagonal else _STRAIGHT
    for k, (dr, dc) in enumerate(moves):
        ok = inner & beside(dr, dc)
        if dr and dc and not rule.corner_cutting:
            ok &= beside(dr, 0) & beside(0, dc)
        out |= ok.astype(np.uint8) << k
    return out


def _patched_bits(
    grid: OccupancyGrid,
    rule: Rule,
    base: NDArray[np.uint8],
    window: tuple[int, int, int, int],
) -> NDArray[np.uint8]:
    """``base``, the bits of the grid ``grid`` was derived from, with the cells of ``window``
    (rows r0:r1, columns c0:c1, where the blocked cells changed) and their neighbours redone."""
    rows, cols = grid.shape
    bits: NDArray[np.uint8] = base.reshape(rows + 2, cols + 2).copy()
    r0, r1, c0, c1 = window
    if r0 >= r1 or c0 >= c1:
        return bits.ravel()
    # The changed cells and one ring beyond (their neighbours' moves change too), in grid rows
    # and columns, then that block's free cells with one more ring of context (outside: blocked).
    a, b = max(r0 - 1, 0), min(r1 + 1, rows)
    c, d = max(c0 - 1, 0), min(c1 + 1, cols)
    free = np.zeros((b - a + 2, d - c + 2), dtype=bool)
    lo_r, hi_r = max(a - 1, 0), min(b + 1, rows)
    lo_c, hi_c = max(c - 1, 0), min(d + 1, cols)
    free[lo_r - (a - 1) : hi_r - (a - 1), lo_c - (c - 1) : hi_c - (c - 1)] = ~grid.occupied[
        lo_r:hi_r, lo_c:hi_c
    ]
    bits[a + 1 : b + 1, c + 1 : d + 1] = _bits(free, rule)
    return bits.ravel()


_GRAPHS: weakref.WeakKeyDictionary[OccupancyGrid, dict[Rule, csr_matrix]] = (
    weakref.WeakKeyDictionary()
)


def move_graph(
    grid: OccupancyGrid, rule: Rule, cell_cost: NDArray[np.float64] | None = None
) -> csr_matrix:
    """The grid's moves as a sparse matrix of step costs over flat cell indices (row-major).

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    rule : Rule
        Which moves are allowed.
    cell_cost : array (rows, cols), optional
        Cell cost factors; a step then costs its length times the mean of its two cells'.
        Graphs with costs are not cached.
    """
    if cell_cost is None:
        cached = _GRAPHS.setdefault(grid, {})
        if rule not in cached:
            cached[rule] = _build_graph(grid.occupied, rule, None)
        return cached[rule]
    return _build_graph(grid.occupied, rule, cell_cost)


def _build_graph(
    occ: NDArray[np.bool_], rule: Rule, cell_cost: NDArray[np.float64] | None
) -> csr_matrix:
    rows, cols = occ.shape
    free = ~occ
    idx = np.arange(occ.size, dtype=np.int32).reshape(occ.shape)
    moves = ((0, 1), (1, 0), (1, 1), (1, -1)) if rule.diagonal else ((0, 1), (1, 0))
    src, dst, wts = [], [], []
    for dr, dc in moves:
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        here = (slice(r0, r1), slice(c0, c1))
        there = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = free[here] & free[there]
        if dr and dc and not rule.corner_cutting:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        step = SQRT2 if dr and dc else 1.0
        src.append(idx[here][ok])
        dst.append(idx[there][ok])
        if cell_cost is None:
            wts.append(np.full(src[-1].size, step))
        else:
            wts.append(step * 0.5 * (cell_cost[here][ok] + cell_cost[there][ok]))
    a, b, c = np.concatenate(src), np.concatenate(dst), np.concatenate(wts)
    return csr_matrix((np.r_[c, c], (np.r_[a, b], np.r_[b, a])), shape=(occ.size, occ.size))


def _compiled_search(
    grid: OccupancyGrid,
    s: tuple[int, int],
    g: tuple[int, int],
    rule: Rule,
    cell_cost: NDArray[np.float64] | None,
) -> _Found:
    """scipy's compiled Dijkstra from the start over the cached move graph."""
    cols = grid.shape[1]
    start_i, goal_i = s[0] * cols + s[1], g[0] * cols + g[1]
    dist, pred = csgraph.dijkstra(
        move_graph(grid, rule, cell_cost), indices=start_i, return_predecessors=True
    )
    cost = float(dist[goal_i])
    if not math.isfinite(cost):
        raise NoPathError(f"no path from start {s} to goal {g}")
    chain = [goal_i]
    while chain[-1] != start_i:
        chain.append(int(pred[chain[-1]]))
    idx = np.asarray(chain[::-1], dtype=np.int64)
    expanded = int(np.count_nonzero(dist <= cost))
    return np.column_stack([idx // cols, idx % cols]), cost, expanded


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
