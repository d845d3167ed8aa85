"""The cut rules: which half-plane ``n' p >= b`` keeps the robot off each obstacle at each stage
(:func:`stage_cuts`, see :doc:`/concepts/qp`), and which cuts a stage keeps when it has fewer slots
than obstacles in reach (:func:`nearest_cuts`).

Boxes and polygons are cut by the tangent at their point nearest to the stage (their groups' own
:meth:`~linmpc.obstacles.base.Group.tangents`). A disc's cut may be turned to the tangent through
the robot's position, towards the side it passes the disc on (:func:`disc_cuts`): a kind whose
cut is not the tangent at its nearest point has its rule in :data:`RULES`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from linmpc.compiled import kernels
from linmpc.errors import ConfigError
from linmpc.obstacles import Circle, ObstacleSet
from linmpc.obstacles.base import Array, IntArray, as_shape, contiguous, per_point
from linmpc.obstacles.circle import Discs
from linmpc.obstacles.set import joined


class CutContext(NamedTuple):
    """What a kind's cuts may read beyond the stages' positions (see
    :func:`stage_cuts`).

    Attributes
    ----------
    headings : ndarray (P,)
        Nominal headings of the stages, rad.
    times : ndarray (P,)
        Times of the stages, seconds.
    position : ndarray (2,)
        The robot's measured position, metres.
    inflation : float
        Robot radius plus margin, metres.
    arena : (xmin, ymin, xmax, ymax) or None
        The arena box, metres.
    turn : bool
        Turn static disc cuts towards the passing side.
    whole : ObstacleSet
        The set the obstacles were taken from (:meth:`~linmpc.obstacles.ObstacleSet.near`),
        for the room beside an obstacle.
    source : ndarray (k,) of int
        The group's columns in ``whole``.
    now : float
        The time of ``position``, seconds: where a moving disc is then is the robot's place in
        the disc's own frame.
    grow : ndarray (P,)
        Metres a moving disc's radius grows by at each stage, the prediction's uncertainty
        (:func:`prediction_growth`).
    """

    headings: Array
    times: Array
    position: Array
    inflation: float
    arena: tuple[float, float, float, float] | None
    turn: bool
    whole: ObstacleSet
    source: IntArray
    now: float
    grow: Array


def prediction_growth(lead: ArrayLike, rate: float, cap: float) -> Array:
    """Metres a moving obstacle's predicted disc grows by at each lead time: ``rate`` m/s of
    lead, at most ``cap`` m (a person who turns, or walks at another speed, is still inside
    it; see :doc:`/concepts/people`).

    Parameters
    ----------
    lead : array (P,)
        Seconds from now to each stage.
    rate : float
        m/s.
    cap : float
        Metres.
    """
    return np.asarray(np.minimum(rate * np.asarray(lead, dtype=float), cap))


def disc_normals(discs: Discs, p: Array, ctx: CutContext) -> tuple[Array, Array, Array, Array]:
    """The disc cuts' unit normals, as their x and y (P, k) each, the clearances (P, k) of the
    nominal points, and the centres (P or 1, k, 2) the cuts were taken at.

    A cut is taken at the nominal point's radial direction, unless the nominal point is inside
    the grown disc or that direction has not yet turned round the disc, on the passing side
    (:func:`passing_side`), past the tangent through the robot's own position; then that
    tangent is used. So a cut never excludes both the robot (outside the grown disc) and its
    nominal point, and a robot facing a disc slides past it along the tangent instead of
    stalling in front of it.

    A moving disc gets the same rule in its own frame, where it stands still: the nominal
    point relative to the disc at each stage's time, the robot relative to where the disc is
    now (``ctx.now``), the disc grown by the prediction's uncertainty at each stage
    (``ctx.grow``), and the passing side from the relative motion. The tangent through the
    robot is then an edge of the disc's velocity obstacle: the relative motion may not enter
    it, on one side chosen once over the horizon, so the robot passes in front of the disc,
    behind it, or steps aside, and is never asked to outrun a faster one (see
    :doc:`/concepts/people`).

    Directions are compared as unit vectors, not angles: products, square roots and divisions alone,
    which every platform rounds alike, so that the compiled loop of
    :func:`linmpc.compiled.cuts.disc_cuts_loop` gives the same bits (numpy's ``arctan2`` and
    ``arccos`` use vendor code on some CPUs).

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
    extra = growth_of(discs, ctx.grow)  # (P, k): 0 for a static disc
    side, k = passing_side(discs, p, centre, clear, grown, ctx)
    if len(side) > 1:
        for members in clusters(discs, centre, k, grown):
            side[members] = side[members[np.argmin(clear[k[members], members])]]
    # The robot's direction from each centre, w, and the tangents through the robot: w turned
    # by the angle whose cosine is grown / |e| (none from inside the grown disc). A moving
    # disc's centre is where it is now.
    origin = centre if discs.static_centres is not None else discs.centres(np.array([ctx.now]))
    ex = position[0] - origin[..., 0]
    ey = position[1] - origin[..., 1]
    e = np.hypot(ex, ey)
    if e.min() > 0.0:
        wx, wy = ex / e, ey / e
    else:  # the robot at a centre: any direction, +x
        away = e > 0.0
        wx = np.divide(ex, e, out=np.ones_like(e), where=away)
        wy = np.divide(ey, e, out=np.zeros_like(e), where=away)
    cos_reach = np.minimum((grown + extra) / np.maximum(e, 1e-12), 1.0)
    sin_reach = np.sqrt((1.0 - cos_reach) * (1.0 + cos_reach))
    # The nominal point's direction has not turned past the tangent on the passing side: it
    # lies behind w on that side, or ahead of it by less than the tangent's angle.
    cross = wx * uy - wy * ux
    dot = wx * ux + wy * uy
    # A nominal point inside the grown disc says little about where to pass: use the tangent.
    turned = (side * cross < 0.0) | (dot > cos_reach) | (clear - extra < inflation)
    tx = wx * cos_reach - side * (wy * sin_reach)
    ty = wy * cos_reach + side * (wx * sin_reach)
    return np.where(turned, tx, ux), np.where(turned, ty, uy), clear, centre


def growth_of(discs: Discs, grow: Array) -> Array:
    """The prediction's growth of each disc's radius at each stage (P, k), metres: ``grow``
    for a moving disc, 0 for a static one.

    Parameters
    ----------
    discs : Discs
        The discs.
    grow : ndarray (P,)
        Metres, per stage (:func:`prediction_growth`).
    """
    return np.asarray(grow[:, None] * discs.moves[None, :])


def passing_side(
    discs: Discs, p: Array, centre: Array, clearance: Array, grown: Array, ctx: CutContext
) -> tuple[Array, IntArray]:
    """+1 to pass a disc turning counter-clockwise round it (on its right), -1 clockwise,
    and the stage at which the nominal comes closest to each disc.

    Read off the nominal trajectory where it comes closest, against its direction of travel
    there: the heading for a static disc, the motion relative to the disc for a moving one
    (:func:`relative_direction`, at a stage before the last). Where it runs through the
    centre, take the side with more room from the other obstacles and the arena walls. The
    room is measured at a point beside the disc on either side, against the obstacles of the
    whole set the discs were taken from (``ctx.whole``) that come as near to it as it is to
    the disc's centre: an obstacle out of the horizon's reach may still crowd one side.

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
    moving = discs.moving()
    if moving.size and len(clearance) > 1:
        # Not the last stage: the nominal's is the reference's, reseeded, not the last plan's
        # (the plan kept the side it was given; the reference says nothing of it).
        k[moving] = np.argmin(clearance[:-1, moving], axis=0)
    cols = np.arange(nc)
    c = centre[0] if centre.shape[0] == 1 else centre[k, cols]
    dx, dy = np.cos(h[k]), np.sin(h[k])
    for j in moving:
        dx[j], dy[j] = relative_direction(discs, p, ctx, int(j), int(k[j]))
    rx, ry = p[k, 0] - c[:, 0], p[k, 1] - c[:, 1]
    cross = dx * ry - dy * rx
    side = -np.sign(cross)
    tied = np.abs(cross) < 1e-3 * np.maximum(np.hypot(rx, ry), 1e-9)
    for j in np.flatnonzero(tied):
        side[j] = room_side(c[j], float(dx[j]), float(dy[j]), float(grown[j]), t[k[j]], ctx, int(j))
    return np.asarray(side, dtype=np.float64), k


def relative_direction(
    discs: Discs, p: Array, ctx: CutContext, j: int, at: int
) -> tuple[float, float]:
    """The unit direction in which the nominal moves relative to moving disc ``j`` from the
    robot at ``ctx.now`` to stage ``at`` (the chord of the relative motion, which says on which
    side of the disc's centre the robot's relative line passes, as a velocity obstacle does;
    one stage's step, the last one reseeded from the reference, says little); the stage's
    heading where the two move alike.

    Parameters
    ----------
    discs, p, ctx
        As for :func:`passing_side` (``ctx`` gives the robot's position and ``now``).
    j, at : int
        The disc's column and the stage.
    """
    span = ctx.times[at] - ctx.now
    mx = (p[at, 0] - ctx.position[0]) - discs.c[j, 2] * span
    my = (p[at, 1] - ctx.position[1]) - discs.c[j, 3] * span
    m = math.hypot(mx, my)
    if m < 1e-9:
        return math.cos(ctx.headings[at]), math.sin(ctx.headings[at])
    return mx / m, my / m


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


def stage_cuts(
    obstacles: ObstacleSet,
    points: ArrayLike,
    headings: ArrayLike,
    times: ArrayLike,
    position: ArrayLike,
    inflation: float,
    arena: tuple[float, float, float, float] | None = None,
    *,
    turn: bool = True,
    now: float | None = None,
    grow: ArrayLike | None = None,
) -> tuple[Array, Array, Array]:
    """Half-planes ``n' p >= b`` that keep a disc of radius ``inflation`` off each obstacle.

    Each cut is tangent to the obstacle grown by ``inflation``. For a box or a polygon it is
    taken at the point nearest to the nominal point. For a disc it is taken at the nominal
    point's radial direction, or turned to the tangent through the robot's position towards
    its passing side (:func:`disc_normals`); a moving disc's by the same rule in its own frame,
    at its position at each stage's time, grown by ``grow``.

    Parameters
    ----------
    obstacles : ObstacleSet
        The obstacles (those near the horizon, say: :meth:`ObstacleSet.near`).
    points : array (P, 2)
        Nominal positions of the stages, metres.
    headings : array (P,)
        Nominal headings of the stages, rad (travel direction).
    times : array (P,)
        Times of the stages, seconds.
    position : array (2,)
        The robot's measured position, metres.
    inflation : float
        Robot radius plus safety margin, metres.
    arena : (xmin, ymin, xmax, ymax), optional
        Used to choose the side with more room when the nominal runs through a disc's centre.
    turn : bool
        Turn disc cuts towards the passing side as described; False keeps the radial cuts.
    now : float, optional
        The time of ``position``, seconds (default: the first stage's time).
    grow : array (P,), optional
        Metres a moving disc's radius grows by at each stage (default none:
        :func:`prediction_growth`).

    Returns
    -------
    normal : ndarray (P, n, 2)
        Unit normals pointing away from the obstacles.
    offset : ndarray (P, n)
        Right-hand sides b, metres.
    clearance : ndarray (P, n)
        Clearance of each nominal point from each obstacle, metres (negative inside).
    """
    p = np.ascontiguousarray(as_shape(points, (-1, 2), "points"))
    h, t = as_shape(headings, (-1,), "headings"), as_shape(times, (-1,), "times")
    at = as_shape(position, (2,), "position")
    first = float(t[0]) if len(t) else 0.0
    start = first if now is None else float(now)
    g = np.zeros(len(p)) if grow is None else per_point(grow, (len(p),), "grow")
    whole = obstacles.whole
    parts = []
    for group, own in obstacles.parts():
        rule = RULES.get(group.kind)
        if rule is None:
            parts.append(group.tangents(p, t, float(inflation)))
        else:
            ctx = CutContext(h, t, at, float(inflation), arena, turn, whole, own, start, g)
            parts.append(rule(group, p, ctx))
    if not parts:
        return np.zeros((len(p), 0, 2)), np.zeros((len(p), 0)), np.zeros((len(p), 0))
    return joined(parts)


def nearest_cuts(
    obstacles: ObstacleSet,
    points: ArrayLike,
    headings: ArrayLike,
    times: ArrayLike,
    position: ArrayLike,
    inflation: float,
    slots: int,
    arena: tuple[float, float, float, float] | None = None,
    *,
    turn: bool = True,
    now: float | None = None,
    grow: ArrayLike | None = None,
) -> tuple[Array, Array, Array, IntArray]:
    """The cuts of :func:`stage_cuts` of the ``slots`` obstacles nearest to each point.

    Parameters
    ----------
    obstacles, points, headings, times, position, inflation, arena, turn, now, grow
        As for :func:`stage_cuts`.
    slots : int
        How many cuts to keep per point (>= 1); all of them when there are no more.

    Returns
    -------
    normal : ndarray (P, k, 2)
        Unit normals, ``k = min(slots, n)`` per point, in no particular order.
    offset, clearance : ndarray (P, k)
        Right-hand sides and clearances, metres.
    source : ndarray (P, k) of int
        The obstacle behind each cut, as its column in the set ``obstacles`` was taken from by
        :meth:`ObstacleSet.near` (its own column when it was not): the same obstacle has the
        same number at every step.
    """
    if slots < 1:
        raise ConfigError(f"slots must be >= 1, got {slots}")
    groups = obstacles.groups
    if len(groups) == 1 and len(obstacles) > slots:
        p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        chosen = groups[0].nearest_tangents(p, float(inflation), slots)
        if chosen is not None:
            return chosen[0], chosen[1], chosen[2], obstacles.source[chosen[3]]
    normal, offset, clearance = stage_cuts(
        obstacles,
        points,
        headings,
        times,
        position,
        inflation,
        arena,
        turn=turn,
        now=now,
        grow=grow,
    )
    return keep_nearest(normal, offset, clearance, obstacles.source, slots)


def disc_cuts(discs: Discs, p: Array, ctx: CutContext) -> tuple[Array, Array, Array]:
    """The discs' cuts of :func:`stage_cuts`: unit normals (P, k, 2), offsets (P, k) and the
    nominal points' clearances (P, k), by the ``disc_cuts`` kernel where it is loaded
    (:func:`linmpc.compiled.cuts.disc_cuts_loop`) or by :func:`disc_normals`.

    Parameters
    ----------
    discs : Discs
        The discs.
    p : ndarray (P, 2)
        Nominal positions of the stages, metres.
    ctx : CutContext
        Headings, times, the robot's position, the inflation and the rest.
    """
    P = len(p)
    h, t = per_point(ctx.headings, (P,), "headings"), per_point(ctx.times, (P,), "times")
    ctx = ctx._replace(headings=h, times=t, grow=per_point(ctx.grow, (P,), "grow"))
    kernel = kernels.get("disc_cuts")
    if kernel is not None:
        return _compiled_disc_cuts(kernel, discs, p, ctx)
    nx, ny, clearance, centre = disc_normals(discs, p, ctx)
    normal = np.empty((*nx.shape, 2))
    normal[..., 0], normal[..., 1] = nx, ny
    offset = nx * centre[..., 0] + ny * centre[..., 1] + discs.r + ctx.inflation
    return normal, offset + growth_of(discs, ctx.grow), clearance


def _compiled_disc_cuts(
    kernel: Any, discs: Discs, p: Array, ctx: CutContext
) -> tuple[Array, Array, Array]:
    """:func:`disc_cuts` by the ``disc_cuts`` loop; a second call where the nominal runs
    through a centre, with the side the room beside it gives (as :func:`passing_side` does)."""
    P, k = len(p), len(discs.r)
    out = np.empty((P, k, 2)), np.empty((P, k)), np.empty((P, k))
    rows = contiguous(p, ctx.headings, ctx.times, ctx.position)
    geometry = (ctx.inflation, ctx.turn, discs.c, discs.r, discs.moves, ctx.now, ctx.grow)
    side = np.empty(k)
    if kernel(*rows, *geometry, side, False, *out):
        return out
    h, t, clearance = rows[1], rows[2], out[2]
    for j in np.flatnonzero(side == 0.0):
        at = int(np.argmin(clearance[:, j]))
        still = discs.static_centres
        centre = (still if still is not None else discs.centres(t[at : at + 1]))[0, j]
        grown = float(discs.r[j] + ctx.inflation)
        if discs.moves[j]:
            dx, dy = relative_direction(discs, p, ctx, int(j), at)
        else:
            dx, dy = float(np.cos(h[at])), float(np.sin(h[at]))
        side[j] = room_side(centre, dx, dy, grown, t[at], ctx, int(j))
    kernel(*rows, *geometry, side, True, *out)
    return out


Rule = Callable[[Any, Array, CutContext], tuple[Array, Array, Array]]
RULES: dict[type, Rule] = {Circle: disc_cuts}
"""Each kind whose cut is not the tangent at its point nearest to the stage, and its rule."""
