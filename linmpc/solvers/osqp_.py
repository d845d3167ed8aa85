"""OSQP with one persistent workspace: set up once, then only value arrays are updated."""

from __future__ import annotations

from typing import Any

import osqp
from scipy import sparse

from linmpc.solvers.base import (
    FAILED,
    INACCURATE,
    INFEASIBLE,
    SOLVED,
    Array,
    Outcome,
    QPBackend,
    upper_map,
)

DEFAULTS: dict[str, Any] = {
    "eps_abs": 1e-5,
    "eps_rel": 1e-5,
    # Polishing recovers the active set's exact solution: it is what brings the first input
    # within 1e-3 of a high-accuracy solve on hard, cold-started instances (tests/test_solvers).
    "polishing": True,
    "check_termination": 5,
    # Bounds a hard step (ADMM can crawl) to tens of milliseconds; the result is then reported
    # "inaccurate" and used only if finite. Fewer iterations fail the accuracy test above.
    "max_iter": 4000,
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


class OSQPBackend(QPBackend):
    """Native OSQP backend.

    The first solve calls ``setup``; later ones call ``update(q, l, u, Ax)`` and
    ``warm_start(x, y)`` on the same workspace.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        Any OSQP setting (``eps_abs``, ``eps_rel``, ``max_iter``, ``time_limit`` in seconds, ...);
        see :data:`DEFAULTS`.
    """

    name = "osqp"

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **{**DEFAULTS, **options})
        self._P_upper, self._P_pos = upper_map(P)
        self._solver: Any = None

    def _solve(
        self,
        q: Array,
        A_data: Array,
        l: Array,
        u: Array,
        x0: Array | None,
        y0: Array | None,
        P_data: Array | None,
    ) -> Outcome:
        if self._solver is None:
            self.A.data[:] = A_data
            if P_data is not None:
                self._P_upper.data[:] = P_data[self._P_pos]
            solver = osqp.OSQP()
            solver.setup(self._P_upper, q, self.A, l, u, **self.options)
            self._solver = solver
        elif P_data is None:
            self._solver.update(q=q, l=l, u=u, Ax=A_data)
        else:
            self._solver.update(q=q, l=l, u=u, Ax=A_data, Px=P_data[self._P_pos])
        if x0 is not None:
            self._solver.warm_start(x=x0, y=y0)
        res = self._solver.solve(raise_error=False)
        info = res.info
        return Outcome(
            _STATUS.get(info.status_val, FAILED),
            res.x,
            res.y,
            int(info.iter),
            float(info.solve_time + info.update_time),
        )


def factory(P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> OSQPBackend:
    """Build an :class:`OSQPBackend`.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        OSQP settings, and ``time_limit`` in seconds.
    """
    return OSQPBackend(P, A, **options)
