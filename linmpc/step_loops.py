"""The QP's and the reference's loops :mod:`linmpc.kernels` compiles for a tracker step, in
numba's subset of Python: the cut slots, the gather into the QP's values and the deviation shift
(:func:`linmpc.qp.assemble.assemble`), and the progress reference's window and rows
(:meth:`linmpc.progress.Progress.window`, :meth:`linmpc.qp.layout.SparseLayout.fill_progress`).

Each does the numpy code's operations in the same order, so both give the same numbers to the
last bit (``tests/test_kernels.py``). The obstacles' loops are in :mod:`linmpc.loops`. This
module imports only numpy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def assemble_loop(
    jac_A: Array,
    jac_B: Array,
    dyn_values: Array,
    normal: Array,
    offset: Array,
    empty: float,
    steady: bool,
    obs_values: Array,
    lower: Array,
    ids: IntArray,
    values: Array,
    perm: IntArray,
    a_data: Array,
    p_data: Array,
    p_indices: Any,
    p_indptr: Any,
    a_indices: Any,
    a_indptr: Any,
    zbar: Array,
    q: Array,
    l: Array,
    u: Array,
    q_dev: Array,
    l_dev: Array,
    u_dev: Array,
    shift: Array,
) -> None:
    """:func:`~linmpc.qp.assemble.assemble` as one loop, on the arrays of
    :func:`~linmpc.qp.assemble.arguments`; the same
    operations in the same order (scipy's CSC product accumulates column by column).

    Parameters
    ----------
    jac_A, jac_B, dyn_values : arrays
        The Jacobians' values and the dynamics rows' (:class:`~linmpc.qp.layout.SparseLayout`).
    normal, offset, empty, steady, obs_values, lower, ids
        The cut slots (:class:`~linmpc.qp.assemble.Cuts`) and the cut rows' values.
    values, perm, a_data : arrays
        A's values in natural order, the permutation to CSC order, and A's values written.
    p_data, p_indices, p_indptr : arrays
        P in CSC form.
    a_indices, a_indptr : arrays
        A's pattern in CSC form.
    zbar, q, l, u, q_dev, l_dev, u_dev, shift : arrays
        As in :class:`~linmpc.qp.assemble.Deviations`.
    """
    n_a, nx = jac_A.shape[1], dyn_values.shape[1] - jac_A.shape[1] - jac_B.shape[1]
    for k in range(jac_A.shape[0]):
        for i in range(n_a):
            dyn_values[k, i] = -jac_A[k, i]
        for i in range(jac_B.shape[1]):
            dyn_values[k, n_a + nx + i] = -jac_B[k, i]
    for k in range(offset.shape[0]):
        for j in range(offset.shape[1]):
            bound = offset[k, j]
            used = math.isfinite(bound)
            on = 1.0 if used else 0.0
            obs_values[k, j, 0] = normal[k, j, 0] * on
            obs_values[k, j, 1] = normal[k, j, 1] * on
            lower[k, j] = bound if used else empty
            if steady:
                obs_values[k, j, 2] = on
            if not used:
                ids[k, j] = -1
    for i in range(perm.shape[0]):
        a_data[i] = values[perm[i]]
    q_dev[:] = 0.0
    shift[:] = 0.0
    for j in range(zbar.shape[0]):
        x = zbar[j]
        for i in range(p_indptr[j], p_indptr[j + 1]):
            q_dev[p_indices[i]] += p_data[i] * x
        for i in range(a_indptr[j], a_indptr[j + 1]):
            shift[a_indices[i]] += a_data[i] * x
    for i in range(q.shape[0]):
        q_dev[i] = q[i] + q_dev[i]
    for i in range(l.shape[0]):
        l_dev[i] = l[i] - shift[i]
        u_dev[i] = u[i] - shift[i]


ASSEMBLE_SIGNATURE = (
    "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8, b1, "
    "f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[::1], intp[::1], f8[::1], f8[::1], "
    "i4[::1], i4[::1], i4[::1], i4[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], "
    "f8[::1], f8[::1], f8[::1])"
)
"""The numba signature :func:`assemble_loop` is compiled for."""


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


PROGRESS_ROWS_SIGNATURE = (
    "void(f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8, f8[:, ::1], f8[:, :, ::1], "
    "f8[::1], f8[::1], f8[::1], f8[::1], intp[::1], f8, f8)"
)
"""The numba signature :func:`progress_rows_loop` is compiled for."""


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
    """:meth:`linmpc.progress.Progress.window` for a path of two points or more as one loop,
    with numpy's operations in their order (``np.interp`` as numpy computes it). Returns the
    robot's progress; writes each stage's progress, the path's points, tangents and headings
    there, and the path speed's target.

    Parameters
    ----------
    points, s, unit : arrays (n, 2), (n,), (n - 1, 2)
        The path's points, their arc lengths and the segments' unit vectors
        (:class:`~linmpc.progress.Path`).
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
    # The projection (Path.nearest): the segments that meet [lo, hi], each clipped to it.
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
    theta0 = min(max(at, lo), min(hi, length))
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
    knots = mid.shape[0]
    for k in range(N + 1):
        th = min(max(theta[k], 0.0), length)
        j = int(np.searchsorted(mid, th, side="right")) - 1
        if j < 0:
            h = heading_at[0]
        elif j >= knots - 1:
            h = heading_at[knots - 1]
        elif mid[j] == th:
            h = heading_at[j]
        else:
            slope = (heading_at[j + 1] - heading_at[j]) / (mid[j + 1] - mid[j])
            h = slope * (th - mid[j]) + heading_at[j]
            if math.isnan(h):
                h = slope * (th - mid[j + 1]) + heading_at[j + 1]
                if math.isnan(h) and heading_at[j] == heading_at[j + 1]:
                    h = heading_at[j]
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


PROGRESS_WINDOW_SIGNATURE = (
    "f8(f8[:, ::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], f8, f8, f8, f8, f8, "
    "f8, f8, f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1])"
)
"""The numba signature :func:`progress_window_loop` is compiled for."""
