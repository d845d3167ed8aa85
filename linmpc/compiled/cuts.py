"""The cut loops, in numba's subset of Python: the nearest boxes' tangents
(:meth:`linmpc.obstacles.box.Boxes.nearest_tangents`), stage 1's hard cuts
(:func:`linmpc.constraints.rows.first_stage_rows`) and the discs' cuts turned to their passing
side (:func:`linmpc.constraints.cuts.disc_cuts`).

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


def first_stage_loop(
    n: Array,
    surface: Array,
    clear: Array,
    source: IntArray,
    s: Array,
    x1: Array,
    radius: float,
    overlap: float,
    stop_factor: float,
    aim: float,
    normal: Array,
    offset: Array,
    ids: IntArray,
    n0: Array,
    hard: Array,
) -> int:
    """:func:`~linmpc.constraints.rows.first_stage_rows` from the obstacles' nearest points on:
    the ``M`` of least clearance (ties to the lower column, as numpy's stable sort), their hard
    cuts into stage 1's slots and into ``n0``, ``hard``. Returns how many, or -1 when the robot
    overlaps one of them (the caller's numpy code takes that case).

    Parameters
    ----------
    n, surface : arrays (1, c, 2)
        The near obstacles' normals and nearest points from the robot.
    clear : array (1, c)
        Their clearances, metres.
    source : array (c,) of intp
        Their columns in the step's set.
    s : array (nx,)
        The measured state.
    x1 : array (2,)
        Where braking takes the robot in a step, metres.
    radius, overlap, stop_factor, aim : float
        As in :func:`~linmpc.constraints.rows.first_stage_rows` (``aim``: its
        :data:`~linmpc.constraints.rows.STAGE1_AIM`).
    normal, offset, ids : arrays (N, M, 2), (N, M), (N, M)
        The slots; stage 1's row written.
    n0 : array (M, 2)
        Written with the cuts' normals.
    hard : array (M,)
        Written with their offsets.
    """
    c, M = clear.shape[1], normal.shape[1]
    k = min(M, c)
    pick = np.empty(max(k, 1), dtype=np.intp)
    for j in range(c):  # the k least, in order; an equal one after those already kept
        if j < k or clear[0, j] < clear[0, pick[k - 1]]:
            at = min(j, k - 1)
            while at > 0 and clear[0, pick[at - 1]] > clear[0, j]:
                pick[at] = pick[at - 1]
                at -= 1
            pick[at] = j
    for i in range(k):
        j = pick[i]
        nx, ny = n[0, j, 0], n[0, j, 1]
        here = nx * s[0] + ny * s[1]
        gap = (nx * surface[0, j, 0] + ny * surface[0, j, 1]) + radius - here
        if gap > radius - overlap:
            return -1
        target = here + gap / stop_factor
        step = nx * x1[0] + ny * x1[1]
        bound = min(target, step)
        n0[i, 0], n0[i, 1] = nx, ny
        hard[i] = bound
        normal[0, i, 0], normal[0, i, 1] = nx, ny
        offset[0, i] = bound + aim
        ids[0, i] = source[j]
    return int(k)


FIRST_STAGE = Twin(
    "first_stage",
    first_stage_loop,
    signature=(
        "intp(f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1], intp[::1], f8[::1], f8[::1], f8, f8, "
        "f8, f8, f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[:, ::1], f8[::1])"
    ),
    numpy="linmpc.constraints.rows:first_stage_rows",
)
"""The ``first_stage`` kernel."""


def disc_cuts_loop(
    p: Array,
    h: Array,
    t: Array,
    position: Array,
    inflation: float,
    turn: bool,
    c: Array,
    r: Array,
    moves: Any,
    now: float,
    grow: Array,
    side: Array,
    known: bool,
    normal: Array,
    offset: Array,
    clearance: Array,
) -> bool:
    """:func:`linmpc.constraints.cuts.disc_cuts` as loops, with
    :func:`~linmpc.constraints.cuts.disc_normals`' operations in its order: each disc placed at
    each stage's time, the passing sides, the groups of discs that share one, and the radial or
    tangent cut (a moving disc's in its own frame). Returns False, with the outputs part-filled,
    where the nominal runs through a disc's centre and its side is not ``known``: the room
    beside it decides (:func:`~linmpc.constraints.cuts.room_side`), and the caller calls again
    with it.

    Parameters
    ----------
    p : array (P, 2)
        Nominal positions of the stages, metres.
    h, t : arrays (P,)
        Their headings, rad, and times, seconds.
    position : array (2,)
        The robot's position, metres.
    inflation : float
        Robot radius plus margin, metres.
    turn : bool
        Turn the cuts towards the passing side (else radial).
    c, r : arrays (k, 5), (k,)
        The discs' rows (x, y, vx, vy, t0) and radii.
    moves : array (k,) of bool
        Which discs move.
    now : float
        The time of ``position``, seconds.
    grow : array (P,)
        Metres a moving disc's radius grows by at each stage.
    side : array (k,)
        Written with the passing sides: 0 where the nominal runs through the centre and the
        side is not ``known``; read there when it is.
    known : bool
        Whether ``side`` holds the sides of the discs the nominal runs through.
    normal : array (P, k, 2)
        Written with the unit normals.
    offset, clearance : arrays (P, k)
        Written, metres.
    """
    P, k = p.shape[0], c.shape[0]
    still = not moves.any()  # then the centres are the rows' own, at every stage
    cx, cy = np.empty((P, k)), np.empty((P, k))
    for i in range(P):
        for j in range(k):
            if still:
                cx[i, j], cy[i, j] = c[j, 0], c[j, 1]
            else:
                cx[i, j] = c[j, 0] + c[j, 2] * (t[i] - c[j, 4])
                cy[i, j] = c[j, 1] + c[j, 3] * (t[i] - c[j, 4])
            rx, ry = p[i, 0] - cx[i, j], p[i, 1] - cy[i, j]
            dist = math.hypot(rx, ry)
            clearance[i, j] = dist - r[j]
            if dist < 1e-9:
                normal[i, j, 0], normal[i, j, 1] = -math.sin(h[i]), math.cos(h[i])
            else:
                normal[i, j, 0], normal[i, j, 1] = rx / dist, ry / dist
    if turn:
        near = np.empty(k, dtype=np.intp)
        tied = False
        for j in range(k):  # the passing side, where the nominal comes closest
            at = 0
            last = P - 1 if moves[j] and P > 1 else P  # (a moving disc's: not the last stage)
            for i in range(1, last):
                if clearance[i, j] < clearance[at, j]:
                    at = i
            near[j] = at
            rx, ry = p[at, 0] - cx[at, j], p[at, 1] - cy[at, j]
            dx, dy = math.cos(h[at]), math.sin(h[at])
            if moves[j]:
                dx, dy = relative_direction(p, h, t, position, now, c, j, at)
            cross = dx * ry - dy * rx
            if abs(cross) >= 1e-3 * max(math.hypot(rx, ry), 1e-9):
                side[j] = -1.0 if cross > 0.0 else 1.0
            elif not known:  # through the centre: the room beside it decides, the caller's
                side[j] = 0.0
                tied = True
        if tied:
            return False
        if k > 1:
            share_sides(cx, cy, near, r, inflation, clearance, side)
        turn_cuts(p, position, inflation, c, r, moves, still, now, grow, side, normal, clearance)
    for i in range(P):
        for j in range(k):
            nx, ny = normal[i, j, 0], normal[i, j, 1]
            offset[i, j] = nx * cx[i, j] + ny * cy[i, j] + r[j] + inflation
            offset[i, j] += grow[i] if moves[j] else 0.0
    return True


def relative_direction(
    p: Array, h: Array, t: Array, position: Array, now: float, c: Array, j: int, at: int
) -> tuple[float, float]:
    """:func:`~linmpc.constraints.cuts.relative_direction`: the unit direction of the nominal's
    motion relative to disc ``j`` from the robot at ``now`` to stage ``at``, or the stage's
    heading where both move alike.

    Parameters
    ----------
    p, h, t : arrays (P, 2), (P,), (P,)
        The stages' nominal positions, headings and times.
    position : array (2,)
        The robot's position at ``now``, metres.
    now : float
        Seconds.
    c : array (k, 5)
        The discs' rows.
    j, at : int
        The disc and the stage.
    """
    span = t[at] - now
    mx = (p[at, 0] - position[0]) - c[j, 2] * span
    my = (p[at, 1] - position[1]) - c[j, 3] * span
    m = math.hypot(mx, my)
    if m < 1e-9:
        return math.cos(h[at]), math.sin(h[at])
    return mx / m, my / m


def share_sides(
    cx: Array, cy: Array, near: IntArray, r: Array, inflation: float, clear: Array, side: Array
) -> None:
    """:func:`~linmpc.constraints.cuts.clusters` and the side each group takes: the discs
    whose grown radii overlap (at the stages ``near``), in chains, take the side of the one
    the nominal comes closest to (the first of ties).

    Parameters
    ----------
    cx, cy : arrays (P, k)
        The discs' centres at the stages, metres.
    near : array (k,) of intp
        The stage at which the nominal comes closest to each disc.
    r : array (k,)
        The discs' radii, metres.
    inflation : float
        The robot's radius plus margin, metres.
    clear : array (P, k)
        The nominal points' clearances, metres.
    side : array (k,)
        The passing sides, shared in place.
    """
    k = side.shape[0]
    root = np.arange(k)
    for a in range(k):
        for b in range(a + 1, k):
            gap = math.hypot(cx[near[a], a] - cx[near[b], b], cy[near[a], a] - cy[near[b], b])
            if gap < (r[a] + inflation) + (r[b] + inflation):
                ra, rb = a, b
                while root[ra] != ra:
                    ra = root[ra]
                while root[rb] != rb:
                    rb = root[rb]
                root[max(ra, rb)] = min(ra, rb)
    for a in range(k):  # each member's root, which is its group's lowest member
        while root[root[a]] != root[a]:
            root[a] = root[root[a]]
    best = np.arange(k)  # per root, the member the nominal comes closest to
    size = np.zeros(k, dtype=np.intp)
    for a in range(k):
        g = root[a]
        size[g] += 1
        if clear[near[a], a] < clear[near[best[g]], best[g]]:
            best[g] = a
    taken = side.copy()
    for a in range(k):
        if size[root[a]] > 1:
            side[a] = taken[best[root[a]]]


def turn_cuts(
    p: Array,
    position: Array,
    inflation: float,
    c: Array,
    r: Array,
    moves: Any,
    still: bool,
    now: float,
    grow: Array,
    side: Array,
    normal: Array,
    clearance: Array,
) -> None:
    """The radial normals of :func:`disc_cuts_loop` turned to the tangent through the robot on
    the passing side, where :func:`~linmpc.constraints.cuts.disc_normals` turns them: where the
    nominal has not yet turned round the disc (a moving disc's in its own frame, from where it
    is ``now``, grown by ``grow``).

    Parameters
    ----------
    p : array (P, 2)
        The stages' nominal positions, metres.
    position : array (2,)
        The robot's position, metres.
    inflation : float
        The robot's radius plus margin, metres.
    c, r, moves : arrays (k, 5), (k,), (k,)
        The discs' rows, radii and whether each moves.
    still : bool
        No disc moves.
    now : float
        The time of ``position``, seconds.
    grow : array (P,)
        Metres a moving disc grows by at each stage.
    side : array (k,)
        The passing sides.
    normal : array (P, k, 2)
        The radial normals, turned in place.
    clearance : array (P, k)
        The nominal points' clearances, metres.
    """
    P, k = p.shape[0], c.shape[0]
    for j in range(k):
        grown = r[j] + inflation
        ox, oy = c[j, 0], c[j, 1]
        if not still:
            ox = c[j, 0] + c[j, 2] * (now - c[j, 4])
            oy = c[j, 1] + c[j, 3] * (now - c[j, 4])
        ex, ey = position[0] - ox, position[1] - oy
        e = math.hypot(ex, ey)
        wx, wy = (ex / e, ey / e) if e > 0.0 else (1.0, 0.0)
        for i in range(P):
            g = grow[i] if moves[j] else 0.0
            cos_reach = min((grown + g) / max(e, 1e-12), 1.0)
            sin_reach = math.sqrt((1.0 - cos_reach) * (1.0 + cos_reach))
            ux, uy = normal[i, j, 0], normal[i, j, 1]
            cross = wx * uy - wy * ux
            dot = wx * ux + wy * uy
            turned = side[j] * cross < 0.0 or dot > cos_reach or clearance[i, j] - g < inflation
            if turned:
                normal[i, j, 0] = wx * cos_reach - side[j] * (wy * sin_reach)
                normal[i, j, 1] = wy * cos_reach + side[j] * (wx * sin_reach)


DISC_CUTS = Twin(
    "disc_cuts",
    disc_cuts_loop,
    signature=(
        "b1(f8[:, ::1], f8[::1], f8[::1], f8[::1], f8, b1, f8[:, ::1], f8[::1], b1[::1], f8, "
        "f8[::1], f8[::1], b1, f8[:, :, ::1], f8[:, ::1], f8[:, ::1])"
    ),
    numpy="linmpc.constraints.cuts:disc_cuts",
    helpers=(relative_direction, share_sides, turn_cuts),
)
"""The ``disc_cuts`` kernel."""


def box_cuts_loop(
    points: Array,
    boxes: Array,
    inflation: float,
    normal: Array,
    offset: Array,
    clearance: Array,
    pick: IntArray,
) -> bool:
    """:meth:`~linmpc.obstacles.box.Boxes.nearest_tangents`: per point the ``k`` boxes of least
    clearance, nearest first (ties to the lower row), each cut by its tangent at its point
    nearest to the point, ``normal' p >= offset``. Returns False, with the outputs part-filled,
    when a point lies inside a chosen box (its nearest point gives no normal).

    Parameters
    ----------
    points : array (P, 2)
        Points, metres (C-ordered float64).
    boxes : array (n, 4)
        Rows (x0, y0, x1, y1), metres; ``n`` greater than ``k``.
    inflation : float
        Robot radius plus margin, metres, added to each offset.
    normal : array (P, k, 2)
        Written with the cuts' unit normals.
    offset, clearance : arrays (P, k)
        Written with the cuts' offsets and the points' clearances, metres.
    pick : array (P, k) of intp
        Written with the chosen boxes' rows.
    """
    k = pick.shape[1]
    best = np.empty(k)
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        best[:] = np.inf
        for j in range(boxes.shape[0]):
            dx = max(boxes[j, 0] - x, x - boxes[j, 2], 0.0)
            dy = max(boxes[j, 1] - y, y - boxes[j, 3], 0.0)
            d2 = dx * dx + dy * dy
            if d2 < best[k - 1]:  # insert it, keeping the k least in order
                s = k - 1
                while s > 0 and best[s - 1] > d2:
                    best[s] = best[s - 1]
                    pick[i, s] = pick[i, s - 1]
                    s -= 1
                best[s] = d2
                pick[i, s] = j
        for s in range(k):
            j = pick[i, s]
            qx = min(max(x, boxes[j, 0]), boxes[j, 2])
            qy = min(max(y, boxes[j, 1]), boxes[j, 3])
            dx, dy = x - qx, y - qy
            d = np.sqrt(dx * dx + dy * dy)
            if not d >= 1e-12:
                return False
            nx, ny = dx / d, dy / d
            normal[i, s, 0] = nx
            normal[i, s, 1] = ny
            # The numpy path's order of operations, so that both give the same offsets.
            offset[i, s] = qx * nx + qy * ny + inflation
            clearance[i, s] = d
    return True


BOX_CUTS = Twin(
    "box_cuts",
    box_cuts_loop,
    signature=(
        "b1(f8[:, ::1], f8[:, ::1], f8, f8[:, :, ::1], f8[:, ::1], f8[:, ::1], intp[:, ::1])"
    ),
    numpy="linmpc.obstacles.box:Boxes.nearest_tangents",
)
"""The ``box_cuts`` kernel."""
