"""The loops of the static obstacles' regions, in numba's subset of Python: each stage's piece of
the path (:meth:`linmpc.constraints.regions.Corridor.stages`) and the lines of its region in the cut
slots (:func:`linmpc.constraints.rows.region_rows`, :func:`~linmpc.constraints.rows.region_boxes`).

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
    """:meth:`~linmpc.constraints.regions.Corridor.locate` for the robot at ``(x, y)``, then
    :meth:`~linmpc.constraints.regions.Corridor.assign` for ``states[1:, :2]`` into ``out``, with
    :func:`~linmpc.constraints.regions.segment_distance`'s operations in its order. Returns the
    robot's piece, or ``-1 - piece`` when a stage's piece is not ``built`` yet (the caller
    builds them).

    Parameters
    ----------
    starts, ends : arrays (S, 2)
        The pieces' ends, metres (:class:`~linmpc.constraints.regions.Corridor`).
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


STAGES = Twin(
    "stages",
    stages_loop,
    signature=(
        "intp(f8[:, ::1], f8[:, ::1], intp, intp, f8, f8, f8[:, ::1], b1[::1], intp[::1], f8, f8)"
    ),
    numpy="linmpc.constraints.regions:Corridor.stages",
)
"""The ``stages`` kernel."""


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
    """:func:`~linmpc.constraints.rows.region_rows` as one loop, with the points
    ``states[1:, :2]``; the same operations in the same order, ties in the margin to the lower
    line as numpy's stable sort; then :func:`~linmpc.constraints.rows.region_boxes`.

    Parameters
    ----------
    normals, offsets : arrays (S, K, 2), (S, K)
        The corridor's lines (:class:`~linmpc.constraints.regions.Corridor`).
    first_line : int
        The number of the first line (:data:`~linmpc.constraints.rows.LINE_IDS`).
    stages, states, free, normal, offset, ids : arrays
        As for :func:`~linmpc.constraints.rows.region_rows` (``states`` (N + 1, nx), C-ordered).
    boxes, arena_lo, arena_hi, lo, hi : arrays
        As for :func:`~linmpc.constraints.rows.region_boxes`.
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


REGION_ROWS = Twin(
    "region_rows",
    region_rows_loop,
    signature=(
        "void(f8[:, :, ::1], f8[:, ::1], intp, intp[::1], f8[:, ::1], intp[::1], "
        "f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], "
        "f8[:, ::1], f8[:, ::1])"
    ),
    numpy="linmpc.constraints.rows:region_rows",
)
"""The ``region_rows`` kernel."""
