"""The lines that bound the free space among obstacle points
(:func:`linmpc.obstacles.points.spread`), in numba's subset of Python.

It does its numpy twin's operations in the same order, so both give the same numbers to the
last bit (:mod:`linmpc.compiled.kernels`). This module imports only numpy."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled.twin import Twin

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def line_through(
    xy: Array,
    radii: Array,
    alive: IntArray,
    left: int,
    i: int,
    px: float,
    py: float,
    r: float,
    inflation: float,
    flat: float,
    stretch: float,
    fit: float,
) -> tuple[float, float, float, float]:
    """The line of point ``i`` seen from (px, py), ``r`` from it, among the ``left`` points
    still alive: its normal, its base (the point's disc's far side along it, before the
    inflation) and the shift that holds the points it covers; turned along the chord of the
    wall about it where that keeps (px, py) inside (:func:`spread_loop`).

    Parameters
    ----------
    xy, radii : arrays (k, 2), (k,)
        The points and their radii, metres.
    alive : array (k,) of intp
        The rows still alive, the first ``left`` of it.
    left, i : int
        How many are alive, and the line's point.
    px, py, r : float
        Where the line is seen from, and its distance from the point, metres.
    inflation, flat, stretch, fit : float
        Metres (:func:`spread_loop`).
    """
    qx, qy = xy[i, 0], xy[i, 1]
    if r > 1e-9:
        nx, ny = (px - qx) / max(r, 1e-12), (py - qy) / max(r, 1e-12)
    else:
        nx, ny = 1.0, 0.0
    base = qx * nx + qy * ny + radii[i]
    # The ends of the stretch of wall about the hit set the line's direction.
    lo, hi, t_lo, t_hi = -1, -1, math.inf, -math.inf
    for m in range(left):
        j = alive[m]
        if (xy[j, 0] - qx) ** 2 + (xy[j, 1] - qy) ** 2 <= stretch * stretch and xy[j, 0] * nx + xy[
            j, 1
        ] * ny + radii[j] <= base + fit:
            t = xy[j, 1] * nx - xy[j, 0] * ny
            if t < t_lo:
                lo, t_lo = j, t
            if t > t_hi:
                hi, t_hi = j, t
    cx, cy = xy[hi, 0] - xy[lo, 0], xy[hi, 1] - xy[lo, 1]
    length = math.hypot(cx, cy)
    mx, my = cy / max(length, 1e-12), -cx / max(length, 1e-12)
    if mx * (px - qx) + my * (py - qy) < 0.0:
        mx, my = -mx, -my
    base2 = qx * mx + qy * my + radii[i]
    shift, shift2 = 0.0, 0.0
    for m in range(left):
        j = alive[m]
        along = xy[j, 0] * nx + xy[j, 1] * ny + radii[j]
        if along <= base + flat and along - base > shift:
            shift = along - base
        along2 = xy[j, 0] * mx + xy[j, 1] * my + radii[j]
        if along2 <= base2 + flat and along2 - base2 > shift2:
            shift2 = along2 - base2
    slack = nx * px + ny * py - (base + shift + inflation)
    slack2 = mx * px + my * py - (base2 + shift2 + inflation)
    if length > 1e-9 and slack >= 0.0 and slack2 >= 0.0:
        return mx, my, base2, shift2
    return nx, ny, base, shift


def spread_loop(
    xy: Array,
    radii: Array,
    p: Array,
    inflation: float,
    within: float,
    flat: float,
    stretch: float,
    fit: float,
    picks: IntArray,
    normals: Array,
    offsets: Array,
) -> None:
    """:func:`~linmpc.obstacles.points.spread` at each of ``p``, into ``picks``, ``normals``
    and ``offsets`` (set to -1, 0 and -inf beforehand; their second axis is the count).

    Parameters
    ----------
    xy : array (k, 2)
        The points, metres.
    radii : array (k,)
        Their radii, metres.
    p : array (P, 2)
        Where the free space is asked about, metres.
    inflation, within, flat, stretch, fit : float
        Metres.
    picks : array (P, count) of intp
    normals : array (P, count, 2)
    offsets : array (P, count)
        Written.
    """
    k, count = xy.shape[0], picks.shape[1]
    alive = np.empty(k, dtype=np.intp)  # the rows still alive, in order, at its start
    dist = np.empty(k)
    clear = np.empty(k)
    # A point beyond this squared distance is beyond ``within`` (with room for the rounding),
    # and its hypot is not taken.
    rmax = 0.0
    for j in range(k):
        rmax = max(rmax, radii[j])
    reach2 = (within + rmax) ** 2 * (1.0 + 1e-9) + 1e-12
    for a in range(p.shape[0]):
        px, py = p[a, 0], p[a, 1]
        left = 0
        for j in range(k):
            dx, dy = px - xy[j, 0], py - xy[j, 1]
            if dx * dx + dy * dy > reach2:
                continue
            dist[j] = math.hypot(dx, dy)
            clear[j] = dist[j] - radii[j]
            if clear[j] <= within:
                alive[left] = j
                left += 1
        for line in range(count):
            if left == 0:
                break
            i, best = -1, math.inf
            for m in range(left):
                j = alive[m]
                if clear[j] < best:
                    i, best = j, clear[j]
            nx, ny, base, shift = line_through(
                xy, radii, alive, left, i, px, py, dist[i], inflation, flat, stretch, fit
            )
            kept = 0
            for m in range(left):
                j = alive[m]
                if xy[j, 0] * nx + xy[j, 1] * ny + radii[j] > base + flat:
                    alive[kept] = j
                    kept += 1
            left = kept
            picks[a, line] = i
            normals[a, line, 0], normals[a, line, 1] = nx, ny
            offsets[a, line] = base + shift + inflation


SPREAD = Twin(
    "spread",
    spread_loop,
    signature=(
        "void(f8[:, ::1], f8[::1], f8[:, ::1], f8, f8, f8, f8, f8, intp[:, ::1], f8[:, :, ::1],"
        " f8[:, ::1])"
    ),
    numpy="linmpc.obstacles.points:spread",
    helpers=(line_through,),
)
"""The ``spread`` kernel."""
