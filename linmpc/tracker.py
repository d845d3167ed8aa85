"""The linear time-varying MPC tracker: one sparse QP per step, one persistent solver.

At every step the robot model is linearised around a nominal trajectory (the reference, or the
previous plan shifted by one step), the obstacles become half-planes tangent to them, and only
the value arrays of the fixed-pattern QP are refilled before the solver is called.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from linmpc import kernels
from linmpc.config import MPCConfig, with_overrides
from linmpc.controller import Attempt, RecedingHorizon
from linmpc.errors import ConfigError
from linmpc.obstacles import ObstacleSet
from linmpc.obstacles.regions import PIECE, Corridor
from linmpc.qp.condensed import Condenser
from linmpc.qp.layout import SparseLayout, stage_scale
from linmpc.reference import Reference
from linmpc.solvers import make_backend
from linmpc.solvers.base import FAILED, INACCURATE, SOLVED, Problem, QPResult

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

_SAFE_TOLERANCE = 1e-4
"""Metres by which an input may break a stage-1 cut before it is replaced (solver round-off)."""
_SAFE_STEPS = 12
_STAGE1_AIM = 0.01
"""Metres the QP's stage-1 rows ask beyond the hard cuts that :meth:`LTVTracker._safe` keeps."""
"""Bisection steps for the share of the input that keeps the stage-1 cuts."""
_LINE_IDS = 1 << 40
"""Region lines are numbered from here, after every obstacle's column (see _warm_duals)."""


@dataclass(frozen=True)
class QPSnapshot:
    """The QP of one tracker step, as handed to the solver (see :meth:`LTVTracker.last_qp`).

    In the deviations ``d = z - zbar`` from the nominal: ``min 1/2 d'Pd + q'd`` subject to
    ``l <= A d <= u``, with the layout of :class:`~linmpc.qp.layout.SparseLayout`.

    Attributes
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint matrix with this step's values.
    q, l, u : ndarray
        Linear cost and row bounds.
    zbar : ndarray
        The nominal decision vector the deviations are taken from.
    u_start : int
        Column of the first input.
    nu : int
        Inputs per stage.
    """

    P: sparse.csc_matrix
    q: Array
    A: sparse.csc_matrix
    l: Array
    u: Array
    zbar: Array
    u_start: int

    nu: int = 2

    def first_input(self, d: Array) -> Array:
        """The first input ``u_0`` of a solution ``d`` of this QP (for the unicycle (v, w) in
        m/s and rad/s).

        Parameters
        ----------
        d : array (n,)
            A solution in deviations.
        """
        first = slice(self.u_start, self.u_start + self.nu)
        return np.asarray(self.zbar[first] + d[first])


class LTVTracker(RecedingHorizon):
    """Linear time-varying MPC that tracks a :class:`~linmpc.reference.Reference`.

    Parameters
    ----------
    reference : Reference
        What to track; its dt is the controller's (a ``dt`` given in the config must equal it).
    config : MPCConfig, optional
        Settings; defaults to ``MPCConfig()``.
    **overrides
        Fields of :class:`MPCConfig` to change, e.g. ``solver="piqp"`` or ``horizon=40``.

    Examples
    --------
    >>> tracker = LTVTracker(reference, solver="osqp")          # doctest: +SKIP
    >>> u, record = tracker.step(state, t, obstacles)            # doctest: +SKIP
    """

    kind = "ltv"

    def __init__(
        self, reference: Reference, config: MPCConfig | None = None, **overrides: Any
    ) -> None:
        super().__init__(reference, with_overrides(config, overrides, "tracker"))
        cfg = self.config  # its dt is the reference's when it gave none
        N, M = cfg.horizon, cfg.obstacle_slots
        model = self.model
        self.layout = lay = SparseLayout(
            N, M, cfg.weights(), cfg.step, model, v_max=cfg.v_max, w_max=cfg.w_max
        )
        self.condenser = Condenser(lay) if cfg.formulation == "condensed" else None
        P, A = (lay.P, lay.A) if self.condenser is None else (self.condenser.P, self.condenser.A)
        self.backend = make_backend(cfg.solver, P, A.copy(), **_backend_options(cfg))
        limit = self.backend.max_horizon
        if limit is not None and limit < N:
            raise ConfigError(
                f"solver {cfg.solver!r} is refused at horizon {N} (it is used up to N = {limit}): "
                f"{self.backend.max_horizon_reason}"
            )
        w = cfg.weights()
        self._q_state = np.vstack([np.tile(w.state, (N, 1)), w.terminal])
        self._r_input = w.input
        self._s_rate = w.rate
        self._q = np.zeros(lay.n)
        self._q[lay.s_start :] = w.slack_l1 * np.repeat(stage_scale(N, w.first_stage), M + 1)
        self._l = np.zeros(lay.m)
        self._u = np.zeros(lay.m)
        self._a_data = np.empty(lay.A.nnz)
        # A view of the current values as a matrix, for the deviation shift A @ zbar.
        self._A_now = sparse.csc_matrix((self._a_data, lay.A.indices, lay.A.indptr), lay.A.shape)
        # The nominal trajectory lives in zbar; bar_s and bar_u are views of it.
        self._zbar = np.zeros(lay.n)
        self._bar_s, self._bar_u, _ = lay.split(self._zbar)
        # The QP in deviations d = z - zbar: its linear cost and row bounds.
        self._q_dev = np.empty(lay.n)
        self._l_dev = np.empty(lay.m)
        self._u_dev = np.empty(lay.m)
        self._problem = Problem(self._q_dev, self._a_data, self._l_dev, self._u_dev)
        self._times = cfg.step * np.arange(1, N + 1)
        lim = np.tile(model.input_bounds(cfg.v_max, cfg.w_max), N)
        self._l[lay.r_ubox], self._u[lay.r_ubox] = -lim, lim
        rows = np.tile(lay.row_bounds, N)
        self._l[lay.r_srow], self._u[lay.r_srow] = -rows, rows
        self._rate = model.rate_bounds(cfg.step)
        if self._rate is not None:
            rate = np.tile(self._rate, N)
            self._l[lay.r_rate], self._u[lay.r_rate] = -rate, rate
        self._l[lay.r_sbox], self._u[lay.r_sbox] = 0.0, np.inf
        # OSQP gives each row a step size by whether its bounds are finite, and refactors its
        # system whenever a row changes between free and bounded (a slot filled or emptied).
        # For such a backend an empty slot is the zero row 0 >= -1, which every z meets.
        self._steady = steady = self.backend.steady_rows
        self._empty_bound = -1.0 if steady else -np.inf
        self._emptied = slice(0, 3 if steady else 2)  # what an empty slot zeroes: n (and slack)
        self._l[lay.r_obs], self._u[lay.r_obs] = self._empty_bound, np.inf
        lay.obs_values[..., self._emptied] = 0.0
        self._l_obs = self._l[lay.r_obs].reshape(N, M)  # a view: the cuts' lower bounds
        if M:
            kernels.load()  # compiled now, so that no step pays for it
        # The obstacle in each cut slot (its column in the set passed to step; -1: empty), now
        # and at the step before, and the sets they were numbered in (see _warm_duals).
        self._slot_ids = np.full((N, M), -1, dtype=np.intp)
        self._later = np.r_[1:N, N - 1]
        self._prev_ids = self._slot_ids.copy()
        self._ids_from: ObstacleSet | None = None
        self._prev_from: ObstacleSet | None = None
        # Stage 1's hard cuts (normals, offsets) at this step, for _safe.
        self._hard: tuple[Array, Array] = (np.zeros((0, 2)), np.zeros(0))
        rate = model.rate_bounds(cfg.step)
        dv = float(rate[0]) if rate is not None else math.inf
        self._stop_factor = 1.0 + cfg.v_max / (2.0 * dv) if 0.0 < dv < math.inf else 1.0
        # Pieces a stage may be matched to: as far as the robot can go over the horizon.
        self._window = int(np.ceil(cfg.reach / PIECE)) + 4
        self._set_box()
        self.reset()

    def last_qp(self) -> QPSnapshot:
        """A copy of the QP the last :meth:`step` handed to the solver (sparse form, whatever
        the formulation), to inspect it or solve it again with another solver."""
        lay = self.layout
        A = sparse.csc_matrix((self._a_data.copy(), lay.A.indices, lay.A.indptr), lay.A.shape)
        return QPSnapshot(
            lay.P.copy(),
            self._q_dev.copy(),
            A,
            self._l_dev.copy(),
            self._u_dev.copy(),
            self._zbar.copy(),
            lay.u_start,
            lay.nu,
        )

    def reset(self) -> None:
        """Forget the previous plan, the warm start and the failure count."""
        super().reset()
        self._d: Array | None = None
        self._y: Array | None = None

    def _on_failure(self) -> None:
        self._d = None
        self._y = None

    def _safe(self, s: Array, u: Array, brake: Array) -> Array:
        """``u``, or the blend of ``u`` and ``brake`` nearest ``u`` that keeps the step's hard
        stage-1 cuts (:meth:`_first_stage`), found by bisection: a solver's tolerance, or the
        shifted plan served after a failed solve, must not take the robot nearer an obstacle.
        Braking itself keeps them (they were moved back to where it takes the robot)."""
        if not len(self._hard[1]) or self._keeps(s, u, _SAFE_TOLERANCE):
            return u
        if not self._keeps(s, brake, _SAFE_TOLERANCE):
            return brake
        lo, hi = 0.0, 1.0  # the share of u: lo keeps the cuts, hi does not
        for _ in range(_SAFE_STEPS):
            mid = 0.5 * (lo + hi)
            if self._keeps(s, brake + mid * (u - brake), 0.0):
                lo = mid
            else:
                hi = mid
        return np.asarray(brake + lo * (u - brake))

    def _keeps(self, s: Array, u: Array, tolerance: float) -> bool:
        x1 = self.model.step(s, u, self.config.step)[:2]
        normal, offset = self._hard
        return bool((normal @ x1 >= offset - tolerance).all())

    # ------------------------------------------------------------------------------------------
    def _attempt(self, s: Array, t: float, obs: ObstacleSet, ref_s: Array, ref_u: Array) -> Attempt:
        """Linearise, fill the QP's values and solve it (see :meth:`RecedingHorizon.step`)."""
        lay = self.layout
        follows = self._follows(t)
        ref_s = self._detoured(s, ref_s, obs)
        self._nominal(s, ref_s, ref_u, follows)
        self._fill_dynamics(s, ref_s, ref_u)
        self._fill_obstacles(obs, s, t)
        self._fill_cost(ref_s, ref_u)
        lay.a_data(out=self._a_data)
        res, d, ready = self._solve(follows)
        plan, max_slack = None, 0.0
        if d is not None:
            z = self._zbar + d
            states, inputs, slacks = lay.split(z)
            plan = (states, inputs)  # views of z, which is new at every step
            self._d = d
            y_ok = res.y is not None and res.y.shape == (lay.m,) and np.isfinite(res.y).all()
            self._y = res.y if y_ok else None
            max_slack = float(slacks.max(initial=0.0))
        return Attempt(
            res.status, plan, ready, res.solve_time_s, res.iterations, max_slack, res.error
        )

    def _solve(self, follows: bool) -> tuple[QPResult, Array | None, float]:
        """Solve the filled QP for the deviation ``d`` from the nominal ``zbar``.

        The solver sees ``z = zbar + d`` with d as unknown: the values it works with are then
        deviations (centimetres, not the tens of metres of a position), which keeps its
        tolerances meaningful and first-order solvers well scaled.

        The warm start is the previous step's deviation and duals, as they were, not shifted by
        a stage. The nominal already is the previous plan shifted by one stage, so the shift is
        taken care of; what is left to guess is the correction the new QP makes to its nominal,
        and that correction (the plant against the Euler model, the Jacobians' speed floor, the
        cuts that push the plan off its nominal) changes little from one step to the next. A
        primal-dual pair taken from one QP also stays consistent with itself, which shifted
        duals against a shifted primal are not. Against the shifted warm start this took OSQP
        from hundreds of iterations a step to a handful (see :doc:`/concepts/qp`). The cut rows'
        duals are the exception (:meth:`_warm_duals`).

        Returns its result, the deviation d if usable (else None), and the time the QP was ready.
        """
        lay, cond = self.layout, self.condenser
        zbar = self._zbar
        np.add(self._q, lay.P @ zbar, out=self._q_dev)
        shift = self._A_now @ zbar
        np.subtract(self._l, shift, out=self._l_dev)
        np.subtract(self._u, shift, out=self._u_dev)
        q, l, u = self._q_dev, self._l_dev, self._u_dev
        d0, y0 = (self._d, self._warm_duals(self._y)) if follows else (None, None)
        if cond is None:
            problem = self._problem
            problem.x0, problem.y0 = d0, y0
            ready = time.perf_counter()
            res = self.backend.solve(problem)
            x = res.x
        else:
            P_c, q_c, A_c, l_c, u_c = cond.condense(q, self._a_data, l, u)
            w0 = None if d0 is None else d0[lay.n_states :]
            y_in = None if y0 is None else y0[cond.in_rows]
            ready = time.perf_counter()
            res = self.backend.solve(Problem(q_c, A_c, l_c, u_c, w0, y_in, P_c))
            ok = res.x is not None and res.x.shape == (cond.nw,)
            x = cond.expand(res.x) if ok and res.x is not None else None
            if res.y is not None and res.y.shape == (cond.in_rows.size,):
                y = np.zeros(lay.m)
                y[cond.in_rows] = res.y
                res.y = y
            else:
                res.y = None
        limit = self.config.time_limit
        if limit is not None and res.wall_time_s > limit:
            res.status = FAILED  # too late to act on, however good
        usable = (
            res.status in (SOLVED, INACCURATE)
            and x is not None
            and x.shape == (lay.n,)
            and bool(np.isfinite(x).all())
        )
        return res, (x if usable else None), ready

    def _warm_duals(self, y: Array | None) -> Array | None:
        """The previous duals ``y`` with each cut's dual moved to where its obstacle is now.

        A wall the plan presses against binds one stage earlier at each step (the nominal is
        the previous plan shifted), and in whichever slot its obstacle now holds: left where it
        was, its multiplier (hundreds, on a wall) would press on another obstacle, or on none,
        and OSQP spends tens of iterations moving it. So the dual of a box's or a polygon's cut
        goes to the slot of the same obstacle one stage earlier (at the last stage, the same
        stage), and to none where that obstacle is no longer kept. A disc's cut is not taken at
        the nominal's nearest point (it is turned to the tangent through the robot, or taken
        where a moving disc will be), so it does not move down the horizon with the plan, and
        its dual stays in its row: moved too, they had raised the 90th percentile of OSQP's
        iterations on ``clutter`` from 30 to 90. On three generated building maps this took
        OSQP's mean iterations per step from 37 to 29 and the 90th percentile from 90 to 40
        (docs/benchmarks/maps.md). Only for a backend that asks for it (``follows_cuts``).
        """
        ids, prev = self._slot_ids, self._prev_ids
        if not self.backend.follows_cuts or y is None:
            return y
        lay = self.layout
        old = y[lay.r_obs].reshape(ids.shape)
        # No cut bound: nothing to move. (ADMM leaves round-off, 1e-22, on free rows; a binding
        # cut's multiplier is 1 or more.)
        if float(np.abs(old).max(initial=0.0)) <= 1e-6:
            return y
        now, before = self._ids_from, self._prev_from
        if now is None or before is None or not now.numbered_like(before):
            return y  # numbered in another set: the same number, another obstacle
        y = y.copy()
        later = self._later  # stage k takes what stage k + 1 had (the last stage, its own)
        same = prev[later][:, None, :] == ids[:, :, None]  # (N, M now, M before)
        moves = ids >= len(now.circles)  # a box or a polygon: columns after the discs
        same &= moves[:, :, None]
        moved = np.matmul(same, old[later][:, :, None])[..., 0]
        y[lay.r_obs] = np.where(moves, moved, old).ravel()
        return y

    # Steps of one control step ------------------------------------------------------------------
    def _nominal(self, s: Array, ref_s: Array, ref_u: Array, follows: bool) -> None:
        """Fill the linearisation trajectory: the shifted previous plan, or the reference."""
        bar_s, bar_u = self._bar_s, self._bar_u
        if self.config.linearize == "reference" or not follows:
            bar_s[:] = ref_s
            bar_u[:] = ref_u
            return
        assert self._plan is not None
        prev_s, prev_u = self._plan
        bar_s[:-1] = prev_s[1:]
        bar_s[-1] = ref_s[-1]
        bar_s[0] = s
        bar_u[:-1] = prev_u[1:]
        bar_u[-1] = ref_u[-1]

    def _fill_dynamics(self, s: Array, ref_s: Array, ref_u: Array) -> None:
        cfg, lay = self.config, self.layout
        dt = cfg.step
        # Around v = 0 the heading has no effect on position and the model loses steering. Floor
        # |v| at the speed the reference, or the distance still to cover, asks for.
        catch_up = math.hypot(s[0] - ref_s[0, 0], s[1] - ref_s[0, 1]) / (cfg.horizon * dt)
        ref_v = self.model.velocities(ref_s[:-1], ref_u)[:, 0]
        floor = np.minimum(cfg.jacobian_min_speed, np.maximum(np.abs(ref_v), catch_up))
        rhs = self._l[lay.r_dyn].reshape(-1, lay.nx)
        self.model.linearise(self._bar_s[:-1], self._bar_u, dt, floor, lay.jac_A, lay.jac_B, rhs)
        lay.store_jacobians()
        self._u[lay.r_dyn] = self._l[lay.r_dyn]
        self._l[lay.r_init] = s
        self._u[lay.r_init] = s

    def _fill_obstacles(self, obs: ObstacleSet, s: Array, t: float) -> None:
        """The cut slots: at stage 1 hard cuts at the robot's own position, then at every later
        stage the moving discs' cuts at their predicted positions and the lines of the stage's
        convex region for the static obstacles (:mod:`linmpc.obstacles.regions`), nearest first.
        """
        cfg, lay = self.config, self.layout
        if cfg.obstacle_slots == 0:
            return
        M = cfg.obstacle_slots
        vals, lo, ids = lay.obs_values, self._l_obs, self._prev_ids
        # The slots' obstacles of the step before are kept, to move their duals (_warm_duals).
        self._prev_ids, self._slot_ids = self._slot_ids, ids
        self._prev_from, self._ids_from = self._ids_from, obs
        normal = np.zeros((cfg.horizon, M, 2))
        offset = np.full((cfg.horizon, M), -np.inf)
        ids.fill(-1)
        points = self._bar_s[1:, :2]  # the pose leads every model's state
        times = t + self._times
        static, moving, moving_cols = self._layers.split(obs)
        free = np.full(cfg.horizon, M)
        inflation = cfg.robot_radius + cfg.obstacle_margin
        near = moving.near(points, times, cfg.reach)
        if len(near):
            n_m, b_m, c_m, src = near.nearest_cuts(
                points,
                self._bar_s[1:, 2],
                times,
                s[:2],
                inflation,
                M,
                cfg.arena,
                turn=cfg.turn_cuts,
            )
            k = n_m.shape[1]
            reach = c_m < cfg.reach
            normal[:, :k] = n_m * reach[..., None]
            offset[:, :k] = np.where(reach, b_m, -np.inf)
            ids[:, :k] = np.where(reach, moving_cols[src], -1)
            free -= reach.sum(axis=1)
        self._escape(static, s, t, inflation, free, normal, offset, ids)
        lo_box, hi_box = self._box_lo, self._box_hi
        if len(static):
            corridor = self._layers.corridor(self._in_use, static, inflation, cfg.arena)
            window = self._window
            stages = corridor.assign(points, corridor.locate(s[:2], window), window)
            self._fill_regions(corridor, stages, points, free, normal, offset, ids)
            box = corridor.boxes[stages]
            lo_box[:, 0] = np.maximum(self._arena_lo[:, 0], box[:, 0])
            hi_box[:, 1] = np.minimum(self._arena_hi[:, 1], box[:, 2])
            lo_box[:, 2] = np.maximum(self._arena_lo[:, 2], box[:, 1])
            hi_box[:, 3] = np.minimum(self._arena_hi[:, 3], box[:, 3])
        else:
            lo_box[:], hi_box[:] = self._arena_lo, self._arena_hi
        self._l[lay.r_pbox] = lo_box.ravel()
        self._u[lay.r_pbox] = hi_box.ravel()
        self._first_stage(
            obs, s, t, cfg.robot_radius + 0.5 * cfg.obstacle_margin, normal, offset, ids
        )
        used = np.isfinite(offset)
        vals[..., :2] = normal * used[..., None]
        lo[:] = np.where(used, offset, self._empty_bound)
        if self._steady:
            vals[..., 2] = used
        ids[~used] = -1

    def _escape(
        self,
        static: ObstacleSet,
        s: Array,
        t: float,
        inflation: float,
        free: IntArray,
        normal: Array,
        offset: Array,
        ids: IntArray,
    ) -> None:
        """A robot that overlaps a static obstacle backs out the shortest way: every later
        stage gets the tangent of that obstacle grown by ``inflation`` at its point nearest to
        the robot, ahead of the region lines (which pass beside it, or behind it, and say
        nothing of the way out). Only an overlap counts: a robot within its margin of a wall
        keeps the region's lines, which let it round the wall's end."""
        radius = self.config.robot_radius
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
            ids[rows, slot[ok]] = _LINE_IDS - 1 - int(near.source[col])
            free[rows] -= 1

    def _fill_regions(
        self,
        corridor: Corridor,
        stages: IntArray,
        points: Array,
        free: IntArray,
        normal: Array,
        offset: Array,
        ids: IntArray,
    ) -> None:
        """Fill each stage's free slots with the lines of its region its point is nearest to."""
        M = normal.shape[1]
        n_r = corridor.normals[stages]  # (N, K, 2)
        b_r = corridor.offsets[stages]
        margin = np.einsum("nkd,nd->nk", n_r, points) - b_r  # inf for no line
        order = np.argsort(margin, axis=1)[:, :M]
        rows = np.arange(len(stages))[:, None]
        slot = np.arange(M)[None, :]
        start = M - free  # the moving discs' cuts come first
        take = slot - start[:, None]
        ok = (take >= 0) & (take < order.shape[1])
        pick = order[rows, np.clip(take, 0, order.shape[1] - 1)]
        ok &= np.isfinite(b_r[rows, pick])
        normal[ok] = n_r[rows, pick][ok]
        offset[ok] = b_r[rows, pick][ok]
        # A line's number: its piece and place, after every obstacle's column (see _warm_duals).
        line = _LINE_IDS + stages[:, None] * n_r.shape[1] + pick
        ids[ok] = line[ok]

    def _first_stage(
        self,
        obs: ObstacleSet,
        s: Array,
        t: float,
        radius: float,
        normal: Array,
        offset: Array,
        ids: IntArray,
    ) -> None:
        """Stage 1, the one about to be executed, gets hard cuts against the obstacles nearest
        to the robot's own position (kept by :meth:`_safe`): the tangents of the obstacles
        grown by the robot's ``radius`` (the margin is the later stages' to keep), brought
        nearer the robot so that a step covers at most ``1 / c`` of its gap to each.

        A robot that brakes at ``a`` needs ``v^2 / (2 a)`` to stop; below ``v_max`` that is at
        most ``v v_max / (2 a)``, linear in the step ``v dt`` towards the obstacle. Asking the
        gap left after the step to hold that gives ``c = 1 + v_max / (2 a dt)``: the robot can
        always stop before the grown obstacle, whatever the slack of the later stages gives way
        to. Where braking as hard as the limits allow would still go nearer (a robot already
        too fast, or inside), the cut is moved back to where braking takes it, so the QP stays
        feasible. Tangential motion is not slowed at all.
        """
        cfg = self.config
        M = normal.shape[1]
        normal[0], offset[0], ids[0] = 0.0, -np.inf, -1
        self._hard = (normal[0, :0], offset[0, :0])
        when = np.array([t + cfg.step])
        near = obs.near(s[None, :2], when, cfg.v_max * cfg.step + radius + 1.0)
        if not len(near):
            return
        surface, n, clear = near.nearest(s[None, :2], when)
        k = min(M, clear.shape[1])
        cols = np.argsort(clear[0])[:k]
        n0, o0 = n[0, cols], surface[0, cols]
        model = self.model
        u_brake = model.clip(
            s, model.brake(s, cfg.step), self._u_prev, cfg.step, cfg.v_max, cfg.w_max
        )
        x1 = model.step(s, u_brake, cfg.step)[:2]
        grown = np.einsum("kd,kd->k", n0, o0) + radius
        here = n0 @ s[:2]
        gap = grown - here  # negative outside the grown obstacle
        # Braking's own step is met exactly; the solver's tolerance is the only room it needs.
        hard = np.minimum(here + gap / self._stop_factor, n0 @ x1)
        self._hard = (n0, hard)
        # The bound holds them hard where the QP's stage 1 is the model's own step from the
        # measured state (a nominal that starts there); else it could make the QP infeasible,
        # and _safe keeps the cuts on its own.
        exact = bool(np.array_equal(self._bar_s[0], s))
        self._stage1_slacks[:] = _STAGE1_AIM if exact else np.inf
        normal[0, :k] = n0
        # The QP's own stage-1 rows are soft, and aim a little further out than the hard cuts,
        # so that the input it gives keeps them, rather than be cut back by _safe.
        offset[0, :k] = hard + _STAGE1_AIM
        ids[0, :k] = near.source[cols]

    def _fill_cost(self, ref_s: Array, ref_u: Array) -> None:
        lay = self.layout
        q = self._q
        q[: lay.n_states] = (-2.0 * self._q_state * ref_s).ravel()
        qu = -2.0 * self._r_input * ref_u
        qu[0] -= 2.0 * self._s_rate * self._u_prev
        q[lay.u_start : lay.s_start] = qu.ravel()
        if self._rate is not None:  # u_0 within the rate limit of the input applied last
            first = slice(lay.r_rate.start, lay.r_rate.start + lay.nu)
            self._l[first] = self._u_prev - self._rate
            self._u[first] = self._u_prev + self._rate

    def _set_box(self) -> None:
        """Arena rows: the box is soft (a penalty) so the QP stays feasible when linearisation
        error or a disturbance puts a predicted stage outside it. With static obstacles about,
        each stage's box is the arena's within its region's local box (:meth:`_fill_obstacles`).
        """
        cfg, lay = self.config, self.layout
        lo = np.full((cfg.horizon, 4), -np.inf)
        hi = np.full((cfg.horizon, 4), np.inf)
        if cfg.arena is not None:
            r = cfg.robot_radius
            xmin, ymin, xmax, ymax = (float(v) for v in cfg.arena)
            lo[:, 0], hi[:, 1], lo[:, 2], hi[:, 3] = xmin + r, xmax - r, ymin + r, ymax - r
        self._arena_lo, self._arena_hi = lo, hi
        self._box_lo, self._box_hi = lo.copy(), hi.copy()
        self._l[lay.r_pbox] = lo.ravel()
        self._u[lay.r_pbox] = hi.ravel()
        # Stage 1's cut slacks, bounded by the aim at a step whose stage 1 the QP predicts
        # exactly (see _first_stage).
        self._stage1_slacks = self._u[lay.r_sbox].reshape(cfg.horizon, cfg.obstacle_slots + 1)[
            0, : cfg.obstacle_slots
        ]


def _backend_options(cfg: MPCConfig) -> dict[str, Any]:
    """The solver settings of ``cfg``, with its time limit for a solver that can keep one."""
    options = dict(cfg.solver_options)
    if cfg.time_limit is not None:
        options.setdefault("time_limit", cfg.time_limit)
    return options
