"""The tracker's obstacle rows of one step, after the moving discs' cuts: a robot that overlaps
a static obstacle backing out, the lines of each stage's region, and stage 1's hard cuts with
the check that keeps the applied input to them (see :doc:`/concepts/regions`).

Each function fills per-stage slot arrays, ``normal`` (N, M, 2), ``offset`` (N, M) and ``ids``
(N, M), for rows ``normal' p_k >= offset``; ``free`` (N,) counts each stage's slots still free,
the first free one being ``M - free``.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from linmpc.compiled import kernels
from linmpc.obstacles.base import Array, IntArray
from linmpc.obstacles.circle import Discs
from linmpc.obstacles.set import thinned

if TYPE_CHECKING:
    from linmpc.constraints.regions import Corridor
    from linmpc.models import Model
    from linmpc.obstacles.set import ObstacleSet

LINE_IDS = 1 << 40
"""Region lines are numbered from here, after every obstacle's column (the tracker moves a
line's dual with it from step to step)."""
STAGE1_AIM = 0.01
"""Metres the QP's stage-1 rows ask beyond the hard cuts (their slacks are bounded by it), so that
the input the QP gives keeps them, rather than be cut back by :func:`safe_input`."""


@dataclass(frozen=True)
class Limits:
    """What stage 1's cuts need of the robot.

    Attributes
    ----------
    model : Model
        The robot model.
    dt : float
        Step, seconds.
    v_max, w_max : float
        Speed (m/s) and turn-rate (rad/s) limits.
    stop_factor : float
        ``c = 1 + v_max / (2 a dt)`` for the braking limit ``a`` (1 without one).
    """

    model: Model
    dt: float
    v_max: float
    w_max: float
    stop_factor: float

    @classmethod
    def of(cls, model: Model, dt: float, v_max: float, w_max: float) -> Limits:
        """The limits of ``model`` at step ``dt`` (seconds), ``v_max`` (m/s), ``w_max``
        (rad/s)."""
        rate = model.rate_bounds(dt)
        dv = float(rate[0]) if rate is not None else float("inf")
        factor = 1.0 + v_max / (2.0 * dv) if 0.0 < dv < float("inf") else 1.0
        return cls(model, dt, v_max, w_max, factor)

    def clip(self, s: Array, u: Array, u_prev: Array) -> Array:
        """``u`` within the limits, from state ``s`` after ``u_prev``.

        Parameters
        ----------
        s : array (nx,)
            The state.
        u, u_prev : array (nu,)
            The input, and the one applied last.
        """
        return self.model.clip(s, u, u_prev, self.dt, self.v_max, self.w_max)


def escape_rows(
    static: ObstacleSet,
    s: Array,
    t: float,
    radius: float,
    inflation: float,
    free: IntArray,
    normal: Array,
    offset: Array,
    ids: IntArray,
) -> None:
    """A robot that overlaps a static obstacle backs out the shortest way: every later stage
    gets the tangent of that obstacle grown by ``inflation`` at its point nearest to the robot,
    ahead of the region lines (which pass beside it, or behind it, and say nothing of the way
    out). Only an overlap counts (clearance below the robot's ``radius``): a robot within its
    margin of a wall keeps the region's lines, which let it round the wall's end.

    Parameters
    ----------
    static : ObstacleSet
        The static obstacles.
    s : array (nx,)
        The measured state; the position leads it, metres.
    t : float
        Seconds.
    radius, inflation : float
        The robot's radius, and its radius plus margin, metres.
    free, normal, offset, ids : arrays
        The slots (see the module's docstring); filled in place.
    """
    near = static.near(s[None, :2], np.array([t]), radius)
    if not len(near):
        return
    surface, n, clear = near.nearest(s[None, :2], np.array([t]))
    inside = np.flatnonzero(clear[0] < radius)
    M = normal.shape[1]
    for col in inside[: M - 1]:
        slot = M - free[1:]  # the next free slot of every later stage
        ok = free[1:] > 0
        rows = np.flatnonzero(ok) + 1
        normal[rows, slot[ok]] = n[0, col]
        offset[rows, slot[ok]] = float(n[0, col] @ surface[0, col]) + inflation
        ids[rows, slot[ok]] = LINE_IDS - 1 - int(near.source[col])
        free[rows] -= 1


def region_rows(
    corridor: Corridor,
    stages: IntArray,
    points: Array,
    free: IntArray,
    normal: Array,
    offset: Array,
    ids: IntArray,
) -> None:
    """Fill each stage's free slots with the lines of its region its point is nearest to.

    Parameters
    ----------
    corridor : Corridor
        The regions of the path in use.
    stages : array (N,) of int
        Each stage's piece (:meth:`Corridor.assign`).
    points : array (N, 2)
        The stages' nominal positions, metres.
    free, normal, offset, ids : arrays
        The slots (see the module's docstring); filled in place.
    """
    M = normal.shape[1]
    n_r = corridor.normals[stages]  # (N, K, 2)
    b_r = corridor.offsets[stages]
    margin = n_r[..., 0] * points[:, None, 0] + n_r[..., 1] * points[:, None, 1] - b_r
    # inf for no line; ties go to the lower line, as in linmpc.compiled.regions.region_rows_loop
    order = np.argsort(margin, axis=1, kind="stable")[:, :M]
    rows = np.arange(len(stages))[:, None]
    slot = np.arange(M)[None, :]
    take = slot - (M - free)[:, None]  # the cuts already there come first
    ok = (take >= 0) & (take < order.shape[1])
    pick = order[rows, np.clip(take, 0, order.shape[1] - 1)]
    ok &= np.isfinite(b_r[rows, pick])
    normal[ok] = n_r[rows, pick][ok]
    offset[ok] = b_r[rows, pick][ok]
    line = LINE_IDS + stages[:, None] * n_r.shape[1] + pick  # its piece and place
    ids[ok] = line[ok]


def region_boxes(
    stages: IntArray, boxes: Array, arena_lo: Array, arena_hi: Array, lo: Array, hi: Array
) -> None:
    """Each stage's arena rows bounded by its region's local box as well.

    Parameters
    ----------
    stages : array (N,) of int
        Each stage's piece.
    boxes : array (S, 4)
        Each piece's local box (xmin, ymin, xmax, ymax), metres.
    arena_lo, arena_hi : arrays (N, 4)
        The arena rows' bounds (``x >= xmin``, ``x <= xmax``, ``y >= ymin``, ``y <= ymax``).
    lo, hi : arrays (N, 4)
        Written with the bounds within both.
    """
    box = boxes[stages]
    lo[:, 0] = np.maximum(arena_lo[:, 0], box[:, 0])
    hi[:, 1] = np.minimum(arena_hi[:, 1], box[:, 2])
    lo[:, 2] = np.maximum(arena_lo[:, 2], box[:, 1])
    hi[:, 3] = np.minimum(arena_hi[:, 3], box[:, 3])


def moving_columns(obs: ObstacleSet) -> IntArray:
    """The columns of the discs of ``obs`` that move (the discs lead the columns).

    Parameters
    ----------
    obs : ObstacleSet
        A set.
    """
    discs = next((g for g in obs.groups if isinstance(g, Discs)), None)
    return np.zeros(0, dtype=np.intp) if discs is None else discs.moving()


WALLS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
"""The arena's walls' inward normals: x >= xmin, x <= xmax, y >= ymin, y <= ymax."""


def wall_cuts(
    arena: tuple[float, float, float, float],
    s: Array,
    radius: float,
    limits: Limits,
    u_prev: Array,
) -> tuple[Array, Array]:
    """Stage 1's hard cuts for the arena's walls, as for a static obstacle's
    (:func:`first_stage_rows`): a step covers at most ``1 / c`` of the gap to each wall, moved
    back to where braking takes the robot; outside a wall, the farthest the limits take it back
    in. The arena is a hard limit of the robot's world, whatever covers it.

    Parameters
    ----------
    arena : (xmin, ymin, xmax, ymax)
        Metres.
    s : array (nx,)
        The measured state.
    radius : float
        The robot's radius, metres: its centre keeps this far inside.
    limits : Limits
        The robot's.
    u_prev : array (nu,)
        The input applied last.

    Returns
    -------
    normals : ndarray (4, 2)
    offsets : ndarray (4,)
    """
    model, dt = limits.model, limits.dt
    x0, y0, x1, y1 = arena
    bound = np.array([x0 + radius, -(x1 - radius), y0 + radius, -(y1 - radius)])
    here = WALLS @ s[:2]
    gap = bound - here  # < 0 inside
    if (gap < -limits.stop_factor * limits.v_max * dt).all():  # no step within the limits
        return np.zeros((0, 2)), np.zeros(0)  # comes near any: nothing to keep
    braked = WALLS @ model.step(s, limits.clip(s, model.brake(s, dt), u_prev), dt)[:2]
    hard = np.minimum(here + gap / limits.stop_factor, braked)
    out = gap > 0.0
    if out.any():
        hard[out] = np.minimum(bound[out], escape_reach(WALLS[out], s, limits, u_prev))
    return WALLS.copy(), hard


def escape_inputs(s: Array, limits: Limits, u_prev: Array) -> list[Array]:
    """The inputs within the limits from state ``s`` after ``u_prev`` that a robot escapes by:
    braking, and each corner and edge of the input box (full speed ahead or back, turning
    either way or not), clipped to the limits (:meth:`Limits.clip`).

    Parameters
    ----------
    s : array (nx,)
        The state.
    limits : Limits
        The robot's.
    u_prev : array (nu,)
        The input applied last.
    """
    model = limits.model
    bound = model.input_bounds(limits.v_max, limits.w_max)
    inputs = [model.brake(s, limits.dt), *(_corners(model.nu) * bound)]
    return [limits.clip(s, u, u_prev) for u in inputs]


@functools.cache
def _corners(nu: int) -> Array:
    """Every input in {-1, 0, 1}^nu, a row each (the input box's corners and edges, scaled)."""
    corners = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=nu)))
    corners.setflags(write=False)
    return corners


def escape_reach(normals: Array, s: Array, limits: Limits, u_prev: Array) -> Array:
    """The farthest along each of ``normals`` (k, 2) that any of the :func:`escape_inputs`
    takes the robot's position in one step from state ``s``, metres (k,).

    Parameters
    ----------
    normals : array (k, 2)
        Unit directions.
    s, limits, u_prev
        As for :func:`escape_inputs`.
    """
    model, dt = limits.model, limits.dt
    ends = np.array([model.step(s, u, dt)[:2] for u in escape_inputs(s, limits, u_prev)])
    return np.asarray((normals @ ends.T).max(axis=1))


def first_stage_rows(
    obs: ObstacleSet,
    s: Array,
    t: float,
    radius: float,
    overlap: float,
    limits: Limits,
    u_prev: Array,
    normal: Array,
    offset: Array,
    ids: IntArray,
) -> tuple[Array, Array]:
    """Stage 1, the one about to be executed, gets hard cuts against the obstacles nearest to
    the robot's own position: the tangents of the obstacles grown by ``radius`` (the margin is
    the later stages' to keep), brought nearer the robot so that a step covers at most
    ``1 / c`` of its gap to each (:class:`Limits`).

    A robot that brakes at ``a`` needs ``v^2 / (2 a)`` to stop; below ``v_max`` that is at most
    ``v v_max / (2 a)``, linear in the step ``v dt`` towards the obstacle. Asking the gap left
    after the step to hold that gives ``c``: the robot can always stop before the grown
    obstacle, whatever the slack of the later stages gives way to. Where braking as hard as the
    limits allow would still go nearer (a robot already too fast), the cut is moved back to
    where braking takes it, so the QP stays feasible; inside an obstacle, to where half of what
    the limits allow along the way out takes it, so that the robot backs out. Tangential motion
    is not slowed at all.

    A moving disc does not wait for the robot to stop: braking is no safer than driving when it
    comes on. Its cut asks that the robot's grown disc be clear of where the disc is after the
    step, or, where no input within the limits gets there, that the robot moves away from it
    as far as the limits allow (:func:`escape_inputs`), so that a contact it cannot avoid finds
    it moving away.

    Parameters
    ----------
    obs : ObstacleSet
        Every obstacle of the step (moving discs at ``t + dt``).
    s : array (nx,)
        The measured state.
    t : float
        Seconds.
    radius : float
        Metres the obstacles are grown by.
    overlap : float
        Metres: the robot's own radius; nearer than that to an obstacle it overlaps it, and
        must back out.
    limits : Limits
        The robot's.
    u_prev : array (nu,)
        The input applied last.
    normal, offset, ids : arrays
        The slots; stage 1's row (index 0) is filled in place with the cuts themselves (the
        tracker adds :data:`STAGE1_AIM`).

    Returns
    -------
    normals : ndarray (k, 2)
    offsets : ndarray (k,)
        The hard cuts, for :func:`safe_input`.
    """
    dt, model = limits.dt, limits.model
    M = normal.shape[1]
    normal[0], offset[0], ids[0] = 0.0, -np.inf, -1
    when = np.array([t + dt])
    near = thinned(obs.near(s[None, :2], when, limits.v_max * dt + radius + 1.0), s[:2], radius, M)
    if not len(near):
        return np.zeros((0, 2)), np.zeros(0)
    surface, n, clear = near.nearest(s[None, :2], when)
    x1 = model.step(s, limits.clip(s, model.brake(s, dt), u_prev), dt)[:2]
    kernel = kernels.get("first_stage")
    if kernel is not None and not near.moving:
        n0, hard = np.empty((M, 2)), np.empty(M)
        geometry = (radius, overlap, limits.stop_factor, STAGE1_AIM)
        k = kernel(n, surface, clear, near.source, s, x1, *geometry, normal, offset, ids, n0, hard)
        if k >= 0:  # (else the robot overlaps an obstacle: the numpy code below)
            return n0[:k], hard[:k]
    k = min(M, clear.shape[1])
    cols = np.argsort(clear[0], kind="stable")[:k]
    n0, o0 = n[0, cols], surface[0, cols]
    # Products written out, not n0 @ s: BLAS's kernel (and its last bit) depends on the CPU.
    here = n0[:, 0] * s[0] + n0[:, 1] * s[1]
    gap = (n0[:, 0] * o0[:, 0] + n0[:, 1] * o0[:, 1]) + radius - here  # < 0 outside it
    target = here + gap / limits.stop_factor
    # Braking's own step is met exactly; the solver's tolerance is the only room it needs.
    hard = np.minimum(target, n0[:, 0] * x1[0] + n0[:, 1] * x1[1])
    moves = np.isin(cols, moving_columns(near))
    if moves.any():
        best = escape_reach(n0[moves], s, limits, u_prev)  # the farthest any input gets
        hard[moves] = np.minimum(here[moves] + gap[moves], best)
    inside = (gap > radius - overlap) & ~moves  # the robot's own disc overlaps the obstacle
    if inside.any():
        drive = np.zeros(model.nu)
        drive[0] = 1.0  # the first input alone (the speed, for the unicycle)
        bound = model.input_bounds(limits.v_max, limits.w_max) * drive
        outs = [
            n0 @ model.step(s, limits.clip(s, sign * bound, u_prev), dt)[:2] for sign in (1, -1)
        ]
        out = np.max(outs, axis=0)
        leave = n0 @ x1 + 0.5 * np.maximum(out - n0 @ x1, 0.0)
        hard = np.where(inside, np.minimum(target, leave), hard)
    normal[0, :k] = n0
    offset[0, :k] = hard + STAGE1_AIM
    ids[0, :k] = near.source[cols]
    return n0, hard
