"""Costmaps: cell cost factors that grow near obstacles, for paths that keep off the walls."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planners.grid import OccupancyGrid


def inflation_costs(
    grid: OccupancyGrid,
    *,
    weight: float = 4.0,
    decay: float = 2.0,
    inscribed: float = 0.0,
    cutoff: float = math.inf,
) -> NDArray[np.float64]:
    """An inflation layer: a cost factor that decays exponentially with distance from obstacles.

    As in ROS costmap_2d, the factor of a free cell at distance d (metres, between cell centres)
    from the nearest blocked cell is ``1 + weight * exp(-decay * (d - inscribed))`` for
    ``d < cutoff`` and 1 beyond. Pass the result as ``costs=`` to :func:`planners.astar`: a
    path then pays up to ``1 + weight`` times its length near walls, and takes a longer way
    round when that keeps it clear at a smaller total cost.

    Parameters
    ----------
    grid : OccupancyGrid
        Usually the inflated grid the planner searches.
    weight : float
        Extra cost factor right at ``inscribed`` (>= 0; 0 gives all ones).
    decay : float
        Exponential decay rate in 1/m (> 0).
    inscribed : float
        Distance in metres at which the extra cost is ``weight``; closer cells pay at most that.
    cutoff : float
        Distance in metres beyond which cells cost 1.

    Returns
    -------
    ndarray of float, shape (rows, cols)
        Factors >= 1 (blocked cells get ``1 + weight``; the planner never enters them anyway).
    """
    for name, value, low in (("weight", weight, 0.0), ("decay", decay, 0.0)):
        if not (math.isfinite(value) and value >= low):
            raise ValueError(f"{name} must be a finite number >= {low}, got {value!r}")
    if decay == 0.0:
        raise ValueError("decay must be > 0 1/m, got 0")
    if not (math.isfinite(inscribed) and inscribed >= 0.0) or not cutoff >= 0.0:
        raise ValueError(f"inscribed and cutoff must be >= 0 m, got {inscribed!r}, {cutoff!r}")
    if weight == 0.0 or not grid.occupied.any():
        return np.ones(grid.shape)
    dist = ndimage.distance_transform_edt(~grid.occupied, sampling=grid.resolution)
    extra = weight * np.exp(-decay * np.maximum(dist - inscribed, 0.0))
    extra[dist >= cutoff] = 0.0
    return np.asarray(1.0 + extra, dtype=float)
