"""Polylines in metres: repeated points dropped (:func:`distinct`), and vertices dropped within a
tolerance of the line (:func:`simplify`). The references and the static obstacles' regions
share them."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def simplify(points: Array, tolerance: float) -> Array:
    """The polyline ``points`` with every vertex dropped that lies within ``tolerance`` metres
    of the simplified line (Douglas-Peucker); the ends are kept.

    Parameters
    ----------
    points : array (n, 2)
        The polyline, metres.
    tolerance : float
        Metres.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 1e-9]
    pts = pts[keep]
    if len(pts) < 3:
        return np.asarray(pts, dtype=np.float64)
    kept = np.zeros(len(pts), dtype=bool)
    kept[[0, -1]] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = pts[i], pts[j]
        d = b - a
        length = float(np.hypot(*d))
        mid = pts[i + 1 : j]
        if length < 1e-12:
            dist = np.hypot(*(mid - a).T)
        else:
            dist = np.abs(d[0] * (mid[:, 1] - a[1]) - d[1] * (mid[:, 0] - a[0])) / length
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            kept[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return np.asarray(pts[kept], dtype=np.float64)


def distinct(points: ArrayLike) -> Array:
    """``points`` (n, 2) without the repeats of the point before (a stop, a turn on the spot).

    Parameters
    ----------
    points : array (n, 2)
        Metres.
    """
    pts = np.asarray(points, dtype=np.float64)
    return pts[np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 1e-9]]
