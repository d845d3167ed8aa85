"""The cut slots of a tracker step (:class:`CutSlots`): which half-plane each of a stage's
``obstacle_slots`` rows holds, filled at every step from what the robot sees.

At stage 1 the hard cuts at the robot's own position (:func:`~linmpc.constraints.rows.
first_stage_rows`); at every later stage the moving discs' cuts at their predicted positions
(:func:`~linmpc.constraints.cuts.nearest_cuts`), a robot that overlaps a static obstacle backing
out (:func:`~linmpc.constraints.rows.escape_rows`), and the lines of the stage's convex region
for the static obstacles (:mod:`linmpc.constraints.regions`), nearest first. The QP's assembly
writes the slots into its constraint values (:mod:`linmpc.qp.assemble`).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from linmpc.constraints import rows as cut_rows
from linmpc.constraints.cuts import nearest_cuts, prediction_growth
from linmpc.constraints.regions import LOCAL, PIECE, Corridor, Layers
from linmpc.obstacles import ObstacleSet
from linmpc.obstacles.base import Array, IntArray
from linmpc.obstacles.circle import Discs
from linmpc.obstacles.points import spread

Arena = tuple[float, float, float, float]


class Settings(Protocol):
    """What the slots read of the tracker's settings (an
    :class:`~linmpc.control.config.MPCConfig`). Units: metres, seconds."""

    @property
    def horizon(self) -> int:
        """N."""
        ...

    @property
    def obstacle_slots(self) -> int:
        """M, the cut rows a stage has."""
        ...

    @property
    def step(self) -> float:
        """The step, seconds."""
        ...

    @property
    def robot_radius(self) -> float:
        """Metres."""
        ...

    @property
    def obstacle_margin(self) -> float:
        """Metres kept beyond the robot's radius."""
        ...

    @property
    def reach(self) -> float:
        """Metres within which an obstacle counts for the horizon."""
        ...

    @property
    def prediction_growth(self) -> float:
        """m/s of lead time a moving disc grows by."""
        ...

    @property
    def prediction_growth_max(self) -> float:
        """Metres: the most it grows by."""
        ...

    @property
    def arena(self) -> Arena | None:
        """(xmin, ymin, xmax, ymax), metres, or None."""
        ...

    @property
    def turn_cuts(self) -> bool:
        """Whether a disc's cut turns towards its passing side."""
        ...


class CutSlots:
    """The cut slots of every step, and the stages' boxes of the arena rows.

    Parameters
    ----------
    settings : Settings
        The tracker's settings.
    limits : Limits
        What stage 1's cuts need of the robot (:class:`~linmpc.constraints.rows.Limits`).
    box_lo, box_hi : arrays (N, 4)
        Views of the arena rows' lower and upper bounds, each stage's box: the arena's within
        its region's local box.
    stage1_slacks : array (M,)
        A view of the upper bounds of stage 1's cut slacks: bounded by
        :data:`~linmpc.constraints.rows.STAGE1_AIM` where a row is held hard.

    Attributes
    ----------
    normal : ndarray (N, M, 2)
        Each slot's unit normal (0 where empty).
    offset : ndarray (N, M)
        Each slot's offset, metres (-inf where empty).
    ids : ndarray (N, M) of intp
        The obstacle in each slot, as its column in the set given to :meth:`fill`, or a region's
        line numbered from :data:`~linmpc.constraints.rows.LINE_IDS`; -1 where empty.
    prev_ids : ndarray (N, M) of intp
        ``ids`` at the step before (their duals are moved to where their obstacles are now:
        :meth:`moved`).
    hard : (normals (k, 2), offsets (k,))
        Stage 1's hard cuts of the last step, which the input must keep.
    stages_kernel, rows_kernel : callable or None
        The compiled ``stages`` and ``region_rows`` twins, or None for the numpy code.
    """

    def __init__(
        self,
        settings: Settings,
        limits: cut_rows.Limits,
        box_lo: Array,
        box_hi: Array,
        stage1_slacks: Array,
    ) -> None:
        self.settings = s = settings
        N, M = s.horizon, s.obstacle_slots
        self.normal = np.zeros((N, M, 2))
        self.offset = np.full((N, M), -np.inf)
        self.ids = np.full((N, M), -1, dtype=np.intp)
        self.hard: tuple[Array, Array] = (np.zeros((0, 2)), np.zeros(0))
        self.limits = limits
        self.stages_kernel: Any = None
        self.rows_kernel: Any = None
        self._times = s.step * np.arange(1, N + 1)
        self._grow = prediction_growth(self._times, s.prediction_growth, s.prediction_growth_max)
        self._free: IntArray = np.empty(N, dtype=np.intp)
        self._pieces = np.zeros(N, dtype=np.intp)
        # Pieces a stage may be matched to: as far as the robot can go over the horizon.
        self._window = int(np.ceil(s.reach / PIECE)) + 4
        # The slots' obstacles at the step before, and the sets both were numbered in.
        self._later = np.r_[1:N, N - 1]
        self.prev_ids = self.ids.copy()
        self._ids_from: tuple[ObstacleSet, object] | None = None  # the set and the corridor
        self._prev_from: tuple[ObstacleSet, object] | None = None
        self._arena_lo, self._arena_hi = arena_rows(N, s.arena, s.robot_radius)
        self._box_lo, self._box_hi = box_lo, box_hi
        box_lo[:], box_hi[:] = self._arena_lo, self._arena_hi
        self._boxed = False  # whether the stages' boxes are a region's, or the arena's alone
        self._stage1_slacks = stage1_slacks

    def fill(
        self,
        obs: ObstacleSet,
        layers: Layers,
        path: object,
        s: Array,
        t: float,
        nominal: Array,
        applied: Array,
    ) -> None:
        """Fill the slots of this step.

        Parameters
        ----------
        obs : ObstacleSet
            What the robot sees now.
        layers : Layers
            The static obstacles apart from the moving discs, and the corridor of ``path``.
        path : Reference
            The reference in use (the corridor is built along it).
        s : array (nx,)
            The measured state.
        t : float
            Seconds.
        nominal : array (N + 1, nx)
            The nominal states the QP is linearised around; the pose leads each.
        applied : array (nu,)
            The input applied at the step before.
        """
        cfg = self.settings
        M = cfg.obstacle_slots
        ids = self.ids
        # The slots' obstacles of the step before are kept, to move their duals (moved).
        self.prev_ids[:] = ids
        self._prev_from = self._ids_from
        corridor = None
        normal, offset = self.normal, self.offset
        normal.fill(0.0)
        offset.fill(-np.inf)  # an empty slot
        ids.fill(-1)
        points = nominal[1:, :2]
        static, moving, moving_cols = layers.split(obs)
        free = self._free
        free.fill(M)
        inflation = cfg.robot_radius + cfg.obstacle_margin
        if len(moving):
            self._moving_cuts(moving, moving_cols, s, t, points, nominal)
        cut_rows.escape_rows(static, s, t, cfg.robot_radius, inflation, free, normal, offset, ids)
        self._cloud_rows(obs, points, inflation, share=len(static) > 0)
        if len(static):
            corridor = layers.corridor(path, static, inflation, cfg.arena)
            self._region_rows(corridor, s, nominal)
        elif self._boxed:  # the arena's box alone, as the constructor left it
            self._box_lo[:], self._box_hi[:] = self._arena_lo, self._arena_hi
        self._boxed = corridor is not None
        grown = cfg.robot_radius + 0.5 * cfg.obstacle_margin
        self.hard = cut_rows.first_stage_rows(
            obs, s, t, grown, cfg.robot_radius, self.limits, applied, normal, offset, ids
        )
        self._hold_stage_one(s, nominal, moving_cols)
        self._ids_from = (obs, corridor)

    def _moving_cuts(
        self,
        moving: ObstacleSet,
        moving_cols: IntArray,
        s: Array,
        t: float,
        points: Array,
        nominal: Array,
    ) -> None:
        """The moving discs' cuts into the first slots of every stage
        (:func:`~linmpc.constraints.cuts.nearest_cuts`, in each disc's own frame). A disc counts
        within the robot's reach plus its own travel over the horizon: one that closes fast
        enters the QP while there is still time to step aside."""
        cfg = self.settings
        times = t + self._times
        lookahead = float(self._times[-1])
        (discs,) = moving.groups
        assert isinstance(discs, Discs)  # (what moves is a disc)
        speed = np.hypot(discs.c[:, 2], discs.c[:, 3])
        near = moving.near(points, times, cfg.reach + float(speed.max()) * lookahead)
        if not len(near):
            return
        inflation = cfg.robot_radius + cfg.obstacle_margin
        args = (points, nominal[1:, 2], times, s[:2], inflation, cfg.obstacle_slots, cfg.arena)
        n_m, b_m, c_m, src = nearest_cuts(near, *args, turn=cfg.turn_cuts, now=t, grow=self._grow)
        k = n_m.shape[1]
        reach = c_m < cfg.reach + speed[src] * lookahead
        self.normal[:, :k] = n_m * reach[..., None]
        self.offset[:, :k] = np.where(reach, b_m, -np.inf)
        self.ids[:, :k] = np.where(reach, moving_cols[src], -1)
        self._free -= reach.sum(axis=1)

    def _cloud_rows(self, obs: ObstacleSet, points: Array, inflation: float, share: bool) -> None:
        """The point clouds' lines into the free slots of every stage after the first, at its
        nominal point (:func:`~linmpc.obstacles.points.spread`: a wall of a thousand hits is one
        line), of the points within a region's local box's reach of it. Beside a map's corridor
        they take at most half of a stage's free slots, the corridor's lines the rest."""
        clouds = obs.clouds
        free = (self._free[1:] + 1) // 2 if share else self._free[1:]
        count = int(free.max(initial=0))
        if clouds is None or not count:
            return
        picks, n, b = spread(clouds.xy, clouds.r, points[1:], inflation, count, within=LOCAL)
        M = self.settings.obstacle_slots
        stage, line = np.nonzero((picks >= 0) & (np.arange(count)[None, :] < free[:, None]))
        slot = M - self._free[1:][stage] + line
        rows = stage + 1
        self.normal[rows, slot] = n[stage, line]
        self.offset[rows, slot] = b[stage, line]
        self.ids[rows, slot] = obs.point_columns.start + picks[stage, line]
        np.subtract.at(self._free, rows, 1)

    def moved(self, y: Array, rows: slice) -> Array:
        """The previous step's duals ``y`` with each cut's dual moved to the slot its obstacle
        holds now (:func:`moved_duals`).

        Parameters
        ----------
        y : array (m,)
            The previous step's duals.
        rows : slice
            The cut rows in ``y``.
        """
        now, before = self._ids_from, self._prev_from
        if now is None or before is None:
            return y
        return moved_duals(y, rows, self.ids, self.prev_ids, self._later, now, before)

    def _region_rows(self, corridor: Corridor, s: Array, nominal: Array) -> None:
        """The lines of each stage's region into its free slots, and each stage's box."""
        stages = corridor.stages(s[:2], nominal, self._window, self.stages_kernel, self._pieces)
        slots = (self._free, self.normal, self.offset, self.ids)
        arena = (corridor.boxes, self._arena_lo, self._arena_hi, self._box_lo, self._box_hi)
        if self.rows_kernel is not None:
            lines = (corridor.normals, corridor.offsets, cut_rows.LINE_IDS)
            self.rows_kernel(*lines, stages, nominal, *slots, *arena)
        else:
            cut_rows.region_rows(corridor, stages, nominal[1:, :2], *slots)
            cut_rows.region_boxes(stages, *arena)

    def _hold_stage_one(self, s: Array, nominal: Array, moving_cols: IntArray) -> None:
        """Bound stage 1's cut slacks by the aim where the QP's stage 1 is the model's own step
        from the measured state (a nominal that starts there); elsewhere a hard row could make
        the QP infeasible, and the safety filter keeps the cuts on its own. Only a static
        obstacle's row: a moving disc's, held hard, can take OSQP to its iteration cap while the
        robot overtakes it, and the filter keeps it anyway."""
        self._stage1_slacks.fill(np.inf)
        if nominal[0].tolist() == s.tolist():  # (lists: a few numbers, compared at once)
            ids = self.ids
            held = ids[0] >= 0
            if len(moving_cols):  # a broadcast comparison: np.isin costs more on so few
                held &= ~(ids[0][:, None] == moving_cols[None, :]).any(axis=1)
            self._stage1_slacks[held] = cut_rows.STAGE1_AIM


def arena_rows(horizon: int, arena: Arena | None, radius: float) -> tuple[Array, Array]:
    """Each stage's arena rows' bounds (N, 4): x >= xmin, x <= xmax, y >= ymin, y <= ymax for
    the robot's centre (infinite without an arena), metres.

    Parameters
    ----------
    horizon : int
        N.
    arena : (xmin, ymin, xmax, ymax) or None
        Metres.
    radius : float
        The robot's radius, metres.
    """
    lo = np.full((horizon, 4), -np.inf)
    hi = np.full((horizon, 4), np.inf)
    if arena is not None:
        xmin, ymin, xmax, ymax = (float(v) for v in arena)
        lo[:, 0], hi[:, 1], lo[:, 2], hi[:, 3] = (
            xmin + radius,
            xmax - radius,
            ymin + radius,
            ymax - radius,
        )
    return lo, hi


def moved_duals(
    y: Array,
    rows: slice,
    ids: IntArray,
    prev: IntArray,
    later: IntArray,
    now: tuple[ObstacleSet, object],
    before: tuple[ObstacleSet, object],
) -> Array:
    """The previous duals ``y`` with each cut's dual moved to where its obstacle is now.

    A wall the plan presses against binds one stage earlier at each step (the nominal is
    the previous plan shifted), and in whichever slot its obstacle now holds: left where it
    was, its multiplier (hundreds, on a wall) would press on another obstacle, or on none,
    and OSQP spends tens of iterations moving it. So the dual of a box's or a polygon's cut
    goes to the slot of the same obstacle one stage earlier (at the last stage, the same
    stage), and to none where that obstacle is no longer kept. A disc's cut is not taken at
    the nominal's nearest point (it is turned to the tangent through the robot, or taken
    where a moving disc will be), so it does not move down the horizon with the plan, and
    its dual stays in its row (moved too, they cost OSQP iterations). Only for a backend that
    asks for it (``follows_cuts``); the measurements: docs/benchmarks/tuning.md.

    Parameters
    ----------
    y : array (m,)
        The previous step's duals.
    rows : slice
        The cut rows in ``y``.
    ids, prev : arrays (N, M) of intp
        Each slot's obstacle or line (-1: empty) now and at the step before.
    later : array (N,) of intp
        The stage each stage takes its dual from (``k + 1``; the last stage, its own).
    now, before : (ObstacleSet, Corridor or None)
        The set the columns were numbered in and the corridor, now and at the step before.
    """
    old = y[rows].reshape(ids.shape)
    # No cut bound: nothing to move. (ADMM leaves round-off, 1e-22, on free rows; a binding
    # cut's multiplier is 1 or more.)
    if float(np.abs(old).max(initial=0.0)) <= 1e-6:
        return y
    # An obstacle's column means the same obstacle in a set numbered alike; a region's line
    # number, the same line of the same corridor.
    same_set = now[0].numbered_like(before[0])
    same_lines = now[1] is not None and now[1] is before[1]
    if not (same_set or same_lines):
        return y
    y = y.copy()
    same = prev[later][:, None, :] == ids[:, :, None]  # (N, M now, M before)
    line = ids >= cut_rows.LINE_IDS // 2
    # A box's or a polygon's cut (columns after the discs), and a region's line, move.
    moves = (line & same_lines) | (~line & (ids >= len(now[0].circles)) & same_set)
    same &= moves[:, :, None]
    moved = np.matmul(same, old[later][:, :, None])[..., 0]
    y[rows] = np.where(moves, moved, old).ravel()
    return y
