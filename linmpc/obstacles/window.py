"""The spatial window of :meth:`~linmpc.obstacles.ObstacleSet.near`: a box round the points of a
horizon, rounded out to whole cells so that nearby queries share one, and the test of which bounding
boxes meet it (compiled with the ``fast`` extra, :func:`linmpc.compiled.window.in_window_loop`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from linmpc.compiled import kernels
from linmpc.obstacles.base import Array, IntArray

Corner = tuple[float, float]

CELL = 1.0
"""Metres: the cells a large set's windows are rounded out to (a superset: still exact)."""


def window(points: ArrayLike, distance: float) -> tuple[Corner, Corner]:
    """The box of ``points`` grown by ``distance``: its lower and upper corners (x, y), metres.

    Parameters
    ----------
    points : array (P, 2)
        Positions in metres.
    distance : float
        Metres.
    """
    # Four numbers: plain floats cost less than array reductions, once per controller step.
    xs, ys = np.asarray(points, dtype=float).reshape(-1, 2).T.tolist()
    return (min(xs) - distance, min(ys) - distance), (max(xs) + distance, max(ys) + distance)


def round_out(lo: Corner, hi: Corner, cell: float = CELL) -> tuple[Corner, Corner]:
    """The window from ``lo`` to ``hi`` rounded out to whole cells of ``cell`` metres.

    Parameters
    ----------
    lo, hi : (float, float)
        The window's corners, metres.
    cell : float
        Metres.
    """
    return (
        (math.floor(lo[0] / cell) * cell, math.floor(lo[1] / cell) * cell),
        (math.ceil(hi[0] / cell) * cell, math.ceil(hi[1] / cell) * cell),
    )


def holds(lo: Corner, hi: Corner, inner_lo: Corner, inner_hi: Corner) -> bool:
    """Whether the window from ``lo`` to ``hi`` contains the one from ``inner_lo`` to
    ``inner_hi``.

    Parameters
    ----------
    lo, hi : (float, float)
        The outer window's corners, metres.
    inner_lo, inner_hi : (float, float)
        The inner window's corners, metres.
    """
    return (
        lo[0] <= inner_lo[0]
        and lo[1] <= inner_lo[1]
        and hi[0] >= inner_hi[0]
        and hi[1] >= inner_hi[1]
    )


def within(box: Array, lo: Corner, hi: Corner) -> IntArray:
    """The columns, in order, of the bounding boxes ``box`` (4, n: rows x0, y0, x1, y1) that
    meet the window from ``lo`` to ``hi``.

    Parameters
    ----------
    box : ndarray (4, n)
        Bounding boxes, metres, each row contiguous.
    lo, hi : (float, float)
        The window's corners, metres.
    """
    kernel = kernels.get("in_window")
    if kernel is None:
        return np.flatnonzero(
            (box[2] >= lo[0]) & (box[0] <= hi[0]) & (box[3] >= lo[1]) & (box[1] <= hi[1])
        )
    cols = np.empty(box.shape[1], dtype=np.intp)
    return cols[: kernel(box, lo[0], lo[1], hi[0], hi[1], cols)]
