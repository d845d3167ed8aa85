"""The obstacle loops :mod:`linmpc.kernels` compiles for a tracker step, in numba's subset of
Python.

Each stands in for numpy code elsewhere and does the same operations in the same order, so both
give the same numbers to the last bit (``tests/test_kernels.py``): the stages' pieces of the path
(:meth:`linmpc.obstacles.regions.Corridor.stages`), the lines of their regions
(:func:`linmpc.obstacles.rows.region_rows`), stage 1's hard cuts
(:func:`linmpc.obstacles.rows.first_stage_rows`) and each obstacle group's nearest points. The
QP's and the reference's loops are in :mod:`linmpc.step_loops`; a model's linearisation loop
lives with the model (:attr:`linmpc.models.Model.linearise_loop`). This module imports only
numpy, so that the kernels can be compiled from it without importing what calls them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def stages_loop(
    starts: Array,
    ends: Array,
    piece: int,
    window: int,
    x: float,
    y: float,
    states: Array,
    built: Any,
    out: IntArray,
    lost: float,
    tie: float,
) -> int:
    """:meth:`~linmpc.obstacles.regions.Corridor.locate` for the robot at ``(x, y)``, then
    :meth:`~linmpc.obstacles.regions.Corridor.assign` for ``states[1:, :2]`` into ``out``, with
    :func:`~linmpc.obstacles.regions.segment_distance`'s operations in its order. Returns the
    robot's piece, or ``-1 - piece`` when a stage's piece is not ``built`` yet (the caller
    builds them).

    Parameters
    ----------
    starts, ends : arrays (S, 2)
        The pieces' ends, metres (:class:`~linmpc.obstacles.regions.Corridor`).
    piece : int
        The robot's piece at the last step.
    window : int
        Pieces to search.
    x, y : float
        The robot's position, metres.
    states : array (N + 1, nx)
        The nominal states; the position leads each.
    built : array (S,) of bool
        Whether each piece's region is built.
    out : array (N,) of intp
        Written with each stage's piece.
    lost : float
        Metres from its pieces in the window beyond which the robot is searched for along the
        whole path.
    tie : float
        Metres: pieces this much farther from a stage than its nearest count as tied.
    """

    def distance(px: float, py: float, j: int) -> float:
        ax, ay = starts[j, 0], starts[j, 1]
        dx, dy = ends[j, 0] - ax, ends[j, 1] - ay
        length2 = max(dx * dx + dy * dy, 1e-18)
        rx, ry = px - ax, py - ay
        f = min(max((rx * dx + ry * dy) / length2, 0.0), 1.0)
        return math.hypot(rx - f * dx, ry - f * dy)

    count = starts.shape[0]
    best, at = math.inf, piece
    for j in range(piece, min(count, piece + window)):
        d = distance(x, y, j)
        if d < best:
            best, at = d, j
    if best > lost:  # lost: the nearest of all
        best = math.inf
        for j in range(count):
            d = distance(x, y, j)
            if d < best:
                best, at = d, j
    stop = min(count, at + window)
    complete = True
    j = 0
    for k in range(out.shape[0]):
        px, py = states[k + 1, 0], states[k + 1, 1]
        last = min(j + 3, stop - at)
        least = math.inf
        for i in range(j, last):
            least = min(least, distance(px, py, at + i))
        step = 0
        for i in range(j, last):
            if distance(px, py, at + i) <= least + tie:
                step = i - j
        j += step
        out[k] = at + j
        complete = complete and bool(built[at + j])
    return at if complete else -1 - at


STAGES_SIGNATURE = (
    "intp(f8[:, ::1], f8[:, ::1], intp, intp, f8, f8, f8[:, ::1], b1[::1], intp[::1], f8, f8)"
)
"""The numba signature :func:`stages_loop` is compiled for."""


def region_rows_loop(
    normals: Array,
    offsets: Array,
    first_line: int,
    stages: IntArray,
    states: Array,
    free: IntArray,
    normal: Array,
    offset: Array,
    ids: IntArray,
    boxes: Array,
    arena_lo: Array,
    arena_hi: Array,
    lo: Array,
    hi: Array,
) -> None:
    """:func:`~linmpc.obstacles.rows.region_rows` as one loop, with the points
    ``states[1:, :2]``; the same operations in the same order, ties in the margin to the lower
    line as numpy's stable sort; then :func:`~linmpc.obstacles.rows.region_boxes`.

    Parameters
    ----------
    normals, offsets : arrays (S, K, 2), (S, K)
        The corridor's lines (:class:`~linmpc.obstacles.regions.Corridor`).
    first_line : int
        The number of the first line (:data:`~linmpc.obstacles.rows.LINE_IDS`).
    stages, states, free, normal, offset, ids : arrays
        As for :func:`~linmpc.obstacles.rows.region_rows` (``states`` (N + 1, nx), C-ordered).
    boxes, arena_lo, arena_hi, lo, hi : arrays
        As for :func:`~linmpc.obstacles.rows.region_boxes`.
    """
    M, K = normal.shape[1], normals.shape[1]
    kept = min(M, K)
    margin = np.empty(K)
    order = np.empty(K, dtype=np.intp)
    for i in range(stages.shape[0]):
        piece = stages[i]
        px, py = states[i + 1, 0], states[i + 1, 1]
        for k in range(K):
            margin[k] = normals[piece, k, 0] * px + normals[piece, k, 1] * py - offsets[piece, k]
            at = k
            while at > 0 and margin[order[at - 1]] > margin[k]:  # insertion: stable
                order[at] = order[at - 1]
                at -= 1
            order[at] = k
        used = M - free[i]
        for slot in range(max(used, 0), min(M, used + kept)):
            line = order[slot - used]
            bound = offsets[piece, line]
            if math.isfinite(bound):
                normal[i, slot, 0] = normals[piece, line, 0]
                normal[i, slot, 1] = normals[piece, line, 1]
                offset[i, slot] = bound
                ids[i, slot] = first_line + piece * K + line
        box = stages[i]
        lo[i, 0] = max(arena_lo[i, 0], boxes[box, 0])
        hi[i, 1] = min(arena_hi[i, 1], boxes[box, 2])
        lo[i, 2] = max(arena_lo[i, 2], boxes[box, 1])
        hi[i, 3] = min(arena_hi[i, 3], boxes[box, 3])


REGION_ROWS_SIGNATURE = (
    "void(f8[:, :, ::1], f8[:, ::1], intp, intp[::1], f8[:, ::1], intp[::1], "
    "f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], "
    "f8[:, ::1], f8[:, ::1])"
)
"""The numba signature :func:`region_rows_loop` is compiled for."""


def disc_nearest_loop(
    points: Array,
    times: Array,
    fallback: Array,
    c: Array,
    r: Array,
    surface: Array,
    normal: Array,
    clearance: Array,
) -> None:
    """:meth:`linmpc.obstacles.circle.Discs.nearest` as one loop: each point's nearest point
    on each disc (placed at the point's time), the outward normal, and the clearance.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    times : array (P,)
        Seconds.
    fallback : array (P, 2)
        The normal where a point is at a disc's centre.
    c, r : arrays (k, 5), (k,)
        The discs' rows (x, y, vx, vy, t0) and radii.
    surface, normal : arrays (P, k, 2)
        Written.
    clearance : array (P, k)
        Written, metres.
    """
    for i in range(points.shape[0]):
        px, py, t = points[i, 0], points[i, 1], times[i]
        for j in range(c.shape[0]):
            cx = c[j, 0] + c[j, 2] * (t - c[j, 4])
            cy = c[j, 1] + c[j, 3] * (t - c[j, 4])
            dx, dy = px - cx, py - cy
            dist = math.hypot(dx, dy)
            if dist < 1e-9:
                nx, ny = fallback[i, 0], fallback[i, 1]
            else:
                nx, ny = dx / dist, dy / dist
            normal[i, j, 0], normal[i, j, 1] = nx, ny
            surface[i, j, 0] = cx + nx * r[j]
            surface[i, j, 1] = cy + ny * r[j]
            clearance[i, j] = dist - r[j]


def box_nearest_loop(
    points: Array, boxes: Array, surface: Array, normal: Array, clearance: Array
) -> None:
    """:meth:`linmpc.obstacles.box.Boxes.nearest` as one loop: outside a box, its nearest
    point; inside, the way out through its nearest face.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    boxes : array (k, 4)
        Rows (x0, y0, x1, y1), metres.
    surface, normal : arrays (P, k, 2)
        Written.
    clearance : array (P, k)
        Written, metres (minus the depth inside).
    """
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        for j in range(boxes.shape[0]):
            x0, y0, x1, y1 = boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3]
            qx, qy = min(max(px, x0), x1), min(max(py, y0), y1)
            dx, dy = px - qx, py - qy
            dist = math.hypot(dx, dy)
            if dist < 1e-12:  # inside: leave through the nearest face (the first of ties)
                depth, fx, fy = px - x0, -1.0, 0.0
                if x1 - px < depth:
                    depth, fx, fy = x1 - px, 1.0, 0.0
                if py - y0 < depth:
                    depth, fx, fy = py - y0, 0.0, -1.0
                if y1 - py < depth:
                    depth, fx, fy = y1 - py, 0.0, 1.0
                normal[i, j, 0], normal[i, j, 1] = fx, fy
                surface[i, j, 0] = px + fx * depth
                surface[i, j, 1] = py + fy * depth
                clearance[i, j] = -depth
            else:
                normal[i, j, 0], normal[i, j, 1] = dx / dist, dy / dist
                surface[i, j, 0], surface[i, j, 1] = qx, qy
                clearance[i, j] = dist


def polygon_nearest_loop(
    points: Array,
    vertices: Array,
    planes: Array,
    surface: Array,
    normal: Array,
    clearance: Array,
) -> None:
    """:meth:`linmpc.obstacles.polygon.Polygons.nearest` as one loop: outside, the nearest
    point of the nearest edge; inside, the way out through the edge of least depth.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    vertices, planes : arrays (G, K, 2), (G, K, 3)
        The polygons' padded vertices and half-planes ``n' p <= b`` as rows (nx, ny, b).
    surface, normal : arrays (P, G, 2)
        Written.
    clearance : array (P, G)
        Written, metres (minus the depth inside).
    """
    K = vertices.shape[1]
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        for g in range(vertices.shape[0]):
            best, qx, qy = math.inf, 0.0, 0.0
            for k in range(K):
                vx, vy = vertices[g, k, 0], vertices[g, k, 1]
                nxt = k + 1 if k + 1 < K else 0
                ex, ey = vertices[g, nxt, 0] - vx, vertices[g, nxt, 1] - vy
                length2 = max(ex * ex + ey * ey, 1e-300)  # padded edges are points
                f = min(max(((px - vx) * ex + (py - vy) * ey) / length2, 0.0), 1.0)
                cx, cy = vx + f * ex, vy + f * ey
                dx, dy = px - cx, py - cy
                dist2 = dx * dx + dy * dy
                if dist2 < best:
                    best, qx, qy = dist2, cx, cy
            dist = math.sqrt(best)
            depth, fx, fy = -math.inf, 0.0, 0.0
            for k in range(K):
                signed = px * planes[g, k, 0] + py * planes[g, k, 1] - planes[g, k, 2]
                if signed > depth:
                    depth, fx, fy = signed, planes[g, k, 0], planes[g, k, 1]
            if depth < 0:  # inside
                normal[i, g, 0], normal[i, g, 1] = fx, fy
                surface[i, g, 0] = px - depth * fx
                surface[i, g, 1] = py - depth * fy
                clearance[i, g] = depth
            else:
                if dist < 1e-12:
                    normal[i, g, 0], normal[i, g, 1] = fx, fy
                else:
                    safe = dist
                    normal[i, g, 0] = (px - qx) / safe
                    normal[i, g, 1] = (py - qy) / safe
                surface[i, g, 0], surface[i, g, 1] = qx, qy
                clearance[i, g] = dist


NEAREST_SIGNATURES = {
    "disc_nearest": (
        "void(f8[:, ::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[:, :, ::1], "
        "f8[:, :, ::1], f8[:, ::1])"
    ),
    "box_nearest": ("void(f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1])"),
    "polygon_nearest": (
        "void(f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1])"
    ),
}
"""The numba signatures of the three nearest-point loops, by kernel name."""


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
    """:func:`~linmpc.obstacles.rows.first_stage_rows` from the obstacles' nearest points on:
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
        As in :func:`~linmpc.obstacles.rows.first_stage_rows` (``aim``: its
        :data:`~linmpc.obstacles.rows.STAGE1_AIM`).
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


FIRST_STAGE_SIGNATURE = (
    "intp(f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1], intp[::1], f8[::1], f8[::1], f8, f8, "
    "f8, f8, f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[:, ::1], f8[::1])"
)
"""The numba signature :func:`first_stage_loop` is compiled for."""


def disc_cuts_loop(
    p: Array,
    h: Array,
    t: Array,
    position: Array,
    inflation: float,
    turn: bool,
    head_on: float,
    c: Array,
    r: Array,
    moves: Any,
    side: Array,
    known: bool,
    normal: Array,
    offset: Array,
    clearance: Array,
) -> bool:
    """:meth:`linmpc.obstacles.circle.Discs.cuts` as loops, with
    :func:`~linmpc.obstacles.cuts.disc_normals`' operations in its order: each disc placed at
    each stage's time, the passing sides, the groups of discs that share one, and the radial or
    tangent cut. Returns False, with the outputs part-filled, where the nominal runs through a
    disc's centre and its side is not ``known``: the room beside it decides
    (:func:`~linmpc.obstacles.cuts.room_side`), and the caller calls again with it.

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
    head_on : float
        :data:`~linmpc.obstacles.cuts.HEAD_ON`.
    c, r : arrays (k, 5), (k,)
        The discs' rows (x, y, vx, vy, t0) and radii.
    moves : array (k,) of bool
        Which discs move.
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

    def share_sides(
        cx: Array, cy: Array, near: IntArray, r: Array, inflation: float, clear: Array, side: Array
    ) -> None:
        """:func:`~linmpc.obstacles.cuts.clusters` and the side each group takes: the discs
        whose grown radii overlap (at the stages ``near``), in chains, take the side of the one
        the nominal comes closest to (the first of ties)."""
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
            for i in range(1, P):
                if clearance[i, j] < clearance[at, j]:
                    at = i
            near[j] = at
            rx, ry = p[at, 0] - cx[at, j], p[at, 1] - cy[at, j]
            cross = math.cos(h[at]) * ry - math.sin(h[at]) * rx
            if abs(cross) >= 1e-3 * max(math.hypot(rx, ry), 1e-9):
                side[j] = -1.0 if cross > 0.0 else 1.0
            elif not known:  # through the centre: the room beside it decides, the caller's
                side[j] = 0.0
                tied = True
        if tied:
            return False
        if k > 1:
            share_sides(cx, cy, near, r, inflation, clearance, side)
        ax, ay = math.cos(h[0]), math.sin(h[0])
        for j in range(k):
            grown = r[j] + inflation
            oncoming = False
            if moves[j]:
                vx, vy = c[j, 2], c[j, 3]
                least = math.inf
                for i in range(P):
                    least = min(least, math.hypot(position[0] - cx[i, j], position[1] - cy[i, j]))
                oncoming = least < grown and vx * ax + vy * ay < -head_on * math.hypot(vx, vy)
            for i in range(P):
                ex, ey = position[0] - cx[i, j], position[1] - cy[i, j]
                e = math.hypot(ex, ey)
                wx, wy = (ex / e, ey / e) if e > 0.0 else (1.0, 0.0)
                cos_reach = min(grown / max(e, 1e-12), 1.0)
                sin_reach = math.sqrt((1.0 - cos_reach) * (1.0 + cos_reach))
                ux, uy = normal[i, j, 0], normal[i, j, 1]
                cross = wx * uy - wy * ux
                dot = wx * ux + wy * uy
                turned = side[j] * cross < 0.0 or dot > cos_reach or clearance[i, j] < inflation
                if moves[j]:
                    turned = clearance[i, j] < 0.0 or (turned and oncoming)
                if turned:
                    normal[i, j, 0] = wx * cos_reach - side[j] * (wy * sin_reach)
                    normal[i, j, 1] = wy * cos_reach + side[j] * (wx * sin_reach)
    for i in range(P):
        for j in range(k):
            nx, ny = normal[i, j, 0], normal[i, j, 1]
            offset[i, j] = nx * cx[i, j] + ny * cy[i, j] + r[j] + inflation
    return True


DISC_CUTS_SIGNATURE = (
    "b1(f8[:, ::1], f8[::1], f8[::1], f8[::1], f8, b1, f8, f8[:, ::1], f8[::1], b1[::1], "
    "f8[::1], b1, f8[:, :, ::1], f8[:, ::1], f8[:, ::1])"
)
"""The numba signature :func:`disc_cuts_loop` is compiled for."""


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


SWEPT_WINDOW_SIGNATURE = (
    "intp(f8[:, ::1], f8[:, ::1], f8[::1], intp[::1], f8, f8, f8, f8, f8, f8, intp[::1])"
)
"""The numba signature :func:`swept_window_loop` is compiled for."""
