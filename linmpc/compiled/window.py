"""The window tests of :meth:`linmpc.obstacles.ObstacleSet.near`, in numba's subset of Python:
which bounding boxes meet a window, and the same with the moving discs swept over the
horizon's times.

Each does its numpy twin's operations in the same order, so both give the same numbers to the
last bit (:mod:`linmpc.compiled.kernels`). This module imports only numpy."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled.twin import Twin

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def swept_window_loop(
    bbox: Array,
    rows: Array,
    radii: Array,
    slot: IntArray,
    first: float,
    last: float,
    x0: float,
    y0: float,
    x1: float,
    y1: float,
    out: IntArray,
) -> int:
    """The window test of :meth:`~linmpc.obstacles.ObstacleSet.near` for a set with moving
    discs: each moving disc's box swept from time ``first`` to ``last``
    (:meth:`linmpc.obstacles.circle.Discs.swept`), the others' own; writes the columns whose
    box meets the window from (x0, y0) to (x1, y1), in order, to the start of ``out`` and
    returns how many.

    Parameters
    ----------
    bbox : array (4, n)
        The columns' boxes, rows x0, y0, x1, y1, metres.
    rows, radii : arrays (k, 5), (k,)
        The moving discs' rows (x, y, vx, vy, t0) and radii.
    slot : array (n,) of intp
        Each column's moving disc, or -1.
    first, last : float
        The times' span, seconds.
    x0, y0, x1, y1 : float
        The window, metres.
    out : array (n,) of intp
        Written.
    """
    count = 0
    for j in range(bbox.shape[1]):
        m = slot[j]
        if m < 0:
            bx0, by0, bx1, by1 = bbox[0, j], bbox[1, j], bbox[2, j], bbox[3, j]
        else:
            fx = rows[m, 0] + rows[m, 2] * (first - rows[m, 4])
            fy = rows[m, 1] + rows[m, 3] * (first - rows[m, 4])
            lx = rows[m, 0] + rows[m, 2] * (last - rows[m, 4])
            ly = rows[m, 1] + rows[m, 3] * (last - rows[m, 4])
            bx0, by0 = min(fx, lx) - radii[m], min(fy, ly) - radii[m]
            bx1, by1 = max(fx, lx) + radii[m], max(fy, ly) + radii[m]
        if bx1 >= x0 and bx0 <= x1 and by1 >= y0 and by0 <= y1:
            out[count] = j
            count += 1
    return count


SWEPT_WINDOW = Twin(
    "swept_window",
    swept_window_loop,
    signature=(
        "intp(f8[:, ::1], f8[:, ::1], f8[::1], intp[::1], f8, f8, f8, f8, f8, f8, intp[::1])"
    ),
    numpy="linmpc.obstacles.set:ObstacleSet.within",
)
"""The ``swept_window`` kernel."""


def in_window_loop(bbox: Array, x0: float, y0: float, x1: float, y1: float, out: IntArray) -> int:
    """The window test of :meth:`~linmpc.obstacles.ObstacleSet.near`: writes the columns of the
    bounding boxes that meet the window, in order, to the start of ``out`` and returns how many.

    Parameters
    ----------
    bbox : array (4, n)
        The rows x0, y0, x1, y1 of n bounding boxes, metres (C-ordered float64).
    x0, y0, x1, y1 : float
        The window's corners, metres.
    out : array (n,) of intp
        Written with the columns kept.
    """
    count = 0
    for j in range(bbox.shape[1]):
        if bbox[2, j] >= x0 and bbox[0, j] <= x1 and bbox[3, j] >= y0 and bbox[1, j] <= y1:
            out[count] = j
            count += 1
    return count


IN_WINDOW = Twin(
    "in_window",
    in_window_loop,
    signature="intp(f8[:, ::1], f8, f8, f8, f8, intp[::1])",
    numpy="linmpc.obstacles.window:within",
)
"""The ``in_window`` kernel."""
