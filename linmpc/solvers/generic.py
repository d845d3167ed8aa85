"""Any solver qpsolvers knows, by its qpsolvers name.

This path builds a new qpsolvers problem at every solve: it is the baseline that the native,
persistent backends are measured against, and the way to reach every other solver.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from scipy import sparse

from linmpc.errors import MissingDependency
from linmpc.solvers.base import FAILED, SOLVED, Outcome, Problem, QPBackend
from linmpc.solvers.split import RowSplit


def qpsolvers_names() -> list[str]:
    """Names of the solvers qpsolvers can use in this environment."""
    try:
        import qpsolvers
    except ImportError:  # pragma: no cover - qpsolvers is a core dependency
        return []
    return sorted(qpsolvers.available_solvers)


class QpsolversBackend(QPBackend):
    """Generic backend through :func:`qpsolvers.solve_problem`.

    Rows of A with one non-zero become variable bounds, rows with l == u equalities and the rest
    one-sided inequalities, which is the form qpsolvers takes.

    ``time_limit`` is refused: qpsolvers has no common deadline setting (pass a solver's own,
    such as Clarabel's ``time_limit``, in ``solver_options``).

    OSQP through qpsolvers gets the native backend's settings, so that ``qpsolvers:osqp`` and
    ``osqp`` solve to the same accuracy and compare like for like, but for the iteration cap:
    qpsolvers passes on a primal guess only, so each solve starts without the duals that make
    the native backend's warm start cheap, and needs up to ten times the iterations.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    solver : str
        The qpsolvers name.
    **options
        Passed to the solver through qpsolvers.
    """

    time_limit_reason = (
        "qpsolvers has no common deadline setting; pass the solver's own, where it has one, "
        "in solver_options"
    )

    def __init__(
        self, P: sparse.csc_matrix, A: sparse.csc_matrix, *, solver: str, **options: Any
    ) -> None:
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        if solver == "osqp":
            from linmpc.solvers.osqp_ import DEFAULTS

            generic = {k: v for k, v in DEFAULTS.items() if k != "warm_starting"}
            options = {**generic, "max_iter": 10 * DEFAULTS["max_iter"], **options}
        super().__init__(P, A, **options)
        try:
            import qpsolvers
        except ImportError as exc:  # pragma: no cover - core dependency
            raise MissingDependency("the generic backend needs qpsolvers") from exc
        self._qpsolvers = qpsolvers
        # Dense-only solvers (quadprog, daqp) reject sparse matrices.
        self.dense = solver not in getattr(qpsolvers, "sparse_solvers", [])
        self._split: RowSplit | None = None

    def _solve(self, problem: Problem) -> Outcome:
        qp = self._problem(self._P_with(problem.P_data), problem)
        start = time.perf_counter()
        with warnings.catch_warnings():
            # Solvers' notices about their Python API, and qpsolvers' warnings about a
            # non-solved status, which this backend reports as the status itself.
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            warnings.simplefilter("ignore", UserWarning)
            sol = self._qpsolvers.solve_problem(
                qp, solver=self.solver, initvals=problem.x0, **self.options
            )
        own = time.perf_counter() - start
        if not sol.found or sol.x is None:
            return Outcome(FAILED, solve_time_s=own)
        return Outcome(SOLVED, sol.x, solve_time_s=own)

    def _problem(self, P_mat: sparse.csc_matrix, problem: Problem) -> Any:
        """The qpsolvers problem of these values."""
        q, A_data, l, u = problem.q, problem.A_data, problem.l, problem.u
        if self._split is None:
            self._split = RowSplit(self.A, l, u)
        sp = self._split
        lb, ub = sp.box(A_data, l, u)
        A_eq, C = (m.copy() for m in sp.fill(A_data))
        lo, hi = l[sp.ineq], u[sp.ineq]
        up, dn = np.isfinite(hi), np.isfinite(lo)
        G: Any = sparse.vstack([C[up], -C[dn]], format="csc")
        h = np.concatenate([hi[up], -lo[dn]])
        P: Any = P_mat
        if self.dense:
            P, A_eq, G = P.toarray(), A_eq.toarray(), G.toarray()
        return self._qpsolvers.Problem(
            P,
            q,
            G if h.size else None,
            h if h.size else None,
            A_eq if sp.eq.size else None,
            u[sp.eq] if sp.eq.size else None,
            lb if np.isfinite(lb).any() else None,
            ub if np.isfinite(ub).any() else None,
        )


__all__ = ["QpsolversBackend", "qpsolvers_names"]
