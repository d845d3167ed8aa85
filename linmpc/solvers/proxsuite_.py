"""ProxSuite's ProxQP with one persistent sparse workspace, warm-started from the last solution."""

from __future__ import annotations

from typing import Any

import numpy as np
from proxsuite import proxqp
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
)
from linmpc.solvers.split import RowSplit

DEFAULTS: dict[str, Any] = {
    "eps_abs": 1e-6,
    "eps_rel": 0.0,
    # ProxQP's warm-started solves usually take tens of iterations; a cap keeps a hard step from
    # running for hundreds of milliseconds (docs/benchmarks/tuning.md).
    "max_iter": 100,
    # ... and max_iter bounds only the outer loop: each outer iteration may run up to 1500 inner
    # ones by default, which on a building map took one step to seconds.
    "max_iter_in": 200,
    "verbose": False,
    "compute_timings": True,
}

_OUT = proxqp.QPSolverOutput
_STATUS = {
    _OUT.PROXQP_SOLVED: SOLVED,
    _OUT.PROXQP_MAX_ITER_REACHED: INACCURATE,
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: INACCURATE,
    _OUT.PROXQP_PRIMAL_INFEASIBLE: INFEASIBLE,
    _OUT.PROXQP_DUAL_INFEASIBLE: INFEASIBLE,
}


class ProxsuiteBackend(QPBackend):
    """Native ProxQP backend (sparse).

    Equality rows go to ProxQP's ``A x = b`` and all other rows to ``l <= C x <= u``. The first
    solve calls ``init``; later ones ``update`` and ``solve(x, y, z)`` with the warm start mapped
    onto ProxQP's equality and inequality duals.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        ProxQP settings (``eps_abs``, ``eps_rel``, ``max_iter``, ...); see :data:`DEFAULTS`.
    """

    name = "proxsuite"
    warm_start = True
    max_horizon = 20
    max_horizon_reason = (
        "at N >= 30 ProxQP 0.8 (sparse) was measured on the benchmark suite to run to "
        "thousands of inner iterations on one step (up to 27 s), to fail one step in twenty and "
        "to let the robot touch obstacles; use piqp or osqp for long horizons"
    )
    time_limit_reason = (
        "ProxQP has no setting that stops it at a deadline; its steps are bounded by max_iter"
    )

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **{**DEFAULTS, **options})
        self._split: RowSplit | None = None
        self._qp: Any = None

    def option_names(self) -> tuple[str, ...]:
        """ProxQP's settings."""
        return settings_names(proxqp.sparse.QP(1, 0, 0).settings)

    def _solve(self, problem: Problem) -> Outcome:
        l, u, P_data = problem.l, problem.u, problem.P_data
        if self._split is None:
            self._split = RowSplit(self.A, l, u, bounds=False)
        sp = self._split
        A_eq, C = sp.fill(problem.A_data)
        b, lo, hi = u[sp.eq], l[sp.ineq], u[sp.ineq]
        H = self._P_with(P_data)
        if self._qp is None:
            n = self.P.shape[0]
            qp = proxqp.sparse.QP(n, sp.eq.size, sp.ineq.size)
            for key, value in self.options.items():
                setattr(qp.settings, key, value)
            qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(H, problem.q, A_eq, b, C, lo, hi)
            self._qp = qp
        else:
            self._qp.update(
                H=None if P_data is None else H, g=problem.q, A=A_eq, b=b, C=C, l=lo, u=hi
            )
        if problem.x0 is not None:
            self._qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
            y0 = problem.y0
            ye = None if y0 is None else y0[sp.eq]
            zi = None if y0 is None else y0[sp.ineq]
            self._qp.solve(problem.x0, ye, zi)
        else:
            self._qp.solve()
        res = self._qp.results
        y = np.empty(self.A.shape[0])
        y[sp.eq] = res.y
        y[sp.ineq] = res.z
        own = 1e-6 * float(res.info.solve_time + res.info.setup_time)
        return Outcome(_STATUS.get(res.info.status, FAILED), res.x, y, int(res.info.iter), own)
