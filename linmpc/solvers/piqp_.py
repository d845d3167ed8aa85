"""PIQP with one persistent sparse workspace, updated in place with value arrays only.

PIQP is an interior-point method: it has no warm-start interface, so ``x0``/``y0`` are ignored;
what persists across steps is the workspace with its symbolic factorisation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import piqp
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
from linmpc.solvers.split import RowSplit

DEFAULTS: dict[str, Any] = {
    "eps_abs": 1e-6,
    "eps_rel": 1e-6,
    # The tracker's QP is in deviations from its nominal and scaled well as it stands; PIQP's
    # Ruiz preconditioner, redone at every update, costs it iterations (docs/benchmarks/tuning.md).
    "preconditioner_iter": 0,
    "max_iter": 100,
    "verbose": False,
    "compute_timings": True,
}
# Stands in for +-inf on rows free on both sides (empty obstacle slots), which PIQP would zero
# but announces on stdout at every update. The QP is in deviations from the nominal, so a row's
# value never comes near 1e3; a farther bound costs PIQP iterations (docs/benchmarks/tuning.md).
_FREE = 1e3

_STATUS = {
    piqp.PIQP_SOLVED: SOLVED,
    piqp.PIQP_MAX_ITER_REACHED: INACCURATE,
    piqp.PIQP_PRIMAL_INFEASIBLE: INFEASIBLE,
    piqp.PIQP_DUAL_INFEASIBLE: INFEASIBLE,
}


class PIQPBackend(QPBackend):
    """Native PIQP backend (sparse).

    Equality rows go to PIQP's ``A x = b``, single-entry rows to its variable bounds and the rest
    to ``h_l <= G x <= h_u``. The first solve calls ``setup``, later ones ``update``.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        PIQP settings (``eps_abs``, ``eps_rel``, ``max_iter``, ...); see :data:`DEFAULTS`.
        ``time_limit`` is refused: PIQP cannot be stopped at a deadline.
    """

    name = "piqp"
    time_limit_reason = (
        "PIQP has no setting that stops it at a deadline; its steps are bounded by max_iter "
        "(an interior-point solve of the tracker's QP takes 10 to 25 iterations)"
    )

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **{**DEFAULTS, **options})
        self._P_upper, self._P_pos = upper_map(P)
        self._split: RowSplit | None = None
        self._solver: Any = None

    def option_names(self) -> tuple[str, ...]:
        """PIQP's settings."""
        return settings_names(piqp.SparseSolver().settings)

    def _solve(self, problem: Problem) -> Outcome:
        l, u, P_data = problem.l, problem.u, problem.P_data
        if self._split is None:
            self._split = RowSplit(self.A, l, u)
        sp = self._split
        A_eq, G = sp.fill(problem.A_data)
        x_l, x_u = sp.box(problem.A_data, l, u)
        P = self._P_upper
        if P_data is not None:
            np.take(P_data, self._P_pos, out=P.data)
        b = u[sp.eq]
        h_l, h_u = l[sp.ineq], u[sp.ineq]
        free = np.isneginf(h_l) & np.isposinf(h_u)
        if free.any():
            h_l = np.where(free, -_FREE, h_l)
            h_u = np.where(free, _FREE, h_u)
        if self._solver is None:
            solver = piqp.SparseSolver()
            for key, value in self.options.items():
                setattr(solver.settings, key, value)
            solver.setup(P, problem.q, A_eq, b, G, h_l, h_u, x_l, x_u)
            self._solver = solver
        else:
            self._solver.update(
                P=None if P_data is None else P,
                c=problem.q,
                A=A_eq,
                b=b,
                G=G,
                h_l=h_l,
                h_u=h_u,
                x_l=x_l,
                x_u=x_u,
            )
        status = self._solver.solve()
        res = self._solver.result
        own = float(res.info.run_time) if self.options.get("compute_timings") else None
        return Outcome(_STATUS.get(status, FAILED), res.x, None, int(res.info.iter), own)
