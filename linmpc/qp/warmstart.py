"""The warm start of the next step's QP: the previous duals with each cut's dual moved to the
slot its obstacle holds now (:func:`moved_duals`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from linmpc.constraints.rows import LINE_IDS

if TYPE_CHECKING:
    from linmpc.obstacles import ObstacleSet

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def moved_duals(
    y: Array,
    rows: slice,
    ids: IntArray,
    prev: IntArray,
    later: IntArray,
    now: tuple[ObstacleSet, object],
    before: tuple[ObstacleSet, object],
) -> Array:
    """The previous duals ``y`` with each cut's dual moved to where its obstacle is now.

    A wall the plan presses against binds one stage earlier at each step (the nominal is
    the previous plan shifted), and in whichever slot its obstacle now holds: left where it
    was, its multiplier (hundreds, on a wall) would press on another obstacle, or on none,
    and OSQP spends tens of iterations moving it. So the dual of a box's or a polygon's cut
    goes to the slot of the same obstacle one stage earlier (at the last stage, the same
    stage), and to none where that obstacle is no longer kept. A disc's cut is not taken at
    the nominal's nearest point (it is turned to the tangent through the robot, or taken
    where a moving disc will be), so it does not move down the horizon with the plan, and
    its dual stays in its row: moved too, they had raised the 90th percentile of OSQP's
    iterations on ``clutter`` from 30 to 90. On three generated building maps this took
    OSQP's mean iterations per step from 37 to 29 and the 90th percentile from 90 to 40
    (docs/benchmarks/maps.md). Only for a backend that asks for it (``follows_cuts``).

    Parameters
    ----------
    y : array (m,)
        The previous step's duals.
    rows : slice
        The cut rows in ``y``.
    ids, prev : arrays (N, M) of intp
        Each slot's obstacle or line (-1: empty) now and at the step before.
    later : array (N,) of intp
        The stage each stage takes its dual from (``k + 1``; the last stage, its own).
    now, before : (ObstacleSet, Corridor or None)
        The set the columns were numbered in and the corridor, now and at the step before.
    """
    old = y[rows].reshape(ids.shape)
    # No cut bound: nothing to move. (ADMM leaves round-off, 1e-22, on free rows; a binding
    # cut's multiplier is 1 or more.)
    if float(np.abs(old).max(initial=0.0)) <= 1e-6:
        return y
    # An obstacle's column means the same obstacle in a set numbered alike; a region's line
    # number, the same line of the same corridor.
    same_set = now[0].numbered_like(before[0])
    same_lines = now[1] is not None and now[1] is before[1]
    if not (same_set or same_lines):
        return y
    y = y.copy()
    same = prev[later][:, None, :] == ids[:, :, None]  # (N, M now, M before)
    line = ids >= LINE_IDS // 2
    # A box's or a polygon's cut (columns after the discs), and a region's line, move.
    moves = (line & same_lines) | (~line & (ids >= len(now[0].circles)) & same_set)
    same &= moves[:, :, None]
    moved = np.matmul(same, old[later][:, :, None])[..., 0]
    y[rows] = np.where(moves, moved, old).ravel()
    return y
