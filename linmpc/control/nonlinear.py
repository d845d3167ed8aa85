"""The paper's method: a nonlinear MPC solved by CasADi's ``nlpsol`` with Ipopt (extra
``nonlinear``). Kept as the reference the LTV tracker is measured against.

Multiple shooting on the robot model's Euler step (the paper's unicycle by default), the same cost
as the LTV tracker (Q, R, the energy term, the input-rate term and the terminal cost), the same
input, state-row, input-rate and arena bounds, and the paper's
obstacle constraint ``sqrt((x - xo)^2 + (y - yo)^2) >= r + r0`` (plus the tracker's margin), for
the nearest ``obstacle_slots`` discs at every stage. Boxes and polygons, which the paper does not
have, get each kind's smooth distance (:meth:`linmpc.obstacles.Obstacle.casadi_distance`), for the
nearest ``obstacle_slots`` of each kind. Everything symbolic is built once, at construction (and
again when a kind first comes into reach); a step only passes parameters and a warm start.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linmpc.constraints.cuts import growth_of, prediction_growth
from linmpc.control.config import MPCConfig, with_overrides
from linmpc.control.controller import Attempt
from linmpc.control.receding import Planned, RecedingHorizon, planned
from linmpc.errors import MissingDependency, install_line
from linmpc.obstacles import Box, Circle, ObstacleSet
from linmpc.obstacles.circle import Discs
from linmpc.obstacles.points import Clouds, spread
from linmpc.reference.timed import Reference
from linmpc.solvers.base import FAILED, INACCURATE, INFEASIBLE, SOLVED, describe

Array = NDArray[np.float64]

IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.max_iter": 200,
    "ipopt.tol": 1e-6,
    "ipopt.warm_start_init_point": "yes",
    # Started from the previous solution, the barrier need not start far from the boundary:
    # a small fixed barrier and tight bound pushes keep the warm start where it is, in half the
    # iterations and with the same closed-loop results (docs/benchmarks/tuning.md).
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-3,
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
}
"""Ipopt settings used unless overridden through ``solver_options``."""

_STATUS = {
    "Solve_Succeeded": SOLVED,
    "Solved_To_Acceptable_Level": INACCURATE,
    "Maximum_Iterations_Exceeded": INACCURATE,
    "Infeasible_Problem_Detected": INFEASIBLE,
}


@contextlib.contextmanager
def _interrupt_after() -> Iterator[None]:
    """Hold a Ctrl-C (SIGINT) that arrives during the block until it ends, then raise it.

    CasADi checks for signals while Ipopt iterates and turns a KeyboardInterrupt into a failed
    solve, so a run would go on, braking and shifting, and exit 0. Held here, the solve ends
    as it would have, and the interrupt then reaches the caller as Python's own does (or the
    handler installed before). Only the main thread receives signals; elsewhere (a Dask
    worker's thread) the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[Any] = []
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
    if held:
        if callable(before):
            before(signal.SIGINT, held[0])
        elif before != signal.SIG_IGN:
            raise KeyboardInterrupt


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:
        raise MissingDependency(
            "the nonlinear MPC needs CasADi: " + install_line("casadi", "nonlinear")
        ) from exc
    return casadi


class NMPC(RecedingHorizon):
    """Nonlinear MPC with CasADi/Ipopt, with the step interface of :class:`LTVTracker`.

    Parameters
    ----------
    reference : Reference or Plan
        What to track; its dt is the controller's (a ``dt`` given in the config must equal it).
        A plan (:func:`linmpc.plan_path`, :func:`linmpc.plan`) gives its reference and the
        settings of its robot, arena, goal tolerance and ``[mpc]`` table, unless ``config`` is
        given.
    config : MPCConfig, optional
        The same settings as the LTV tracker's (``linearize``, ``formulation`` and ``solver`` do
        not apply; ``solver_options`` are Ipopt/nlpsol options).
    boxes : bool
        Build the NLP with box constraints from the start, for obstacles known to include
        boxes (walls, map cells). Without them it starts with discs only and adds the
        constraints of another kind (boxes, polygons), once, at the first step that has one in
        reach.
    **overrides
        Fields of :class:`MPCConfig` to change.
    """

    kind = "nmpc"
    solver_name = "ipopt"

    def __init__(
        self,
        reference: Reference | Planned,
        config: MPCConfig | None = None,
        /,
        *,
        boxes: bool = False,
        **overrides: Any,
    ) -> None:
        ca = _casadi()
        reference, config = planned(reference, config)
        super().__init__(reference, with_overrides(config, overrides, "NMPC"))
        self._ca = ca
        cfg = self.config
        lead = cfg.step * np.arange(1, cfg.horizon + 1)  # each stage's seconds from now
        self._grow = prediction_growth(lead, cfg.prediction_growth, cfg.prediction_growth_max)
        self._sizes: dict[Any, int] = {Circle: Circle.nlp_size}
        if boxes:
            self._sizes[Box] = Box.nlp_size
        self._build(self._sizes)
        self.reset()

    def _build(self, sizes: dict[Any, int]) -> None:
        """Build the NLP with ``obstacle_slots`` slots per stage for each obstacle kind in
        ``sizes`` (kind -> parameters per slot). With discs only it is the paper's problem; box
        distances cost about half as much again per step (docs/benchmarks/realtime.md)."""
        ca, cfg, model = self._ca, self.config, self.model
        N, M, dt = cfg.horizon, cfg.obstacle_slots, cfg.step
        nx, nu = model.nx, model.nu
        w = cfg.weights()
        X = ca.SX.sym("X", nx, N + 1)
        U = ca.SX.sym("U", nu, N)
        R_s = ca.SX.sym("ref_s", nx, N + 1)
        R_u = ca.SX.sym("ref_u", nu, N)
        s0 = ca.SX.sym("s0", nx)
        u_prev = ca.SX.sym("u_prev", nu)
        # Per kind, per stage and slot: the obstacle's parameters (Obstacle.nlp_params).
        O = {kind: ca.SX.sym(kind.__name__, size, N * M) for kind, size in sizes.items()}
        Q, Pt = ca.diag(ca.DM(w.state)), ca.diag(ca.DM(w.terminal))
        R, S = ca.diag(ca.DM(w.input)), ca.diag(ca.DM(w.rate))
        Ex, Eu = ca.DM(w.energy_state), ca.DM(w.energy_input)
        C, h = model.state_rows(cfg.v_max, cfg.w_max)
        rate = model.rate_bounds(dt)
        J = 0
        g = [X[:, 0] - s0]
        for k in range(N):
            e = X[:, k] - R_s[:, k]
            du = U[:, k] - R_u[:, k]
            dr = U[:, k] - (u_prev if k == 0 else U[:, k - 1])
            energy = ca.dot(Ex, X[:, k] ** 2) + ca.dot(Eu, U[:, k] ** 2)
            J += e.T @ Q @ e + du.T @ R @ du + energy + dr.T @ S @ dr
            g.append(X[:, k + 1] - model.casadi_step(ca, X[:, k], U[:, k], dt))
        e = X[:, N] - R_s[:, N]
        J += e.T @ Pt @ e
        progress, g_progress = self._progress_terms(X)
        J += progress
        g += g_progress
        limits = []  # the model's state rows and input-rate limits: |expr| <= bound
        for k in range(1, N + 1):
            limits += [(ca.mtimes(ca.DM(C), X[:, k]), h)] if len(h) else []
        if rate is not None:
            for k in range(N):
                limits.append((U[:, k] - (u_prev if k == 0 else U[:, k - 1]), rate))
        inflation = cfg.robot_radius + cfg.obstacle_margin
        for kind, params in O.items():
            for k in range(1, N + 1):
                for j in range(M):
                    o = params[:, (k - 1) * M + j]
                    g.append(kind.casadi_distance(ca, X[0, k], X[1, k], o, inflation))
        g += [expr for expr, _ in limits]
        bound = np.concatenate([np.asarray(b, dtype=float) for _, b in limits] or [np.zeros(0)])
        z = ca.vertcat(ca.reshape(X, -1, 1), ca.reshape(U, -1, 1), *self._path_vars)
        p = ca.vertcat(
            ca.reshape(R_s, -1, 1),
            ca.reshape(R_u, -1, 1),
            s0,
            u_prev,
            *(ca.reshape(params, -1, 1) for params in O.values()),
            *self._path_params,
        )
        options = {**IPOPT_OPTIONS, **dict(cfg.solver_options)}
        if cfg.time_limit is not None:
            options.setdefault("ipopt.max_cpu_time", cfg.time_limit)
        self._solver = ca.nlpsol(
            "nmpc", "ipopt", {"x": z, "f": J, "g": ca.vertcat(*g), "p": p}, options
        )
        self._set_bounds(bound, len(sizes))
        self._sizes = dict(sizes)
        self._warm: dict[str, Array] | None = None

    def _set_bounds(self, bound: Array, kinds: int) -> None:
        """The NLP's bounds: its equality rows, ``kinds`` obstacle kinds' distances >= 0, the
        state rows' and input rates' ``bound``, and on the variables the arena (shrunk by the
        robot's radius), the inputs' limits and the path speed's."""
        cfg, model = self.config, self.model
        N, M = cfg.horizon, cfg.obstacle_slots
        nx, nu = model.nx, model.nu
        n_eq = nx * (N + 1) + (N + 1 if cfg.progress else 0)
        n_obs = N * M * kinds
        self._lbg = np.r_[np.zeros(n_eq), np.zeros(n_obs), -bound]
        self._ubg = np.r_[np.zeros(n_eq), np.full(n_obs, np.inf), bound]
        n_path = 2 * N + 1 if cfg.progress else 0
        lbx = np.full((N + 1) * nx + nu * N + n_path, -np.inf)
        ubx = np.full_like(lbx, np.inf)
        if cfg.arena is not None:
            r = cfg.robot_radius
            xmin, ymin, xmax, ymax = (float(a) for a in cfg.arena)
            # Column-major reshape: X is stored stage by stage, the pose first.
            lbx[nx : nx * (N + 1) : nx], ubx[nx : nx * (N + 1) : nx] = xmin + r, xmax - r
            lbx[nx + 1 : nx * (N + 1) : nx], ubx[nx + 1 : nx * (N + 1) : nx] = ymin + r, ymax - r
        nu0 = nx * (N + 1)
        hi = model.input_bounds(cfg.v_max, cfg.w_max)
        n_z = nu0 + nu * N
        lbx[nu0:n_z], ubx[nu0:n_z] = np.tile(-hi, N), np.tile(hi, N)
        if cfg.progress:  # the path speed within [0, v_max]; theta's end bound is per step
            lbx[n_z + N + 1 :], ubx[n_z + N + 1 :] = 0.0, cfg.v_max
        self._n_z = n_z
        self._lbx, self._ubx = lbx, ubx
        self._n_states = nu0

    def _progress_terms(self, X: Any) -> tuple[Any, list[Any]]:
        """With the progress reference, the path parameter ``theta`` (N + 1) and its speed
        ``nu`` (N) as variables, and their cost and rows: the same contouring and lag errors
        and path speed's shortfall as the LTV tracker's, on the path's lines at each stage's
        nominal progress (parameters). Without it, nothing."""
        ca, cfg = self._ca, self.config
        self._path_vars: list[Any] = []
        self._path_params: list[Any] = []
        weights = cfg.progress_weights
        if weights is None:
            return 0, []
        N, dt = cfg.horizon, cfg.step
        TH = ca.SX.sym("theta", N + 1)
        NU = ca.SX.sym("nu", N)
        # Per stage 1..N: the path's point (2), unit tangent (2) and nominal progress (1);
        # per stage 0..N-1 the path speed's target; the robot's progress.
        line = ca.SX.sym("line", 5, N)
        target = ca.SX.sym("target", N)
        theta0 = ca.SX.sym("theta0")
        J = 0
        for k in range(1, N + 1):
            point, tangent, bar = line[0:2, k - 1], line[2:4, k - 1], line[4, k - 1]
            off = X[0:2, k] - point
            contour = -tangent[1] * off[0] + tangent[0] * off[1]
            lag = ca.dot(tangent, off) - (TH[k] - bar)
            end = weights.terminal_factor if k == N else 1.0
            J += end * (weights.contour * contour**2 + weights.lag * lag**2)
        J += weights.speed * ca.sumsqr(NU - target)
        g = [TH[0] - theta0] + [TH[k + 1] - TH[k] - dt * NU[k] for k in range(N)]
        self._path_vars = [TH, NU]
        self._path_params = [ca.reshape(line, -1, 1), target, theta0]
        return J, g

    def _path_values(self) -> Array:
        """This step's values of the progress parameters (empty with the time reference)."""
        window = self.guide.along
        if window is None or not self.config.progress:
            return np.zeros(0)
        line = np.vstack([window.points[1:].T, window.tangents[1:].T, window.theta[1:]])
        return np.concatenate([line.ravel(order="F"), window.target, window.theta[:1]])

    def reset(self) -> None:
        """Forget the previous plan, the warm start and the failure count."""
        super().reset()
        self._warm = None

    def _on_failure(self) -> None:
        self._warm = None

    def _attempt(self, s: Array, t: float, obs: ObstacleSet, ref_s: Array, ref_u: Array) -> Attempt:
        """Pass this step's parameters and warm start to Ipopt (see
        :meth:`RecedingHorizon.step`)."""
        cfg = self.config
        N, nx, nu = cfg.horizon, self.model.nx, self.model.nu
        if self.guide.new_way_round:
            # A new way round an obstacle on the path: start from it, not from the last plan,
            # which ran into the obstacle; the smooth distance alone picks no side and parks.
            self._warm = None
        obstacle_params = self._obstacle_params(obs, ref_s, t)
        # A plant in a start outside the box must not make the NLP infeasible from the outset.
        lbx, ubx = self._lbx.copy(), self._ubx.copy()
        lbx[:nx], ubx[:nx] = s, s
        along = self.guide.along
        if along is not None and cfg.progress:
            ubx[self._n_z : self._n_z + N + 1] = along.length
        params = np.concatenate(
            [
                ref_s.T.ravel(order="F"),
                ref_u.T.ravel(order="F"),
                s,
                self.applied,
                *(params.ravel(order="F") for params in obstacle_params),
                self._path_values(),
            ]
        )
        warm = self._warm is not None and self.follows(t)  # what _initial_guess starts from
        x0, lam_x, lam_g = self._initial_guess(s, ref_s, ref_u, t)
        ready = time.perf_counter()
        error: str | None = None
        try:
            with _interrupt_after():
                sol = self._solver(
                    x0=x0,
                    p=params,
                    lbx=lbx,
                    ubx=ubx,
                    lbg=self._lbg,
                    ubg=self._ubg,
                    lam_x0=lam_x,
                    lam_g0=lam_g,
                )
                # CasADi's matrices to numpy's while a Ctrl-C is still held: raised inside
                # their __array__, it escapes as a SystemError, not as an interrupt.
                sol = {key: np.asarray(value) for key, value in sol.items()}
            stats = self._solver.stats()
            status = _STATUS.get(stats["return_status"], FAILED)
            iterations = int(stats.get("iter_count", 0))
        except Exception as exc:  # an Ipopt fault must not escape the control loop
            sol, status, iterations, error = None, FAILED, None, describe(exc)
        solve_time = time.perf_counter() - ready
        if cfg.time_limit is not None and solve_time > cfg.time_limit:
            status = FAILED  # too late to act on, however good
        plan = None
        if sol is not None and status in (SOLVED, INACCURATE):
            z = np.asarray(sol["x"]).ravel()
            if np.isfinite(z).all():
                states = z[: self._n_states].reshape(N + 1, nx)
                inputs = z[self._n_states : self._n_z].reshape(N, nu)
                plan = (states.copy(), inputs.copy())
                if cfg.progress:
                    self.guide.progress.adopt(z[self._n_z : self._n_z + N + 1])
                self._warm = {
                    "x": z,
                    "lam_x": np.asarray(sol["lam_x"]).ravel(),
                    "lam_g": np.asarray(sol["lam_g"]).ravel(),
                }
        return Attempt(status, plan, ready, solve_time, iterations, error=error, warm_started=warm)

    def _obstacle_params(self, obs: ObstacleSet, ref_s: Array, t: float) -> list[Array]:
        """Per kind of the NLP, its parameters (size, N*M) for the nearest obstacles of that
        kind at every stage; empty slots parked far away."""
        cfg = self.config
        N, M = cfg.horizon, cfg.obstacle_slots
        nominal = ref_s[1:, :2]
        plan = self.plan
        if self.follows(t) and plan is not None:
            nominal = np.vstack([plan[0][2:, :2], plan[0][-1:, :2]])
        times = np.asarray(t + cfg.step * np.arange(1, N + 1), dtype=np.float64)
        near = obs.near(nominal, times, cfg.reach)
        needed = dict(self._sizes)
        for group in near.groups:
            largest = max(ob.nlp_size for ob in group.members)
            needed[group.kind] = max(needed.get(group.kind, 0), largest)
        if needed != self._sizes:
            self._build(needed)  # a kind, or a larger polygon, in reach for the first time
        clear = near.clearance(nominal, times) if len(near) and M else None
        out = []
        groups = {group.kind: group for group in near.groups}
        for kind, size in self._sizes.items():
            parked = np.resize(np.array(kind.parked), size)
            slots = np.broadcast_to(parked[:, None, None], (size, N, M)).copy()
            cols = near.columns(kind)
            if clear is not None and cols.stop > cols.start:
                group = groups[kind]
                if isinstance(group, Clouds):  # the points that bound the free space, not a
                    # wall's M nearest hits (spread), the rest of the slots parked
                    inflation = cfg.robot_radius + cfg.obstacle_margin
                    order = spread(group.xy, group.r, nominal, inflation, M)[0]
                    keep = order >= 0
                    order = np.where(keep, order, 0)
                else:
                    order = np.argsort(clear[:, cols], axis=1)[:, :M]
                    keep = np.ones(order.shape, dtype=bool)
                params = group.nlp_params(times, size)  # (N or 1, count, size)
                if isinstance(group, Discs) and params.shape[0] > 1:  # moving: grown
                    params = params.copy()
                    params[:, :, 2] += growth_of(group, self._grow)
                k = order.shape[1]
                rows = np.arange(N)[:, None] if params.shape[0] > 1 else np.zeros((N, 1), int)
                chosen = params[rows, order].transpose(2, 0, 1)
                slots[:, :, :k] = np.where(keep[None], chosen, slots[:, :, :k])
            out.append(slots.reshape(size, N * M))
        return out

    def _initial_guess(
        self, s: Array, ref_s: Array, ref_u: Array, t: float
    ) -> tuple[Array, Array | float, Array | float]:
        """The previous solution shifted by one stage, or the reference for a cold start."""
        N, nx, nu = self.config.horizon, self.model.nx, self.model.nu
        window = self.guide.along if self.config.progress else None
        path = np.zeros(0)
        if window is not None:  # the window's progress is the last plan's, shifted
            path = np.r_[window.theta, np.diff(window.theta) / self.config.step]
        if self._warm is not None and self.follows(t):
            z = self._warm["x"]
            states = z[: self._n_states].reshape(N + 1, nx)
            inputs = z[self._n_states : self._n_z].reshape(N, nu)
            states = np.vstack([s, states[2:], states[-1:]])
            inputs = np.vstack([inputs[1:], inputs[-1:]])
            lam_x: Array | float = self._warm["lam_x"]
            lam_g: Array | float = self._warm["lam_g"]
        else:
            states, inputs = ref_s.copy(), ref_u.copy()
            states[0] = s
            lam_x, lam_g = 0.0, 0.0
        return np.concatenate([states.ravel(), inputs.ravel(), path]), lam_x, lam_g
