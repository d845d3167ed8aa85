"""The passing side of an obstacle that the path in use runs into, as a detour of that path
(see :doc:`/concepts/regions`).

A surprise on the path, with no replanning, leaves the path through an obstacle. Each stretch of
path that runs into one is moved aside, sample by sample, as little as clears every static
obstacle by the robot's radius, its margin and :data:`ROOM`; on the side away from the centre of
the obstacle first, else the other. The offsets are smoothed (a running maximum) and ramped in
and out, a lane change rather than a kink. Where neither side has room, the stretch is left as
it is: the way is sealed, and the region of that piece becomes a wall in front of the obstacle.

The detour decides the passing side once, from the path, and both controllers use it: the
tracker's regions are built along the detour, and the NMPC starts from it.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d

from linmpc.obstacles.base import Array

SPACING = 0.1
"""Metres between the samples of the path the detour is worked out on."""
ROOM = 0.1
"""Metres the detour clears the grown obstacles by."""
REACH = 4.0
"""Metres: the farthest a detour moves the path aside."""
STEP = 0.05
"""Metres between the offsets tried."""
RAMP = 1.5
"""Metres over which a detour leaves the path and rejoins it."""
SMOOTH = 1.0
"""Metres: the window of the running maximum that smooths the offsets."""


def resample(points: Array, spacing: float = SPACING) -> Array:
    """The polyline ``points`` (n, 2) with samples at most ``spacing`` metres apart, its
    vertices kept."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(float(np.hypot(*(b - a))) / spacing)))
        f = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + f * (b - a))
    return np.vstack(out)


def detour(
    path: Array,
    static: Any,
    inflation: float,
    arena: tuple[float, float, float, float] | None = None,
) -> tuple[Array, dict[int, float]]:
    """The path moved aside of every static obstacle it runs into, and the side each such
    obstacle is passed on (+1: the obstacle on the robot's right).

    Parameters
    ----------
    path : array (n, 2)
        The path in use, metres.
    static : ObstacleSet
        The static obstacles.
    inflation : float
        The robot's radius plus its margin, metres.
    arena : (xmin, ymin, xmax, ymax), optional
        The arena; a detour keeps ``inflation`` inside it.

    Returns
    -------
    path : ndarray (m, 2)
        The detoured path, sampled every :data:`SPACING` metres (the input where it runs into
        nothing).
    sides : dict
        Column of each obstacle run into (in ``static``) -> its passing side; an obstacle with
        no room on either side is left out.
    """
    pts = resample(path)
    sides: dict[int, float] = {}
    if not len(static) or len(pts) < 2:
        return pts, sides
    zero = np.zeros(len(pts))
    clear = static.least_clearance(pts, zero)
    into = clear <= 0.0
    if not into.any():
        return pts, sides
    out = pts.copy()
    free = clear >= inflation + ROOM
    for i0, i1 in _stretches(into):
        # Widen the stretch to where the path is clear again on both ends.
        lo = int(np.flatnonzero(free[: i0 + 1])[-1]) if free[: i0 + 1].any() else 0
        hi_free = np.flatnonzero(free[i1:])
        hi = i1 + int(hi_free[0]) if hi_free.size else len(pts) - 1
        moved = _aside(out, lo, hi, static, inflation, arena, sides)
        if moved is not None:
            out = moved
    return out, sides


def _stretches(mask: Array) -> list[tuple[int, int]]:
    """The (first, last) indices of each run of True in ``mask``."""
    m = np.r_[False, mask, False].astype(np.int8)
    starts = np.flatnonzero(np.diff(m) == 1)
    ends = np.flatnonzero(np.diff(m) == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _aside(
    pts: Array,
    lo: int,
    hi: int,
    static: Any,
    inflation: float,
    arena: tuple[float, float, float, float] | None,
    sides: dict[int, float],
) -> Array | None:
    """``pts`` with samples ``lo`` to ``hi`` moved aside, or None where no side has room."""
    u = pts[hi] - pts[lo]
    u = u / max(float(np.hypot(*u)), 1e-12)
    left = np.array([-u[1], u[0]])
    stretch = pts[lo : hi + 1]
    near = static.near(stretch, np.zeros(len(stretch)), inflation)
    clear = near.clearance(stretch, np.zeros(len(stretch)))
    deepest = np.unravel_index(int(np.argmin(clear)), clear.shape)
    col = int(near.source[deepest[1]])
    centre = near.nearest(stretch[deepest[0]][None], np.zeros(1))[0][0, deepest[1]]
    # The surface point nearest the deepest sample, against that sample: the obstacle's bulk
    # lies beyond it, so pass on the other side of the sample first.
    toward = float(left @ (centre - stretch[deepest[0]]))
    order = (-1.0, 1.0) if toward > 0.0 else (1.0, -1.0)
    tries = np.arange(0.0, REACH + STEP / 2, STEP)
    for side in order:
        offset = _offsets(stretch, side * left, tries, static, inflation, arena)
        if offset is None:
            continue
        width = max(1, round(SMOOTH / SPACING))
        offset = maximum_filter1d(offset, size=2 * width + 1, mode="nearest")
        moved = pts.copy()
        moved[lo : hi + 1] = stretch + offset[:, None] * (side * left)
        moved = _ramp(moved, lo, hi, side * left, offset[0], offset[-1], static, inflation)
        span = moved[max(0, lo - 1) : hi + 2]
        if static.least_clearance(span, np.zeros(len(span))).min() > 0.0:
            sides[col] = side
            return moved
    return None


def _offsets(
    stretch: Array,
    normal: Array,
    tries: Array,
    static: Any,
    inflation: float,
    arena: tuple[float, float, float, float] | None,
) -> Array | None:
    """The least offset along ``normal`` (one of ``tries``) that clears every static obstacle
    for each sample of ``stretch``, or None where some sample has none."""
    cand = stretch[:, None, :] + tries[None, :, None] * normal  # (P, T, 2)
    flat = cand.reshape(-1, 2)
    ok = static.least_clearance(flat, np.zeros(len(flat))) >= inflation + ROOM
    if arena is not None:
        x0, y0, x1, y1 = arena
        ok &= (flat[:, 0] >= x0 + inflation) & (flat[:, 0] <= x1 - inflation)
        ok &= (flat[:, 1] >= y0 + inflation) & (flat[:, 1] <= y1 - inflation)
    ok = ok.reshape(cand.shape[:2])
    # The first offset from which the way out stays open: a sample must not jump over an
    # obstacle, so every offset up to the chosen one but the blocked core must be reachable.
    found = ok.any(axis=1)
    if not found.all():
        return None
    return np.asarray(tries[np.argmax(ok, axis=1)])


def _ramp(
    pts: Array,
    lo: int,
    hi: int,
    normal: Array,
    first: float,
    last: float,
    static: Any,
    inflation: float,
) -> Array:
    """Blend the detour's ends into the path over :data:`RAMP` metres, where that stays clear."""
    n = max(1, round(RAMP / SPACING))
    out = pts.copy()
    fade = 1.0 - np.arange(1, n + 1) / (n + 1)
    before = np.arange(lo - 1, lo - 1 - n, -1)
    after = np.arange(hi + 1, hi + 1 + n)
    for idx, start in ((before, first), (after, last)):
        keep = (idx >= 0) & (idx < len(pts))
        idx, shift = idx[keep], start * fade[keep]
        q = pts[idx] + shift[:, None] * normal
        clear = static.least_clearance(q, np.zeros(len(q))) > 0.0
        out[idx[clear]] = q[clear]
    return out
