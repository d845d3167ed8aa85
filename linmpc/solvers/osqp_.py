"""OSQP with one persistent workspace: set up once, then only value arrays are updated."""

from __future__ import annotations

from typing import Any

import numpy as np
import osqp
from scipy import sparse

from linmpc.solvers.base import (
    FAILED,
    INACCURATE,
    INFEASIBLE,
    SOLVED,
    Outcome,
    Problem,
    QPBackend,
    settings_names,
    upper_map,
)

DEFAULTS: dict[str, Any] = {
    # The tracker's QP is written in deviations from its nominal, in metres, radians and m/s,
    # so it is scaled well as it stands. Ruiz equilibration would also be recomputed at every
    # update of A's values (OSQP unscales and rescales the whole problem there), about half of
    # OSQP's time on a warm-started step; without it an update touches only the KKT values.
    "scaling": 0,
    # The unknowns are deviations of centimetres from the nominal, so 1e-3 is a millimetre (and a
    # mm/s); tighter changed no closed-loop result and cost iterations (docs/benchmarks/tuning.md).
    "eps_abs": 1e-3,
    "eps_rel": 1e-3,
    # Polishing cost a good share of a warm-started step, failed near obstacles, and changed no
    # closed-loop result.
    "polishing": False,
    "check_termination": 5,
    # Rho adapts on a fixed count of iterations, never on elapsed time, so that the same inputs
    # give the same iterates however loaded the machine is; every 25 iterations, with rho set
    # back after a hard step (OSQPBackend): more often made the suite collide.
    "adaptive_rho": 1,
    "adaptive_rho_interval": 25,
    # A warm-started step takes 10 to 20 iterations; one in two hundred on the suite needs more
    # than this (a new obstacle, a changed active set), and then its last iterate, used when it
    # meets its rows within 1e-2, or the fallback serves better than a late answer.
    "max_iter": 400,
    "warm_starting": True,
    "verbose": False,
}
"""OSQP settings used unless overridden through ``solver_options``."""

_S = osqp.SolverStatus
_STATUS = {
    _S.OSQP_SOLVED: SOLVED,
    _S.OSQP_SOLVED_INACCURATE: INACCURATE,
    _S.OSQP_MAX_ITER_REACHED: INACCURATE,
    _S.OSQP_TIME_LIMIT_REACHED: INACCURATE,
    _S.OSQP_PRIMAL_INFEASIBLE: INFEASIBLE,
    _S.OSQP_PRIMAL_INFEASIBLE_INACCURATE: INFEASIBLE,
    _S.OSQP_DUAL_INFEASIBLE: INFEASIBLE,
    _S.OSQP_DUAL_INFEASIBLE_INACCURATE: INFEASIBLE,
}
_INFTY = 1e30  # OSQP's own infinity; row bounds beyond it are clipped to it


class OSQPBackend(QPBackend):
    """Native OSQP backend.

    The first solve calls ``setup``; later ones update the values of q, l, u and A in the same
    workspace and warm-start it from ``x0``, ``y0``, or cold-start it when there are none.

    Rho is set back after a hard step. OSQP keeps the rho it adapted to in a hard step (a new
    obstacle, a changed active set), and a warm-started easy step at that rho takes twice the
    iterations it takes at the initial one (docs/benchmarks/tuning.md).
    So the first solve that needs no adaptation at an adapted rho is followed by ``update_rho``
    back to the initial value; while the steps stay hard, rho stays where they took it (see
    :doc:`/concepts/solvers`).

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        Any OSQP setting (``eps_abs``, ``eps_rel``, ``max_iter``, ``time_limit`` in seconds, ...);
        see :data:`DEFAULTS`.
    """

    name = "osqp"
    warm_start = True
    # The duals of a wall's cuts follow the wall down the horizon (ProxQP, whose warm start is a
    # proximal point, does not gain from it: docs/benchmarks/tuning.md).
    follows_cuts = True
    # A row changing between free and bounded changes its rho, and OSQP refactors for it: on
    # a building map in most steps, a third of OSQP's update time.
    steady_rows = True
    time_limit = True

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **{**DEFAULTS, **options})
        self._P_upper, self._P_pos = upper_map(P)
        self._solver: Any = None
        self._l = np.empty(A.shape[0])
        self._u = np.empty(A.shape[0])
        self._zero_x = np.zeros(A.shape[1])
        self._zero_y = np.zeros(A.shape[0])
        self._rho0 = 0.0
        self._rho_adapted = False  # rho is not the initial one
        self._rho_reset = False  # set it back before the next solve

    def option_names(self) -> tuple[str, ...]:
        """OSQP's settings, read off a one-variable workspace."""
        one = sparse.csc_matrix(np.ones((1, 1)))
        solver = osqp.OSQP()
        solver.setup(one, np.zeros(1), one, -np.ones(1), np.ones(1), verbose=False)
        return settings_names(solver._solver.get_settings())

    def _solve(self, problem: Problem) -> Outcome:
        lo = np.maximum(problem.l, -_INFTY, out=self._l)
        hi = np.minimum(problem.u, _INFTY, out=self._u)
        q, P_data = problem.q, problem.P_data
        if self._solver is None:
            self.A.data[:] = problem.A_data
            if P_data is not None:
                self._P_upper.data[:] = P_data[self._P_pos]
            solver = osqp.OSQP()
            solver.setup(self._P_upper, q, self.A, lo, hi, **self.options)
            # The compiled workspace, called directly: the wrapper's update and solve copy the
            # bounds and build a namespace of every info field on each call.
            self._solver = solver._solver
            self._rho0 = float(self._solver.get_settings().rho)
        else:
            self._solver.update_data_vec(q=q, l=lo, u=hi)
            self._solver.update_data_mat(
                P_x=None if P_data is None else P_data[self._P_pos],
                P_i=None,
                A_x=problem.A_data,
                A_i=None,
            )
            if self._rho_reset:
                self._solver.update_rho(self._rho0)
                self._rho_reset = False
        if problem.x0 is not None:
            y0 = self._zero_y if problem.y0 is None else problem.y0
            self._solver.warm_start(problem.x0, y0)
        else:
            self._solver.warm_start(self._zero_x, self._zero_y)
        self._solver.solve()
        info = self._solver.info
        if info.rho_updates:
            self._rho_adapted = True
        elif self._rho_adapted:  # an easy step at a hard step's rho
            self._rho_adapted, self._rho_reset = False, True
        sol = self._solver.solution
        return Outcome(
            _STATUS.get(info.status_val, FAILED),
            sol.x,
            sol.y,
            int(info.iter),
            float(info.solve_time + info.update_time),
        )
