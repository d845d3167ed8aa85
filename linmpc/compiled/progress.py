"""The progress reference's loops, in numba's subset of Python: its window of the path
(:meth:`linmpc.reference.progress.Progress.window`) and its rows in the QP
(:meth:`linmpc.qp.layout.SparseLayout.fill_progress`).

Each does its numpy twin's operations in the same order, so both give the same numbers to the
last bit (:mod:`linmpc.compiled.kernels`). This module imports only numpy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled.twin import Twin

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def progress_rows_loop(
    theta: Array,
    points: Array,
    tangents: Array,
    target: Array,
    length: float,
    states: Array,
    err_values: Array,
    l: Array,
    u: Array,
    q: Array,
    zbar: Array,
    at: Any,
    speed_weight: float,
    dt: float,
) -> None:
    """:meth:`~linmpc.qp.layout.SparseLayout.fill_progress` as one loop, the same operations
    in the same order.

    Parameters
    ----------
    theta, points, tangents, target, length
        As for :meth:`~linmpc.qp.layout.SparseLayout.fill_progress` (points and tangents of
        stages 1..N).
    states : array (N + 1, nx)
        The nominal states; the position leads each.
    err_values : array (N, 2, 2)
        The error rows' varying values, written.
    l, u, q, zbar : arrays
        The row bounds, the linear cost and the nominal, written.
    at : array (6,) of int64
        The first index of the error rows, of the progress's initial row, of the progress's
        upper bounds, and the columns of nu, theta and the errors.
    speed_weight, dt : float
        The path speed's weight, and the step in seconds.
    """
    r_err, r_pinit, r_top, c_nu, c_theta, c_err = at[0], at[1], at[2], at[3], at[4], at[5]
    for k in range(points.shape[0]):
        tx, ty = tangents[k, 0], tangents[k, 1]
        nx, ny = -ty, tx
        px, py = points[k, 0], points[k, 1]
        err_values[k, 0, 0], err_values[k, 0, 1] = -nx, -ny
        err_values[k, 1, 0], err_values[k, 1, 1] = -tx, -ty
        contour = -(nx * px + ny * py)
        lag = theta[k + 1] - (tx * px + ty * py)
        l[r_err + 2 * k] = u[r_err + 2 * k] = contour
        l[r_err + 2 * k + 1] = u[r_err + 2 * k + 1] = lag
        u[r_top + k] = length
        q[c_nu + k] = -2.0 * speed_weight * target[k]
        zbar[c_nu + k] = (theta[k + 1] - theta[k]) / dt
        ox, oy = states[k + 1, 0] - px, states[k + 1, 1] - py
        zbar[c_err + 2 * k] = nx * ox + ny * oy
        zbar[c_err + 2 * k + 1] = tx * ox + ty * oy
    l[r_pinit] = u[r_pinit] = theta[0]
    for k in range(theta.shape[0]):
        zbar[c_theta + k] = theta[k]


PROGRESS_ROWS = Twin(
    "progress_rows",
    progress_rows_loop,
    signature=(
        "void(f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8, f8[:, ::1], f8[:, :, ::1], "
        "f8[::1], f8[::1], f8[::1], f8[::1], intp[::1], f8, f8)"
    ),
    numpy="linmpc.qp.layout:SparseLayout.fill_progress",
)
"""The ``progress_rows`` kernel."""


def progress_window_loop(
    points: Array,
    s: Array,
    unit: Array,
    mid: Array,
    heading_at: Array,
    rate: Array,
    length: float,
    x: float,
    y: float,
    heading: float,
    target: float,
    lo: float,
    hi: float,
    plan: Array,
    limits: Array,
    theta: Array,
    where: Array,
    tangents: Array,
    headings: Array,
    goal: Array,
) -> float:
    """:meth:`linmpc.reference.progress.Progress.window` for a path of two points or more as one
    loop, with numpy's operations in their order (``np.interp`` as numpy computes it). Returns the
    robot's progress; writes each stage's progress, the path's points, tangents and headings there,
    and the path speed's target.

    Parameters
    ----------
    points, s, unit : arrays (n, 2), (n,), (n - 1, 2)
        The path's points, their arc lengths and the segments' unit vectors
        (:class:`~linmpc.reference.progress.Path`).
    mid, heading_at, rate : arrays
        The headings' knots, the headings there and the turn rates between (``Path``).
    length : float
        The path's length, metres.
    x, y, heading : float
        The robot's pose.
    target : float
        The path speed's target before its caps, m/s.
    lo, hi : float
        The stretch the robot is projected on, metres along the path.
    plan : array (N + 1,) or (0,)
        The last plan's progress, when the step follows it; else empty.
    limits : array (5,)
        ``dt``, ``w_max`` and the module's ``TURN_SHARE``, ``BEND_FLOOR`` and ``BRAKE``.
    theta, where, tangents, headings, goal : arrays
        Written: (N + 1,), (N + 1, 2), (N + 1, 2), (N + 1,), (N,).
    """
    dt, w_max, turn_share, bend_floor, brake = limits[0], limits[1], limits[2], limits[3], limits[4]
    N = theta.shape[0] - 1
    segments = unit.shape[0]
    theta0 = min(max(project(points, s, unit, x, y, lo, hi), lo), min(hi, length))
    if plan.shape[0] == N + 1:  # the last plan shifted by a stage, never backwards
        theta[0] = theta0
        for k in range(1, N):
            theta[k] = plan[k + 1]
        theta[N] = plan[N] + (plan[N] - plan[N - 1])
        running = -math.inf
        for k in range(N + 1):
            running = max(running, min(max(theta[k], theta0), length))
            theta[k] = running
    else:
        step = target * dt
        for k in range(N + 1):
            theta[k] = min(theta0 + step * k, length)
    # The path there (Path.at) and its curvature (Path.curvature).
    for k in range(N + 1):
        th = min(max(theta[k], 0.0), length)
        h = interpolated(mid, heading_at, th)
        headings[k] = h
        tangents[k, 0], tangents[k, 1] = math.cos(h), math.sin(h)
        i = min(max(int(np.searchsorted(s, th, side="right")) - 1, 0), segments - 1)
        where[k, 0] = points[i, 0] + (th - s[i]) * unit[i, 0]
        where[k, 1] = points[i, 1] + (th - s[i]) * unit[i, 1]
    turn = (heading + ((headings[0] - heading + math.pi) % (2.0 * math.pi) - math.pi)) - headings[0]
    for k in range(N + 1):
        headings[k] = headings[k] + turn
    facing = max(0.0, math.cos(heading - headings[0]))
    for k in range(N):
        j = int(np.searchsorted(mid, theta[k], side="right")) - 1
        curvature = rate[min(max(j, 0), rate.shape[0] - 1)]
        bend = turn_share * w_max / max(curvature, 1e-9)
        end = math.sqrt(2.0 * brake * max(length - theta[k], 0.0))
        goal[k] = min(facing * min(target, max(bend, bend_floor * target)), end)
    return theta0


def project(
    points: Array, s: Array, unit: Array, x: float, y: float, lo: float, hi: float
) -> float:
    """The projection of :meth:`~linmpc.reference.progress.Path.nearest`: the arc length of the
    point nearest to ``(x, y)`` on the segments that meet ``[lo, hi]``, each clipped to it (the
    first of ties).

    Parameters
    ----------
    points, s, unit : arrays (n, 2), (n,), (n - 1, 2)
        The path's points, their arc lengths and the segments' unit vectors.
    x, y : float
        The point, metres.
    lo, hi : float
        The stretch searched, metres along the path.
    """
    segments = unit.shape[0]
    i0 = max(0, int(np.searchsorted(s, lo, side="right")) - 1)
    i1 = min(segments, int(np.searchsorted(s, hi, side="left")) + 1)
    if i1 <= i0:
        i0, i1 = 0, segments
    best, at = math.inf, 0.0
    for j in range(i0, i1):
        first = max(lo - s[j], 0.0)
        last = max(first, min(s[j + 1], hi) - s[j])
        rx, ry = x - points[j, 0], y - points[j, 1]
        along = min(max(rx * unit[j, 0] + ry * unit[j, 1], first), last)
        dx, dy = rx - along * unit[j, 0], ry - along * unit[j, 1]
        square = dx * dx + dy * dy
        if square < best:
            best, at = square, s[j] + along
    return at


def interpolated(knots: Array, values: Array, x: float) -> float:
    """``np.interp(x, knots, values)`` as numpy computes it, the ends held.

    Parameters
    ----------
    knots : array (n,)
        Increasing.
    values : array (n,)
        The values at the knots.
    x : float
        Where to read.
    """
    n = knots.shape[0]
    j = int(np.searchsorted(knots, x, side="right")) - 1
    if j < 0:
        return float(values[0])
    if j >= n - 1:
        return float(values[n - 1])
    if knots[j] == x:
        return float(values[j])
    slope = (values[j + 1] - values[j]) / (knots[j + 1] - knots[j])
    h = slope * (x - knots[j]) + values[j]
    if math.isnan(h):
        h = slope * (x - knots[j + 1]) + values[j + 1]
        if math.isnan(h) and values[j] == values[j + 1]:
            h = values[j]
    return float(h)


PROGRESS_WINDOW = Twin(
    "progress_window",
    progress_window_loop,
    signature=(
        "f8(f8[:, ::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], f8, f8, f8, f8, f8, "
        "f8, f8, f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1])"
    ),
    numpy="linmpc.reference.progress:Progress.window",
    helpers=(project, interpolated),
)
"""The ``progress_window`` kernel."""
