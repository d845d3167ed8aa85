"""The least clearance from many points to many obstacles (a run's samples against a map's
boxes), in bounded memory, in a time that grows with the obstacles near the points."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from linmpc.obstacles import window
from linmpc.obstacles.base import Array, IntArray

BLOCK_PAIRS = 250_000
"""Point-obstacle pairs per block (about 40 MB)."""
LOCAL_POINTS = 256
"""Consecutive points taken together against their neighbouring obstacles."""
LOCAL_REACH = 1.0
"""Metres: how near an obstacle's bounding box must first come to be a neighbour."""


class Obstacles(Protocol):
    """What :func:`least` asks of the obstacles (an :class:`~linmpc.obstacles.ObstacleSet`)."""

    def __len__(self) -> int: ...

    def within(self, lo: window.Corner, hi: window.Corner, times: ArrayLike) -> IntArray:
        """The columns whose bounding boxes meet the window from ``lo`` to ``hi``.

        Parameters
        ----------
        lo, hi : (float, float)
            The window's corners, metres.
        times : array
            Seconds.
        """
        ...

    def subset(self, keep: IntArray) -> Obstacles:
        """The obstacles of the columns ``keep``.

        Parameters
        ----------
        keep : ndarray of int
            Columns, increasing.
        """
        ...

    def clearance(self, points: ArrayLike, times: ArrayLike) -> Array:
        """Clearances (P, n) from each point, metres.

        Parameters
        ----------
        points : array (P, 2)
            Metres.
        times : array (P,)
            Seconds.
        """
        ...


def least(
    obstacles: Obstacles, points: ArrayLike, times: ArrayLike, since: ArrayLike | None = None
) -> Array:
    """Clearance (P,) in metres from each point to the nearest of ``obstacles``; inf with none.

    Consecutive points that lie close together (a run's samples, a path's) are taken in blocks
    of :data:`LOCAL_POINTS`, each against only the obstacles whose bounding boxes come near it;
    a point with none near looks again farther out. The pairs go through at most
    :data:`BLOCK_PAIRS` at a time, so memory stays bounded however many points and however many
    obstacles (a map's boxes).

    Parameters
    ----------
    obstacles : Obstacles
        The obstacles (an ObstacleSet).
    points : array (P, 2)
        Positions in metres.
    times : array (P,)
        Their times in seconds.
    since : array (n,), optional
        Per obstacle (in the set's column order), the time in seconds from which it counts;
        before it the obstacle is ignored (a surprise that has not appeared).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    t = np.asarray(times, dtype=float).reshape(-1)
    since_all = None if since is None else np.asarray(since, dtype=float).reshape(-1)
    out = np.full(len(p), np.inf)
    if len(obstacles) == 0:
        return out
    for a in range(0, len(p), LOCAL_POINTS):
        todo = np.arange(a, min(a + LOCAL_POINTS, len(p)))
        reach = LOCAL_REACH
        while todo.size:
            lo, hi = window.round_out(*window.window(p[todo], reach))
            cols = obstacles.within(lo, hi, t[todo])
            if cols.size == len(obstacles):
                out[todo] = _blocked(obstacles, p[todo], t[todo], since_all)
                break
            got = np.full(todo.size, np.inf)
            if cols.size:
                part = None if since_all is None else since_all[cols]
                got = _blocked(obstacles.subset(cols), p[todo], t[todo], part)
            # Every obstacle left out is farther than ``reach`` from all these points.
            found = got <= reach
            out[todo[found]] = got[found]
            todo = todo[~found]
            reach *= 4.0
    return out


def _blocked(obstacles: Obstacles, p: Array, t: Array, since: Array | None) -> Array:
    """The least clearance over every obstacle of the set, in blocks of bounded size."""
    out = np.empty(len(p))
    block = max(1, BLOCK_PAIRS // len(obstacles))
    for a in range(0, len(p), block):
        b = min(a + block, len(p))
        clear = obstacles.clearance(p[a:b], t[a:b])
        if since is not None:
            clear = np.where(t[a:b, None] + 1e-9 >= since[None, :], clear, np.inf)
        out[a:b] = clear.min(axis=1)
    return out
