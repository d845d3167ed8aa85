"""The cut rules: which half-plane ``n' p >= b`` keeps the robot off each obstacle at each
stage (see :meth:`~linmpc.obstacles.ObstacleSet.cuts` and :doc:`/concepts/qp`), and which cuts
a stage keeps when it has fewer slots than obstacles in reach.

Boxes and polygons are cut at the point nearest to the stage (their groups' own
:meth:`~linmpc.obstacles.base.Group.cuts`). A disc's cut may be turned to the tangent through
the robot's position, towards the side it passes the disc on (:func:`disc_normals`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from linmpc.obstacles.base import Array, CutContext, IntArray

if TYPE_CHECKING:
    from linmpc.obstacles.circle import Discs

HEAD_ON = 0.3
"""Cosine: a moving disc drives at the robot head-on when its velocity is within about 72
degrees of the robot's heading reversed (:func:`disc_normals`); a tighter cone lost the
disc while the robot turned aside (0.7: 37 samples in contact on head_on_10 at N = 20)."""
SELECT_BY_MIN = 32
"""Columns beyond which :func:`smallest` takes k argmins rather than argpartition."""


def disc_normals(discs: Discs, p: Array, ctx: CutContext) -> tuple[Array, Array, Array, Array]:
    """The disc cuts' unit normals, as their x and y (P, k) each, the clearances (P, k) of the
    nominal points, and the centres (P or 1, k, 2) the cuts were taken at.

    A cut is taken at the nominal point's radial direction, unless the nominal point is inside
    the grown disc or that direction has not yet turned round the disc, on the passing side
    (:func:`passing_side`), past the tangent through the robot's own position; then that
    tangent is used. So a cut never excludes both the robot (outside the grown disc) and its
    nominal point, and a robot facing a disc slides past it along the tangent instead of
    stalling in front of it. A moving disc keeps the radial cut, taken at its position at each
    stage's time (the tangent only where the nominal point is inside the disc itself).

    Directions are compared as unit vectors, not angles: products, square roots and divisions
    alone, which every platform rounds alike, so that the compiled loop of
    :func:`linmpc.loops.disc_cuts_loop` gives the same bits (numpy's ``arctan2`` and ``arccos``
    use vendor code on some CPUs).

    Parameters
    ----------
    discs : Discs
        The discs.
    p : ndarray (P, 2)
        Nominal positions of the stages, metres.
    ctx : CutContext
        Headings, times, the robot's position, the inflation and the rest.
    """
    h, t, position, inflation = ctx.headings, ctx.times, ctx.position, ctx.inflation
    centre = discs.static_centres if discs.static_centres is not None else discs.centres(t)
    rx = p[:, 0:1] - centre[..., 0]
    ry = p[:, 1:2] - centre[..., 1]
    dist = np.hypot(rx, ry)
    clear = dist - discs.r
    at_centre = dist < 1e-9
    if at_centre.any():  # no radial direction: the normal to the nominal heading, leftwards
        safe = np.where(at_centre, 1.0, dist)
        ux = np.where(at_centre, -np.sin(h)[:, None], rx / safe)
        uy = np.where(at_centre, np.cos(h)[:, None], ry / safe)
    else:
        ux, uy = rx / dist, ry / dist
    if not ctx.turn:
        return ux, uy, clear, centre
    grown = discs.r + inflation
    side, k = passing_side(discs, p, centre, clear, grown, ctx)
    if len(side) > 1:
        for members in clusters(discs, centre, k, grown):
            side[members] = side[members[np.argmin(clear[k[members], members])]]
    # The robot's direction from each centre, w, and the tangents through the robot: w turned
    # by the angle whose cosine is grown / |e| (none from inside the grown disc).
    ex = position[0] - centre[..., 0]
    ey = position[1] - centre[..., 1]
    e = np.hypot(ex, ey)
    if e.min() > 0.0:
        wx, wy = ex / e, ey / e
    else:  # the robot at a centre: any direction, +x
        away = e > 0.0
        wx = np.divide(ex, e, out=np.ones_like(e), where=away)
        wy = np.divide(ey, e, out=np.zeros_like(e), where=away)
    cos_reach = np.minimum(grown / np.maximum(e, 1e-12), 1.0)
    sin_reach = np.sqrt((1.0 - cos_reach) * (1.0 + cos_reach))
    # The nominal point's direction has not turned past the tangent on the passing side: it
    # lies behind w on that side, or ahead of it by less than the tangent's angle.
    cross = wx * uy - wy * ux
    dot = wx * ux + wy * uy
    # A nominal point inside the grown disc says little about where to pass: use the tangent.
    turned = (side * cross < 0.0) | (dot > cos_reach) | (clear < inflation)
    # A moving disc keeps the radial cut at its position at each stage's time: the robot may
    # then let it go by (slow down, pass behind it) as well as go round it, whichever the
    # cost prefers, and the nominal (the last plan) carries the choice from step to step.
    # Only a nominal point inside the disc itself, whose radial direction is arbitrary, gets
    # the tangent. (Turned as a static disc's are, the cuts made the robot swerve round a
    # crossing disc: RMSE 0.79 m against the NMPC's 0.15 on crossing, reversing on
    # crossing_pair and along_path.)
    # Unless the disc comes at the robot head-on: where it would hit the robot standing where
    # it is now, driving against the robot's heading, letting it go by is no way out, and a
    # plan that waits in front of it (a reference that waits for the robot costs nothing to
    # wait) is pushed back until it is hit (head-on discs with reference = "progress": 133
    # samples in contact on head_on_10). Such a disc's cuts are turned as a static disc's are,
    # to the tangent on the passing side. (A disc crossing the robot's way also hits a
    # standing robot, but the robot gets by in front of it or behind it: turned, its cuts made
    # the robot weave, 10 sign changes of w a second on crossing.)
    moving = discs.moving()
    if moving.size:
        vx, vy = discs.c[:, 2], discs.c[:, 3]
        against = vx * float(np.cos(h[0])) + vy * float(np.sin(h[0])) < -HEAD_ON * np.hypot(vx, vy)
        oncoming = (e.min(axis=0) < grown) & against
        turned[:, moving] = (clear < 0.0)[:, moving] | (turned & oncoming[None, :])[:, moving]
    tx = wx * cos_reach - side * (wy * sin_reach)
    ty = wy * cos_reach + side * (wx * sin_reach)
    return np.where(turned, tx, ux), np.where(turned, ty, uy), clear, centre


def passing_side(
    discs: Discs, p: Array, centre: Array, clearance: Array, grown: Array, ctx: CutContext
) -> tuple[Array, IntArray]:
    """+1 to pass a disc turning counter-clockwise round it (on its right), -1 clockwise,
    and the stage at which the nominal comes closest to each disc.

    Read off the nominal trajectory where it comes closest; where it runs through the centre,
    take the side with more room from the other obstacles and the arena walls. The room is
    measured at a point beside the disc on either side, against the obstacles of the whole
    set the discs were taken from (``ctx.whole``) that come as near to it as it is to the
    disc's centre: an obstacle out of the horizon's reach may still crowd one side.

    Parameters
    ----------
    discs : Discs
        The discs.
    p : ndarray (P, 2)
        Nominal positions, metres.
    centre : ndarray (P or 1, k, 2)
        The discs' centres at the stages.
    clearance : ndarray (P, k)
        The nominal points' clearances, metres.
    grown : ndarray (k,)
        The discs' radii plus the inflation, metres.
    ctx : CutContext
        Headings, times, arena and the whole set.
    """
    h, t = ctx.headings, ctx.times
    nc = clearance.shape[1]
    k = np.argmin(clearance, axis=0)
    cols = np.arange(nc)
    c = centre[0] if centre.shape[0] == 1 else centre[k, cols]
    dx, dy = np.cos(h[k]), np.sin(h[k])
    rx, ry = p[k, 0] - c[:, 0], p[k, 1] - c[:, 1]
    cross = dx * ry - dy * rx
    side = -np.sign(cross)
    tied = np.abs(cross) < 1e-3 * np.maximum(np.hypot(rx, ry), 1e-9)
    for j in np.flatnonzero(tied):
        side[j] = room_side(c[j], float(dx[j]), float(dy[j]), float(grown[j]), t[k[j]], ctx, int(j))
    return np.asarray(side, dtype=np.float64), k


def room_side(
    centre: Array, dx: float, dy: float, grown: float, when: float, ctx: CutContext, j: int
) -> float:
    """The passing side of disc ``j`` of a group whose nominal runs through its centre: -1 when
    there is at least as much room on the left of the heading ``(dx, dy)`` as on the right,
    else +1 (see :func:`passing_side`).

    Parameters
    ----------
    centre : ndarray (2,)
        The disc's centre when the nominal comes closest, metres.
    dx, dy : float
        The nominal's heading there, a unit vector.
    grown : float
        The disc's radius plus the inflation, metres.
    when : float
        That stage's time, seconds.
    ctx : CutContext
        The arena and the whole set.
    j : int
        The disc's position in its group.
    """
    lft = np.array([-dy, dx])
    cand = centre + np.outer([1.0, -1.0], lft) * (grown + 0.5)
    then = np.full(2, when)  # where the others are then
    crowd = ctx.whole.near(cand, then, grown + 0.5)
    room = crowd.clearance(cand, then)
    room[:, crowd.source == ctx.source[j]] = np.inf
    free = room.min(axis=1, initial=np.inf)
    arena = ctx.arena
    if arena is not None:
        walls = np.column_stack(
            [
                cand[:, 0] - arena[0],
                arena[2] - cand[:, 0],
                cand[:, 1] - arena[1],
                arena[3] - cand[:, 1],
            ]
        )
        free = np.minimum(free, walls.min(axis=1))
    return -1.0 if free[0] >= free[1] else 1.0


def clusters(discs: Discs, centre: Array, k: IntArray, grown: Array) -> list[IntArray]:
    """Groups of two or more discs the robot cannot pass between, which share one passing
    side: their radii grown by ``grown - radius`` overlap (chains of them count as one group).

    Passing one on the left and the other on the right would mean cuts no position meets,
    and a robot that pushes into both. Static discs work them out once per inflation; moving
    discs, from their centres at the stages ``k``.

    Parameters
    ----------
    discs : Discs
        The discs.
    centre : ndarray (P or 1, k, 2)
        Their centres at the stages.
    k : ndarray (k,) of int
        The stage at which the nominal comes closest to each.
    grown : ndarray (k,)
        Their radii plus the inflation, metres.
    """
    key = float(grown[0] - discs.r[0])
    static = discs.static_centres is not None
    if static and key in discs.cluster_cache:
        return discs.cluster_cache[key]
    c = centre[0] if centre.shape[0] == 1 else centre[k, np.arange(len(k))]
    gap = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    touching = gap < grown[:, None] + grown[None, :]
    groups: list[IntArray] = []
    if np.count_nonzero(touching) > len(k):  # more than the diagonal
        from scipy.sparse.csgraph import connected_components  # rare: kept off import linmpc

        _, label = connected_components(touching, directed=False)
        groups = [g for g in (np.flatnonzero(label == i) for i in np.unique(label)) if g.size > 1]
    if static:
        discs.cluster_cache[key] = groups
    return groups


def box_tangents(
    p: Array, lo: Array, hi: Array, inflation: float
) -> tuple[Array, Array, Array] | None:
    """Cuts tangent to boxes at their points nearest to ``p``: ``n' p >= n' q + inflation``.

    Every array has x and y as its middle axis, so that broadcasting runs along the boxes
    (the last axis), few operations over every stage and box at once.

    Parameters
    ----------
    p : ndarray (P, 2, 1)
        The points, metres.
    lo, hi : ndarray (2, n) or (P, 2, n)
        The boxes' lower and upper corners, metres.
    inflation : float
        Robot radius plus margin, metres.

    Returns
    -------
    tuple or None
        The unit normals (P, 2, n), the offsets and the clearances (P, n); None when a point is
        inside a box, where the nearest point gives no normal.
    """
    q = np.minimum(np.maximum(p, lo), hi)
    d = p - q
    d2 = d * d
    dist = np.sqrt(d2[:, 0] + d2[:, 1])
    if not dist.min() >= 1e-12:
        return None
    d /= dist[:, None, :]
    q *= d
    return d, q[:, 0] + q[:, 1] + inflation, dist


def smallest(values: Array, k: int) -> IntArray:
    """Columns of the ``k`` smallest values in each row of ``values`` (P, n), n > k.

    ``argpartition`` runs a selection per row, which on a map's window (a hundred boxes for each
    of twenty stages) cost more than the distances themselves; ``k`` vectorised ``argmin`` over
    the rows cost the same whatever n (12 us against 26 for n = 117, k = 4, and 11 against 13
    for n = 50), so those take the rows beyond :data:`SELECT_BY_MIN` columns.

    Parameters
    ----------
    values : ndarray (P, n)
        The values.
    k : int
        How many per row.
    """
    if values.shape[1] <= SELECT_BY_MIN:
        return np.argpartition(values, k - 1, axis=1)[:, :k]
    left = values.copy()
    rows = np.arange(len(values))
    pick = np.empty((len(values), k), dtype=np.intp)
    for j in range(k):
        pick[:, j] = col = left.argmin(axis=1)
        left[rows, col] = np.inf
    return pick


def keep_nearest(
    normal: Array, offset: Array, clearance: Array, source: IntArray, slots: int
) -> tuple[Array, Array, Array, IntArray]:
    """The cuts of the ``slots`` obstacles nearest to each point, of all the cuts given.

    Parameters
    ----------
    normal : ndarray (P, n, 2)
        Unit normals.
    offset, clearance : ndarray (P, n)
        Right-hand sides and clearances, metres.
    source : ndarray (n,) of int
        The obstacle behind each column.
    slots : int
        How many to keep per point (>= 1).
    """
    P, n = clearance.shape
    if n <= slots:
        return normal, offset, clearance, np.broadcast_to(source, (P, n))
    pick = np.argpartition(clearance, slots - 1, axis=1)[:, :slots]
    flat = (pick + n * np.arange(P)[:, None]).ravel()  # one gather per array, not per axis
    return (
        np.take(normal.reshape(-1, 2), flat, axis=0).reshape(P, slots, 2),
        np.take(offset, flat).reshape(P, slots),
        np.take(clearance, flat).reshape(P, slots),
        np.take(source, pick),
    )
