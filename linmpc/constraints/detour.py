"""The passing side of an obstacle that the path in use runs into, as a detour of that path
(see :doc:`/concepts/regions`).

A surprise on the path, with no replanning, leaves the path through an obstacle. Each stretch of
path that runs into one, widened to where the path is clear again, is replaced by the cheapest
way round it on a local grid (:data:`GRID` cells, :data:`REACH` metres round the stretch): a
cell is free where the robot fits, every static obstacle clearing its centre by the robot's
radius and its margin (less half a cell's diagonal, the grid's own rounding: the planner's
notion of a gap the robot fits through), and a step costs its length, more where the cells
have less than :data:`ROOM` beyond that (:data:`CRAMPED`). Dijkstra's search
(:mod:`scipy.sparse.csgraph`) and string pulling, which keeps the room the search found, give
the way. So the way round takes whichever side, and round whichever neighbours, costs least; it
keeps its room where there is room, and passes a gap the robot fits through where there is
none: extra room is a preference, never a filter. Where there is no way round, the stretch is
left as it is: the way is sealed, the region of that piece becomes a wall in front of the
obstacle, and the tracker says so once.

The detour decides the passing side once, from the path, and both controllers use it: the
tracker's regions are built along the detour, and the NMPC starts from it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from linmpc.obstacles.base import Array

ROOM = 0.2
"""Metres beyond the robot's inflation the way round keeps off the obstacles where it can."""
CRAMPED = 40.0
"""How much dearer a step is per metre with no room at all (the cost grows linearly from 0 at
:data:`ROOM` of room): a squeeze is taken only where the way with room is tens of times longer,
or there is none (at 4, `diagonal`'s way squeezed between two discs: 109 s to the goal, not 67;
docs/benchmarks/tuning.md)."""
REACH = 4.0
"""Metres: how far round the stretch the local search looks."""
GRID = 0.1
"""Metres: the local search's cell size, and the spacing of the path's samples it is worked out
on, so that a stretch and its way round are measured alike."""
FIT_ROUNDING = 0.5 * np.sqrt(2.0) * GRID
"""Metres: a cell's centre may lie this much nearer an obstacle than the robot's inflation and
still count as free, as the planner's inflation allows for its cells: a gap the robot fits
through holds a cell of the local grid wherever it lies on it."""
LEAD = 1.0
"""Metres of clear path before and after a stretch that its way round may also replace: room
to leave the path gently, not in a hook at the obstacle."""


def resample(points: Array, spacing: float = GRID) -> Array:
    """The polyline with samples at most ``spacing`` metres apart, its vertices kept.

    Parameters
    ----------
    points : array (n, 2)
        The polyline, metres.
    spacing : float
        Metres.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return np.array(pts, dtype=np.float64)
    # All segments at once (a loop of np.linspace took 0.1 s on a 1.5 km path, rebuilt at
    # every step that brings new static obstacles), with linspace's own arithmetic: the
    # fraction j * (1 / n) of a segment of n samples, and exactly 1 at its end.
    delta = np.diff(pts, axis=0)
    counts = np.maximum(1, np.ceil(np.hypot(delta[:, 0], delta[:, 1]) / spacing)).astype(np.intp)
    seg = np.repeat(np.arange(len(counts)), counts)
    j = np.arange(1, int(counts.sum()) + 1) - np.repeat(np.cumsum(counts) - counts, counts)
    n = counts[seg]
    f = j * (1.0 / n)
    f[j == n] = 1.0
    return np.vstack([pts[:1], pts[seg] + f[:, None] * delta[seg]])


@dataclass(frozen=True)
class Detour:
    """A path moved aside of the static obstacles it runs into (:func:`detour`).

    Attributes
    ----------
    path : ndarray (m, 2)
        The detoured path, sampled every :data:`GRID` metres, metres.
    sides : dict
        Column of each obstacle run into (in the static set) -> its passing side, +1 where the
        way round leaves it on the right; an obstacle with no way round is left out.
    stretches : list of (ndarray (k, 2), ndarray (j, 2))
        Each stretch of the input path that was replaced, and the way round that replaced it.
    sealed : list of (x, y)
        Where the path runs deepest into an obstacle with no way round (metres): the robot does
        not fit past it.
    """

    path: Array
    sides: dict[int, float] = field(default_factory=dict)
    stretches: list[tuple[Array, Array]] = field(default_factory=list)
    sealed: list[tuple[float, float]] = field(default_factory=list)

    @functools.cached_property
    def _measures(self) -> list[tuple[Array, Array, Array, Array]]:
        """Each stretch's bounding box (its corners) and the arc lengths along it and along
        its way round, metres: what :meth:`around` needs of them at every step."""
        out = []
        for old, way in self.stretches:
            along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(old, axis=0).T))]
            ways = np.r_[0.0, np.cumsum(np.hypot(*np.diff(way, axis=0).T))]
            out.append((old.min(axis=0), old.max(axis=0), along, ways))
        return out

    def around(self, points: Array, tolerance: float = 2 * GRID) -> Array:
        """``points`` that lie on a replaced stretch (within ``tolerance`` metres) moved to the
        same fraction of the way along its way round: a reference that ran through the
        obstacle runs round it, at the same time.

        Parameters
        ----------
        points : array (P, 2)
            Metres.
        tolerance : float
            Metres.
        """
        if not self.stretches:
            return points
        out = points
        lo, hi = points.min(axis=0), points.max(axis=0)
        for (old, way), (box_lo, box_hi, along, ways) in zip(
            self.stretches, self._measures, strict=True
        ):
            # The boxes' gap is at most every point's distance: beyond the tolerance, none is on.
            gap = np.maximum(np.maximum(box_lo - hi, lo - box_hi), 0.0)
            if float(gap @ gap) > tolerance * tolerance:
                continue
            d = np.hypot(*(points[:, None, :] - old[None]).transpose(2, 0, 1))  # (P, k)
            on = d.min(axis=1) <= tolerance
            if not on.any():
                continue
            if out is points:
                out = points.copy()
            frac = along[np.argmin(d[on], axis=1)] / max(float(along[-1]), 1e-12)
            at = frac * ways[-1]
            out[on, 0] = np.interp(at, ways, way[:, 0])
            out[on, 1] = np.interp(at, ways, way[:, 1])
        return out


def detour(
    path: Array,
    static: Any,
    inflation: float,
    arena: tuple[float, float, float, float] | None = None,
) -> Detour:
    """The path moved aside of every static obstacle it runs into, and the side each such
    obstacle is passed on (+1: the obstacle on the robot's right).

    Parameters
    ----------
    path : array (n, 2)
        The path in use, metres.
    static : ObstacleSet
        The static obstacles.
    inflation : float
        The robot's radius plus its margin, metres.
    arena : (xmin, ymin, xmax, ymax), optional
        The arena; a detour keeps ``inflation`` inside it.

    Returns
    -------
    Detour
    """
    pts = resample(path)
    if not len(static) or len(pts) < 2:
        return Detour(pts)
    clear = _path_clearance(static, pts, inflation + ROOM)
    into = clear <= 0.0
    if not into.any():
        return Detour(pts)
    out = pts.copy()
    free = clear >= inflation + ROOM
    sides: dict[int, float] = {}
    stretches: list[tuple[Array, Array]] = []
    # Each stretch widened to where the path is clear again on both ends, overlapping ones
    # merged, then replaced from the last back, so that the indices before stay valid.
    spans: list[list[int]] = []
    lead = round(LEAD / GRID)
    for i0, i1 in _stretches(into):
        lo = int(np.flatnonzero(free[: i0 + 1])[-1]) if free[: i0 + 1].any() else 0
        after = np.flatnonzero(free[i1:])
        hi = i1 + int(after[0]) if after.size else len(pts) - 1
        lo, hi = max(0, lo - lead), min(len(pts) - 1, hi + lead)
        if spans and lo <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], hi)
        else:
            spans.append([lo, hi])
    sealed: list[tuple[float, float]] = []
    for lo, hi in reversed(spans):
        way = _aside(out, lo, hi, static, inflation, arena, sides)
        if way is not None:
            stretches.insert(0, (out[lo : hi + 1].copy(), way))
            out = np.vstack([out[:lo], way, out[hi + 1 :]])
        else:
            deepest = lo + int(np.argmin(clear[lo : hi + 1]))
            sealed.insert(0, (float(out[deepest, 0]), float(out[deepest, 1])))
    return Detour(out, sides, stretches, sealed)


CHUNK = 40
"""Path samples (4 m) tested against the obstacles in reach of them at once."""


def _path_clearance(static: Any, pts: Array, reach: float) -> Array:
    """Each sample's least clearance to the static obstacles where it is below ``reach``, and
    some value of at least ``reach`` elsewhere: a chunk of the path at a time, against the
    obstacles in reach of that chunk, not a map's whole set."""
    clear = np.full(len(pts), np.inf)
    for start in range(0, len(pts), CHUNK):
        chunk = pts[start : start + CHUNK]
        zero = np.zeros(len(chunk))
        local = static.near(chunk, zero, reach)
        if len(local):
            clear[start : start + CHUNK] = local.least_clearance(chunk, zero)
    return clear


def _stretches(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The (first, last) indices of each run of True in ``mask``."""
    m = np.r_[False, mask, False].astype(np.int8)
    starts = np.flatnonzero(np.diff(m) == 1)
    ends = np.flatnonzero(np.diff(m) == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _aside(
    pts: Array,
    lo: int,
    hi: int,
    static: Any,
    inflation: float,
    arena: tuple[float, float, float, float] | None,
    sides: dict[int, float],
) -> Array | None:
    """The shortest way round on a local grid from sample ``lo`` of ``pts`` to sample ``hi``
    (Dijkstra over the free cells, then string pulling), or None where there is none."""
    stretch = pts[lo : hi + 1]
    corner = stretch.min(axis=0) - REACH
    far = stretch.max(axis=0) + REACH
    if arena is not None:
        corner = np.maximum(corner, np.asarray(arena[:2]) + inflation)
        far = np.minimum(far, np.asarray(arena[2:]) - inflation)
    cols, rows = (int(v) for v in np.maximum(np.ceil((far - corner) / GRID), 1))
    gx, gy = np.meshgrid(corner[0] + GRID * np.arange(cols), corner[1] + GRID * np.arange(rows))
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    cells = _cell_clearance(static, centres, corner, rows, cols, inflation + ROOM)
    free = cells >= inflation - FIT_ROUNDING
    ends = [_nearest_free(p, corner, free, rows, cols) for p in (pts[lo], pts[hi])]
    if ends[0] is None or ends[1] is None:
        return None
    room = np.clip((cells - inflation) / ROOM, 0.0, 1.0)  # 1 with ROOM to spare, 0 with none
    graph = _grid_graph(free.reshape(rows, cols), 1.0 + CRAMPED * (1.0 - room.reshape(rows, cols)))
    dist, pred = dijkstra(graph, indices=ends[0], return_predecessors=True)
    if not np.isfinite(dist[ends[1]]):
        return None
    chain = [ends[1]]
    while chain[-1] != ends[0]:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    pulled = _pulled(centres[chain], cells[chain], corner, cells, rows, cols)
    way = resample(np.vstack([pts[lo], pulled, pts[hi]]))
    # Which side the way round leaves the obstacle the path runs into deepest on.
    near = static.near(stretch, np.zeros(len(stretch)), inflation)
    clear = near.clearance(stretch, np.zeros(len(stretch)))
    k, j = np.unravel_index(int(np.argmin(clear)), clear.shape)
    u = pts[hi] - pts[lo]
    left = np.array([-u[1], u[0]])
    at = way[int(np.argmin(np.hypot(*(way - stretch[k]).T)))]
    sides[int(near.source[j])] = 1.0 if float(left @ (at - stretch[k])) > 0.0 else -1.0
    return way


def _cell_clearance(
    static: Any, centres: Array, corner: Array, rows: int, cols: int, reach: float
) -> Array:
    """The clearance of each of the local grid's cell ``centres`` (rows x cols from ``corner``,
    flattened) from the static obstacles, metres, capped at ``reach`` (0 inside one).

    Only the obstacles within reach of the grid count. A box or a disc is measured on the
    cells of its own block grown by ``reach``, each against it alone: on a map's thousands of
    boxes the distance from every cell to every box in reach took 0.2 to 0.4 s a detour (2000 x
    2000 cells at 5 cm), and a surprise's disc 15 ms of a step's 40 among a scenario's discs;
    the blocks take milliseconds. Polygons are few, and measured every cell against each."""
    from linmpc.obstacles.set import ObstacleSet

    zero = np.zeros(len(centres))
    local = static.near(centres, zero, reach)
    clear = np.full((rows, cols), reach)
    xs, ys = corner[0] + GRID * np.arange(cols), corner[1] + GRID * np.arange(rows)

    def block_of(x0: float, y0: float, x1: float, y1: float) -> tuple[int, int, int, int]:
        # A cell more either side: the distance decides, not the rounding of x1 + reach.
        j0, j1 = np.searchsorted(xs, (x0 - reach, x1 + reach), side="left")
        i0, i1 = np.searchsorted(ys, (y0 - reach, y1 + reach), side="left")
        return max(i0 - 1, 0), min(i1 + 1, rows), max(j0 - 1, 0), min(j1 + 1, cols)

    for x0, y0, x1, y1 in local.box_bounds:
        i0, i1, j0, j1 = block_of(x0, y0, x1, y1)
        if j0 >= j1 or i0 >= i1:
            continue
        dx = np.maximum(np.maximum(x0 - xs[j0:j1], xs[j0:j1] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - ys[i0:i1], ys[i0:i1] - y1), 0.0)
        block = clear[i0:i1, j0:j1]
        np.minimum(block, np.hypot(dy[:, None], dx[None, :]), out=block)
    for disc in local.circles:  # (the static layer's discs stand still)
        cx, cy, r = disc.x, disc.y, disc.radius
        i0, i1, j0, j1 = block_of(cx - r, cy - r, cx + r, cy + r)
        if j0 >= j1 or i0 >= i1:
            continue
        gap = np.hypot(xs[None, j0:j1] - cx, ys[i0:i1, None] - cy) - r
        block = clear[i0:i1, j0:j1]
        np.minimum(block, np.maximum(gap, 0.0), out=block)
    out = clear.ravel()
    others = ObstacleSet(list(local.polygons))
    if len(others):
        np.minimum(out, np.maximum(others.least_clearance(centres, zero), 0.0), out=out)
    return out


def _cell(p: Array, corner: Array, rows: int, cols: int) -> int | None:
    c, r = (int(v) for v in np.round((p - corner) / GRID))
    return r * cols + c if 0 <= r < rows and 0 <= c < cols else None


def _nearest_free(
    p: Array, corner: Array, free: NDArray[np.bool_], rows: int, cols: int
) -> int | None:
    """The free cell nearest to ``p`` within a metre, or None."""
    at = _cell(p, corner, rows, cols)
    if at is not None and free[at]:
        return at
    idx = np.flatnonzero(free)
    if not idx.size:
        return None
    xy = corner + GRID * np.column_stack([idx % cols, idx // cols])
    d = np.hypot(*(xy - p).T)
    k = int(np.argmin(d))
    return int(idx[k]) if d[k] <= 1.0 else None


def _grid_graph(free: NDArray[np.bool_], factor: Array) -> sparse.csr_matrix:
    """The 8-connected graph of the free cells (a diagonal step needs both cells beside it
    free), edge weights in metres times the mean of the two cells' ``factor``."""
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    heads, tails, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if dr and dc:
            a &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        heads.append(index[r0:r1, c0:c1][a])
        tails.append(index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][a])
        mean = 0.5 * (factor[r0:r1, c0:c1][a] + factor[r0 + dr : r1 + dr, c0 + dc : c1 + dc][a])
        weights.append(GRID * float(np.hypot(dr, dc)) * mean)
    h, t, w = np.concatenate(heads), np.concatenate(tails), np.concatenate(weights)
    n = rows * cols
    return sparse.csr_matrix((np.r_[w, w], (np.r_[h, t], np.r_[t, h])), shape=(n, n))


def _pulled(cells: Array, along: Array, corner: Array, clear: Array, rows: int, cols: int) -> Array:
    """The cell path with every waypoint dropped that a straight line makes unnecessary
    (greedy string pulling), the line keeping the room of the cells it replaces: over cells at
    least as clear as the least clear of them, up to :data:`ROOM` beyond the inflation (so the
    way hugs an obstacle only where the search had to).

    Parameters
    ----------
    cells : array (k, 2)
        The search's cells, metres.
    along : array (k,)
        Their clearances, metres.
    corner : array (2,)
        The local grid's corner, metres.
    clear : array (rows * cols,)
        Every cell's clearance, metres (capped at the inflation plus :data:`ROOM`).
    rows, cols : int
        The grid's size.
    """
    cap = float(clear.max(initial=0.0))

    def farthest_seen(i: int) -> int:
        """The last cell a straight line from cell ``i`` reaches over cells as clear as those
        it replaces (the next cell, if none further): every line from ``i`` tested at once,
        each sampled at half a cell."""
        a, js = cells[i], np.arange(i + 2, len(cells))
        need = np.minimum(np.minimum.accumulate(along[i:]), cap)[js - i]
        counts = np.maximum(2, np.ceil(np.hypot(*(cells[js] - a).T) / (0.5 * GRID)) + 1)
        # Each line's np.linspace(0, 1, n), padded with its end to the longest's length.
        k = np.arange(int(counts.max(initial=2)))[None, :]
        t = np.where(k >= counts[:, None] - 1, 1.0, k * (1.0 / (counts[:, None] - 1)))
        line = a + t[:, :, None] * (cells[js] - a)[:, None, :]
        c, r = np.moveaxis(np.round((line - corner) / GRID).astype(int), 2, 0)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        cell = np.where(inside, r * cols + c, 0)
        ok = (inside & (clear[cell] >= need[:, None])).all(axis=1)
        reached = np.flatnonzero(ok)
        return int(js[reached[-1]]) if reached.size else i + 1

    out, i = [cells[0]], 0
    while i < len(cells) - 1:
        i = farthest_seen(i)
        out.append(cells[i])
    return np.asarray(out)
