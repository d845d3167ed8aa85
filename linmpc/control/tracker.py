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

from linmpc import defaults
from linmpc.compiled import kernels
from linmpc.constraints import rows as cut_rows
from linmpc.constraints.slots import CutSlots
from linmpc.control.config import MPCConfig, with_overrides
from linmpc.control.controller import Attempt
from linmpc.control.receding import Planned, RecedingHorizon, planned
from linmpc.errors import ConfigError
from linmpc.obstacles import ObstacleSet
from linmpc.qp import assemble
from linmpc.qp.condensed import Condenser
from linmpc.qp.layout import SparseLayout, stage_scale
from linmpc.reference.progress import Window
from linmpc.reference.timed import Reference
from linmpc.solvers import make_backend
from linmpc.solvers.base import FAILED, INACCURATE, SOLVED, Problem, QPResult

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

HELD_STEPS = 5
"""Steps in a row at rest, with the progress reference asking to move, after which the tracker
linearises around the path's window rather than the last plan (see ``LTVTracker._nominal``)."""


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
    """Linear time-varying MPC that tracks a :class:`~linmpc.reference.timed.Reference`.

    Parameters
    ----------
    reference : Reference or Plan
        What to track; its dt is the controller's (a ``dt`` given in the config must equal it).
        A plan (:func:`linmpc.plan_path`, :func:`linmpc.plan`) gives its reference and the
        settings of its robot, arena, goal tolerance and ``[mpc]`` table, unless ``config`` is
        given.
    config : MPCConfig, optional
        Settings; defaults to the plan's, or to ``MPCConfig()`` beside a bare reference.
    compiled : bool, optional
        Whether the step runs its compiled kernels (:mod:`linmpc.compiled.kernels`, the ``fast``
        extra), loaded now if need be, so that no step pays for it. By default they are used
        when numba is installed and ``LINMPC_JIT`` is not ``0``; False keeps the numpy code,
        which gives the same QP to the last bit; True refuses to build without them.
    **overrides
        Fields of :class:`MPCConfig` to change, e.g. ``solver="piqp"`` or ``horizon=40``.

    Examples
    --------
    >>> tracker = LTVTracker(reference, solver="osqp")          # doctest: +SKIP
    >>> u, record = tracker.step(state, t, obstacles)            # doctest: +SKIP
    """

    kind = "ltv"

    def __init__(
        self,
        reference: Reference | Planned,
        config: MPCConfig | None = None,
        /,
        *,
        compiled: bool | None = None,
        **overrides: Any,
    ) -> None:
        reference, config = planned(reference, config)
        super().__init__(reference, with_overrides(config, overrides, "tracker"))
        cfg = self.config  # its dt is the reference's when it gave none
        N, M = cfg.horizon, cfg.obstacle_slots
        model = self.model
        self.layout = lay = SparseLayout(
            N,
            M,
            cfg.weights(),
            cfg.step,
            model,
            v_max=cfg.v_max,
            w_max=cfg.w_max,
            progress=cfg.progress_weights,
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
        self._q_factor = -2.0 * np.vstack([np.tile(w.state, (N, 1)), w.terminal])
        self._r_factor = -2.0 * w.input
        self._s_rate = w.rate
        self._q = np.zeros(lay.n)
        self._q[lay.s_start : lay.p_start] = w.slack_l1 * np.repeat(
            stage_scale(N, w.first_stage), M + 1
        )
        self._lower = np.zeros(lay.m)
        self._upper = np.zeros(lay.m)
        self._a_data = np.empty(lay.A.nnz)
        # The nominal trajectory lives in zbar; bar_s and bar_u are views of it.
        self._zbar = np.zeros(lay.n)
        self._bar_s, self._bar_u, _ = lay.split(self._zbar)
        # The QP in deviations d = z - zbar: its linear cost and row bounds.
        self._q_dev = np.empty(lay.n)
        self._l_dev = np.empty(lay.m)
        self._u_dev = np.empty(lay.m)
        self._problem = Problem(self._q_dev, self._a_data, self._l_dev, self._u_dev)
        self._fixed_rows()
        self._l_obs = self._lower[lay.r_obs].reshape(N, M)  # a view: the cuts' lower bounds
        # Each step's cuts, slot by slot, before they are written into the QP's values; the
        # arena rows are soft (a penalty), so that the QP stays feasible when linearisation
        # error or a disturbance puts a predicted stage outside the box.
        self.slots = CutSlots(
            cfg,
            cut_rows.Limits.of(model, cfg.step, cfg.v_max, cfg.w_max),
            self._lower[lay.r_pbox].reshape(N, 4),
            self._upper[lay.r_pbox].reshape(N, 4),
            self._upper[lay.r_sbox].reshape(N, M + 1)[0, :M],
        )
        self._bind_kernels(compiled)
        self.reset()

    def _fixed_rows(self) -> None:
        """The row bounds no step changes: the input box, the model's state rows and input-rate
        limits, the slacks' signs, the empty cut slots and the path speed's bounds."""
        cfg, lay, model = self.config, self.layout, self.model
        N = cfg.horizon
        lim = np.tile(model.input_bounds(cfg.v_max, cfg.w_max), N)
        self._lower[lay.r_ubox], self._upper[lay.r_ubox] = -lim, lim
        rows = np.tile(lay.row_bounds, N)
        self._lower[lay.r_srow], self._upper[lay.r_srow] = -rows, rows
        self._rate = model.rate_bounds(cfg.step)
        if self._rate is not None:
            rate = np.tile(self._rate, N)
            self._lower[lay.r_rate], self._upper[lay.r_rate] = -rate, rate
        self._lower[lay.r_sbox], self._upper[lay.r_sbox] = 0.0, np.inf
        # OSQP gives each row a step size by whether its bounds are finite, and refactors its
        # system whenever a row changes between free and bounded (a slot filled or emptied).
        # For such a backend an empty slot is the zero row 0 >= -1, which every z meets.
        self._steady = steady = self.backend.steady_rows
        self._empty_bound = -1.0 if steady else -np.inf
        self._emptied = slice(0, 3 if steady else 2)  # what an empty slot zeroes: n (and slack)
        self._lower[lay.r_obs], self._upper[lay.r_obs] = self._empty_bound, np.inf
        if lay.progress is not None:  # the path speed within [0, v_max]
            self._lower[lay.r_pbnd] = np.r_[np.zeros(N), np.full(N, -np.inf)]
            self._upper[lay.r_pbnd.start : lay.r_pbnd.start + N] = cfg.v_max
        lay.obs_values[..., self._emptied] = 0.0

    def _bind_kernels(self, compiled: bool | None) -> None:
        """Take the compiled kernels of the step (loading them now), or the numpy code."""
        lay = self.layout
        kernel = _step_kernels(self.model, compiled)
        self._k_linearise, stages, rows, k_assemble, self._k_progress = kernel[:5]
        self.slots.stages_kernel, self.slots.rows_kernel = stages, rows
        self.guide.progress.kernel = kernel[5]
        slots = self.slots
        cuts = assemble.Cuts(
            slots.normal,
            slots.offset,
            slots.ids,
            self._l_obs,
            self._empty_bound,
            self._steady,
        )
        dev = assemble.Deviations(
            self._zbar,
            self._q,
            self._lower,
            self._upper,
            self._q_dev,
            self._l_dev,
            self._u_dev,
            np.empty(lay.m),
        )
        self._assemble = assemble.Assembler(lay, cuts, dev, self._a_data, k_assemble)

    @property
    def compiled(self) -> bool:
        """Whether the step runs compiled kernels (see the ``compiled`` parameter)."""
        return self._assemble.kernel is not None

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
        self._held = 0  # steps held at rest (see _nominal)

    def _on_failure(self) -> None:
        self._d = None
        self._y = None

    # ------------------------------------------------------------------------------------------
    def _attempt(self, s: Array, t: float, obs: ObstacleSet, ref_s: Array, ref_u: Array) -> Attempt:
        """Linearise, fill the QP's values and solve it (see :meth:`RecedingHorizon.step`)."""
        lay = self.layout
        follows = self.follows(t)
        along = self.guide.along
        self._held = held_steps(self._held, self.at_rest(s, self.applied), along)
        self._nominal(s, ref_s, ref_u, follows)
        self._fill_dynamics(s, ref_s, ref_u)
        self._fill_obstacles(obs, s, t)
        self._fill_cost(ref_s, ref_u)
        if along is not None and lay.progress is not None:
            self._fill_progress(along)
        self._assemble()
        warm = follows and self._d is not None  # what _solve starts from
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
            if lay.progress is not None:
                self.guide.progress.adopt(z[lay.c_theta])
        return Attempt(
            res.status,
            plan,
            ready,
            res.solve_time_s,
            res.iterations,
            max_slack,
            res.error,
            warm_started=warm,
            hard=self.slots.hard,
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
        """The previous duals ``y`` with each cut's dual moved to where its obstacle is now
        (:meth:`linmpc.constraints.slots.CutSlots.moved`), for a backend that asks for it
        (``follows_cuts``)."""
        if not self.backend.follows_cuts or y is None:
            return y
        return self.slots.moved(y, self.layout.r_obs)

    # Steps of one control step ------------------------------------------------------------------
    def _nominal(self, s: Array, ref_s: Array, ref_u: Array, follows: bool) -> None:
        """Fill the linearisation trajectory: the shifted previous plan, or the reference."""
        bar_s, bar_u = self._bar_s, self._bar_u
        # A robot held at rest while the path would have it move (a plan that starts with
        # standing and moves only later, at every step: corridor's entrance with the progress
        # reference, for good) is linearised around the path's window instead, which the last
        # plan's progress already places where it waits.
        stuck = self._held >= HELD_STEPS
        if self.config.linearize == "reference" or stuck or not follows:
            bar_s[:] = ref_s
            bar_u[:] = ref_u
            if stuck:  # from where it stands: stage 1's hard cuts then hold in the QP
                bar_s[0] = s
            return
        plan = self.plan
        assert plan is not None
        prev_s, prev_u = plan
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
        rhs = self._lower[lay.r_dyn].reshape(-1, lay.nx)
        linearise = self._k_linearise or self.model.linearise
        linearise(self._bar_s[:-1], self._bar_u, dt, floor, lay.jac_A, lay.jac_B, rhs)
        self._upper[lay.r_dyn] = self._lower[lay.r_dyn]
        self._lower[lay.r_init] = s
        self._upper[lay.r_init] = s

    def _fill_obstacles(self, obs: ObstacleSet, s: Array, t: float) -> None:
        """The cut slots of this step (:meth:`linmpc.constraints.slots.CutSlots.fill`)."""
        if self.config.obstacle_slots:
            guide = self.guide
            self.slots.fill(obs, guide.layers, guide.in_use, s, t, self._bar_s, self.applied)

    def _fill_cost(self, ref_s: Array, ref_u: Array) -> None:
        lay = self.layout
        q = self._q
        np.multiply(self._q_factor, ref_s, out=q[: lay.n_states].reshape(ref_s.shape))
        qu = q[lay.u_start : lay.s_start].reshape(ref_u.shape)  # -2 Q ref and -2 R ref, in q
        np.multiply(self._r_factor, ref_u, out=qu)
        qu[0] -= 2.0 * self._s_rate * self.applied
        if self._rate is not None:  # u_0 within the rate limit of the input applied last
            first = slice(lay.r_rate.start, lay.r_rate.start + lay.nu)
            self._lower[first] = self.applied - self._rate
            self._upper[first] = self.applied + self._rate

    def _fill_progress(self, window: Window) -> None:
        """The progress block of this step (:meth:`SparseLayout.fill_progress`)."""
        self.layout.fill_progress(
            window.theta,
            window.points[1:],
            window.tangents[1:],
            window.target,
            window.length,
            self._bar_s,
            (self._lower, self._upper, self._q, self._zbar),
            self._k_progress,
        )


def held_steps(held: int, standing: bool, window: Window | None) -> int:
    """The steps in a row at which the robot stood while the progress reference's path speed
    target asked it to move (0 with the time reference, which has no ``window``; see
    ``LTVTracker._nominal``).

    Parameters
    ----------
    held : int
        The count before this step.
    standing : bool
        Whether the robot is at rest (:meth:`~linmpc.control.receding.RecedingHorizon.at_rest`).
    window : Window or None
        This step's window of the path (its ``target`` in m/s); None with the time reference.
    """
    asked = window is not None and float(window.target[0]) > 2.0 * defaults.REST_SPEED
    return held + 1 if standing and asked else 0


def _step_kernels(model: Any, compiled: bool | None) -> tuple[Any, ...]:
    """The compiled linearisation of ``model``, piece finder, region rows, assembly, progress
    rows and progress window (:mod:`linmpc.compiled.kernels`, loaded now), or six None for the numpy
    code (see :class:`LTVTracker`'s ``compiled``)."""
    if compiled is not False:
        kernels.load()
    if compiled is False or not kernels.enabled():
        if compiled:
            raise ConfigError(
                "compiled=True needs numba (pip install 'linmpc[fast]') and LINMPC_JIT unset or 1"
            )
        return (None,) * 6
    names = ("stages", "region_rows", "assemble", "progress_rows", "progress_window")
    return (kernels.model_kernel(model), *(kernels.get(name) for name in names))


def _backend_options(cfg: MPCConfig) -> dict[str, Any]:
    """The solver settings of ``cfg``, with its time limit for a solver that can keep one."""
    options = dict(cfg.solver_options)
    if cfg.time_limit is not None:
        options.setdefault("time_limit", cfg.time_limit)
    return options
