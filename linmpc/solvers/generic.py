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
from linmpc.solvers.base import FAILED, SOLVED, Array, QPBackend, QPResult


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

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    solver : str
        The qpsolvers name.
    **options
        Passed to the solver through qpsolvers.
    """

    native = False

    def __init__(
        self, P: sparse.csc_matrix, A: sparse.csc_matrix, *, solver: str, **options: Any
    ) -> None:
        super().__init__(P, A, **options)
        try:
            import qpsolvers
        except ImportError as exc:  # pragma: no cover - core dependency
            raise MissingDependency("the generic backend needs qpsolvers") from exc
        self._qpsolvers = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        # Dense-only solvers (quadprog, daqp) reject sparse matrices.
        self._dense = solver not in getattr(qpsolvers, "sparse_solvers", [])
        counts = np.diff(A.tocsr().indptr)
        self._single = np.flatnonzero(counts == 1)
        self._multi = np.flatnonzero(counts != 1)
        # Column and CSC data position of the one entry of each single-entry row; a CSC
        # matrix's COO form keeps the order of its data.
        coo = A.tocoo()
        where = np.full(A.shape[0], -1, dtype=np.int64)
        where[coo.row] = np.arange(A.nnz)
        self._single_pos = where[self._single]
        self._single_col = coo.col[self._single_pos].astype(np.int64)

    def solve(
        self,
        q: Array,
        A_data: Array,
        l: Array,  # noqa: E741
        u: Array,
        x0: Array | None = None,
        y0: Array | None = None,
    ) -> QPResult:
        """Solve with new values; see :meth:`QPBackend.solve`."""
        start = time.perf_counter()
        try:
            problem = self._problem(q, A_data, l, u)
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                # Solvers' own deprecation notices about their Python API, not about this QP.
                warnings.simplefilter("ignore", PendingDeprecationWarning)
                sol = self._qpsolvers.solve_problem(
                    problem, solver=self.solver, initvals=x0, **self.options
                )
            own = time.perf_counter() - t0
        except Exception:  # any solver fault becomes a status
            wall = time.perf_counter() - start
            return QPResult(None, None, FAILED, None, wall, wall)
        wall = time.perf_counter() - start
        x = sol.x if sol.found else None
        if x is None or not np.all(np.isfinite(x)):
            return QPResult(None, None, FAILED, None, own, wall)
        return QPResult(np.asarray(x, dtype=float), None, SOLVED, None, own, wall)

    def _problem(self, q: Array, A_data: Array, l: Array, u: Array) -> Any:  # noqa: E741
        n = self.P.shape[0]
        A = sparse.csc_matrix((A_data, self.A.indices, self.A.indptr), shape=self.A.shape)
        lb = np.full(n, -np.inf)
        ub = np.full(n, np.inf)
        a = A_data[self._single_pos]
        cols = self._single_col
        ok = a != 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(a > 0, l[self._single] / a, u[self._single] / a)
            hi = np.where(a > 0, u[self._single] / a, l[self._single] / a)
        np.maximum.at(lb, cols[ok], lo[ok])
        np.minimum.at(ub, cols[ok], hi[ok])
        rest = A.tocsr()[self._multi]
        lr, ur = l[self._multi], u[self._multi]
        eq = np.isfinite(lr) & np.isfinite(ur) & (lr == ur)
        up = ~eq & np.isfinite(ur)
        dn = ~eq & np.isfinite(lr)
        G = sparse.vstack([rest[up], -rest[dn]], format="csc")
        h = np.concatenate([ur[up], -lr[dn]])
        P: Any = self.P
        A_eq: Any = sparse.csc_matrix(rest[eq]) if eq.any() else None
        G_in: Any = G if G.shape[0] else None
        if self._dense:
            P = P.toarray()
            A_eq = None if A_eq is None else A_eq.toarray()
            G_in = None if G_in is None else G_in.toarray()
        return self._qpsolvers.Problem(
            P,
            q,
            G_in,
            h if G.shape[0] else None,
            A_eq,
            ur[eq] if eq.any() else None,
            lb if np.isfinite(lb).any() else None,
            ub if np.isfinite(ub).any() else None,
        )


def factory(
    P: sparse.csc_matrix, A: sparse.csc_matrix, *, solver: str, **options: Any
) -> QpsolversBackend:
    """Build a :class:`QpsolversBackend` for the qpsolvers name ``solver``."""
    return QpsolversBackend(P, A, solver=solver, **options)


__all__ = ["FAILED", "SOLVED", "QpsolversBackend", "factory", "qpsolvers_names"]
