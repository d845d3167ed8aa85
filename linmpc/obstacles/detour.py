"""The passing side of an obstacle that the path in use runs into, as a detour of that path
(see :doc:`/concepts/regions`).

A surprise on the path, with no replanning, leaves the path through an obstacle. Each stretch of
path that runs into one, widened to where the path is clear again, is replaced by the shortest
way round it on a local grid (:data:`GRID` cells, :data:`REACH` metres round the stretch): the
static obstacles rasterised and grown by the robot's radius, its margin and :data:`ROOM`, an A*
search and string pulling (:mod:`planners`). So the way round takes whichever side, and round
whichever neighbours, is shortest, and never through a gap the robot does not fit. Where there
is no way round, the stretch is left as it is: the way is sealed, and the region of that piece
becomes a wall in front of the obstacle.

The detour decides the passing side once, from the path, and both controllers use it: the
tracker's regions are built along the detour, and the NMPC starts from it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from linmpc.obstacles.base import Array

SPACING = 0.1
"""Metres between the samples of the path the detour is worked out on."""
ROOM = 0.2
"""Metres the detour clears the grown obstacles by."""
REACH = 4.0
"""Metres: how far round the stretch the local search looks."""
GRID = 0.1
"""Metres: the local search's cell size."""


def resample(points: Array, spacing: float = SPACING) -> Array:
    """The polyline ``points`` (n, 2) with samples at most ``spacing`` metres apart, its
    vertices kept."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(float(np.hypot(*(b - a))) / spacing)))
        f = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + f * (b - a))
    return np.vstack(out)


@dataclass(frozen=True)
class Detour:
    """A path moved aside of the static obstacles it runs into (:func:`detour`).

    Attributes
    ----------
    path : ndarray (m, 2)
        The detoured path, sampled every :data:`SPACING` metres, metres.
    sides : dict
        Column of each obstacle run into (in the static set) -> its passing side, +1 where the
        way round leaves it on the right; an obstacle with no way round is left out.
    stretches : list of (ndarray (k, 2), ndarray (j, 2))
        Each stretch of the input path that was replaced, and the way round that replaced it.
    """

    path: Array
    sides: dict[int, float] = field(default_factory=dict)
    stretches: list[tuple[Array, Array]] = field(default_factory=list)

    def around(self, points: Array, tolerance: float = 2 * SPACING) -> Array:
        """``points`` (P, 2) that lie on a replaced stretch (within ``tolerance`` metres)
        moved to the same fraction of the way along its way round: a reference that ran
        through the obstacle runs round it, at the same time."""
        if not self.stretches:
            return points
        out = points
        for old, way in self.stretches:
            d = np.hypot(*(points[:, None, :] - old[None]).transpose(2, 0, 1))  # (P, k)
            on = d.min(axis=1) <= tolerance
            if not on.any():
                continue
            if out is points:
                out = points.copy()
            along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(old, axis=0).T))]
            frac = along[np.argmin(d[on], axis=1)] / max(float(along[-1]), 1e-12)
            ways = np.r_[0.0, np.cumsum(np.hypot(*np.diff(way, axis=0).T))]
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
    zero = np.zeros(len(pts))
    clear = static.least_clearance(pts, zero)
    into = clear <= 0.0
    if not into.any():
        return Detour(pts)
    out = pts.copy()
    free = clear >= inflation + ROOM
    sides: dict[int, float] = {}
    stretches: list[tuple[Array, Array]] = []
    # From the last stretch back, so that the indices of the ones before stay valid.
    for i0, i1 in reversed(_stretches(into)):
        # Widen the stretch to where the path is clear again on both ends.
        lo = int(np.flatnonzero(free[: i0 + 1])[-1]) if free[: i0 + 1].any() else 0
        hi_free = np.flatnonzero(free[i1:])
        hi = i1 + int(hi_free[0]) if hi_free.size else len(pts) - 1
        way = _aside(out, lo, hi, static, inflation, arena, sides)
        if way is not None:
            stretches.insert(0, (out[lo : hi + 1].copy(), way))
            out = np.vstack([out[:lo], way, out[hi + 1 :]])
    return Detour(out, sides, stretches)


def _stretches(mask: Array) -> list[tuple[int, int]]:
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
    """The shortest way round on a local grid (A* and string pulling) from sample ``lo`` of
    ``pts`` to sample ``hi``, or None where there is none."""
    import planners
    from linmpc.obstacles.raster import rasterise
    from planners.anyangle import shortcut

    stretch = pts[lo : hi + 1]
    corner = stretch.min(axis=0) - REACH
    far = stretch.max(axis=0) + REACH
    if arena is not None:
        corner = np.maximum(corner, arena[:2])
        far = np.minimum(far, arena[2:])
    shape = np.maximum(np.ceil((far - corner) / GRID).astype(int), 1)
    grid = planners.OccupancyGrid(np.zeros((shape[1], shape[0]), dtype=bool), GRID, tuple(corner))
    near = static.near(np.array([corner, far]), np.zeros(2), 0.0)
    grid = planners.OccupancyGrid(rasterise(near, grid), GRID, grid.origin)
    blocked = grid.inflate(inflation + ROOM, border=arena is not None)
    ends = []
    for x, y in (pts[lo], pts[hi]):
        cell = blocked.cell_of(float(x), float(y))
        if not blocked.contains(cell):
            return None
        ends.append(blocked.nearest_free(cell, 1.0))
    if ends[0] is None or ends[1] is None:
        return None
    try:
        found = planners.astar(blocked, ends[0], ends[1])
    except planners.NoPathError:
        return None
    way = blocked.centers(shortcut(blocked, found.cells))
    way = resample(np.vstack([pts[lo], way, pts[hi]]))
    # Which side the way round leaves the obstacle the path runs into deepest on.
    clear = near.clearance(stretch, np.zeros(len(stretch)))
    k, j = np.unravel_index(int(np.argmin(clear)), clear.shape)
    u = pts[hi] - pts[lo]
    left = np.array([-u[1], u[0]])
    at = way[int(np.argmin(np.hypot(*(way - stretch[k]).T)))]
    sides[int(near.source[j])] = 1.0 if float(left @ (at - stretch[k])) > 0.0 else -1.0
    return way
