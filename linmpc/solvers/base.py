"""What every QP backend looks like.

A backend solves ``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u`` for a fixed sparsity pattern of P and
A. It is built once from the pattern; each ``solve`` is handed the new values of q, A, l and u
(P is constant for the tracker) and, optionally, a warm start, as a
:class:`~linmpc.solvers.problem.Problem`, and returns a :class:`~linmpc.solvers.solution.QPResult`.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from linmpc.errors import ConfigError

# The value objects live in their own modules; backends and plugins find them here too.
from linmpc.solvers.problem import Problem as Problem
from linmpc.solvers.solution import FAILED as FAILED
from linmpc.solvers.solution import INACCURATE as INACCURATE
from linmpc.solvers.solution import INFEASIBLE as INFEASIBLE
from linmpc.solvers.solution import SOLVED as SOLVED
from linmpc.solvers.solution import STATUSES as STATUSES
from linmpc.solvers.solution import Outcome as Outcome
from linmpc.solvers.solution import QPResult as QPResult

Array = NDArray[np.float64]

MAX_VIOLATION = 1e-2
"""Largest row violation (in the rows' units) for which an inexact result is still used."""


class QPBackend(abc.ABC):
    """A QP solver kept alive across steps.

    A backend implements :meth:`_solve`; :meth:`solve` wraps it with what every backend owes the
    controller: timing, a solver exception turned into the "failed" status, a non-finite point
    refused, and an "inaccurate" point that violates its rows refused.

    A backend states what it can do as class attributes, which the tracker reads instead of
    testing solver names: :attr:`warm_start`, :attr:`follows_cuts`, :attr:`steady_rows`,
    :attr:`time_limit` and :attr:`dense`.

    Parameters
    ----------
    P : scipy.sparse.csc_matrix (n, n)
        The symmetric cost Hessian (both triangles), constant.
    A : scipy.sparse.csc_matrix (m, n)
        The constraint matrix; its pattern is fixed, its values change through ``solve``.
    **options
        Solver settings (tolerances, iteration limits, ``time_limit`` in seconds where
        :attr:`time_limit` is true).

    Raises
    ------
    ConfigError
        ``time_limit`` was given to a backend that cannot keep one.
    """

    name: str = "abstract"
    warm_start: bool = False
    """Whether ``solve`` uses the primal and dual guesses ``x0``, ``y0``."""
    follows_cuts: bool = False
    """Whether the dual guess of each obstacle cut should follow its obstacle to its slot one
    stage earlier, rather than stay in its row (see :doc:`/concepts/qp`)."""
    steady_rows: bool = False
    """Whether an empty obstacle slot should be a zero row with a finite bound rather than a
    free row, so that no row changes between bounded and free from one step to the next (a
    solver that treats free rows apart may refactor its system at each change; see
    :doc:`/concepts/solvers`)."""
    time_limit: bool = False
    """Whether the solver stops itself at a ``time_limit`` option (seconds)."""
    time_limit_reason: str = "it has no setting that stops it at a deadline"
    """Why :attr:`time_limit` is false, for the error message."""
    dense: bool = False
    """Whether the solver works on dense matrices (then prefer ``formulation="condensed"``)."""
    max_horizon: int | None = None
    """The longest tracker horizon N the backend is known to handle (None: no limit); a longer
    one is refused when the tracker is built, with :attr:`max_horizon_reason`."""
    max_horizon_reason: str = ""

    def option_names(self) -> tuple[str, ...]:
        """The names of the settings the solver knows, for a did-you-mean when one is misspelt
        (empty when the solver cannot list them)."""
        return ()

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        self.P = P
        self.A = A
        if "time_limit" in options and not self.time_limit:
            raise ConfigError(
                f"solver {self.name!r} cannot keep time_limit={options['time_limit']!r}: "
                f"{self.time_limit_reason}"
            )
        self.options = options
        self._A_view: sparse.csc_matrix | None = None

    def _screen(self, status: str, x: Array | None, A_data: Array, l: Array, u: Array) -> str:
        """Downgrade an "inaccurate" result whose rows are violated by more than
        :data:`MAX_VIOLATION` to "failed": a solver out of iterations on an infeasible QP may
        still hand back a point (and even report a zero residual)."""
        if status != INACCURATE or x is None:
            return status
        view = getattr(self, "_A_view", None)
        if view is None:  # one matrix over the pattern; each call only points it at the values
            view = self._A_view = sparse.csc_matrix(
                (A_data, self.A.indices, self.A.indptr), shape=self.A.shape
            )
        view.data = A_data
        Ax = view @ x
        worst = max(float(np.max(l - Ax, initial=0.0)), float(np.max(Ax - u, initial=0.0)))
        return status if worst <= MAX_VIOLATION else FAILED

    def _P_with(self, P_data: Array | None) -> sparse.csc_matrix:
        """P with new values (or P itself when ``P_data`` is None)."""
        if P_data is None:
            return self.P
        return sparse.csc_matrix((P_data, self.P.indices, self.P.indptr), shape=self.P.shape)

    def solve(self, problem: Problem) -> QPResult:
        """Solve with new values.

        Parameters
        ----------
        problem : Problem
            The values of this QP over the pattern, and its warm start.

        Returns
        -------
        QPResult
        """
        start = time.perf_counter()
        try:
            out = self._solve(problem)
        except Exception as exc:  # a solver fault must not escape the control loop
            wall = time.perf_counter() - start
            return QPResult(None, None, FAILED, None, wall, wall, describe(exc))
        wall = time.perf_counter() - start
        status, x, error = out.status, out.x, None
        if status in (SOLVED, INACCURATE) and x is not None:
            x = np.array(x, dtype=float)  # the result's own copy: solvers reuse their memory
            if x.shape != (self.P.shape[0],):
                status, x = FAILED, None
                error = f"returned a solution of shape {np.shape(out.x)}, not ({self.P.shape[0]},)"
            elif not np.isfinite(x).all():
                status, x, error = FAILED, None, "returned a non-finite solution"
            else:
                status = self._screen(status, x, problem.A_data, problem.l, problem.u)
        if status not in (SOLVED, INACCURATE):
            x = None
        y = None if x is None or out.y is None else np.array(out.y, dtype=float)
        own = wall if out.solve_time_s is None else float(out.solve_time_s)
        return QPResult(x, y, status, out.iterations, own, wall, error)

    @abc.abstractmethod
    def _solve(self, problem: Problem) -> Outcome:
        """Run the solver on new values (the problem of :meth:`solve`); may raise.

        Parameters
        ----------
        problem : Problem
            The values and the warm start.
        """


def describe(exc: BaseException) -> str:
    """One line naming an exception: its type and its message.

    Parameters
    ----------
    exc : BaseException
        The exception.
    """
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


BackendFactory = Callable[..., QPBackend]
"""Builds a backend from the fixed pattern: ``factory(P, A, **options) -> QPBackend``; a
:class:`QPBackend` subclass is one."""


def upper_map(P: sparse.csc_matrix) -> tuple[sparse.csc_matrix, NDArray[np.int64]]:
    """The upper triangle of P's pattern and, per entry, its position in ``P.data``.

    Parameters
    ----------
    P : scipy.sparse.csc_matrix
        A symmetric matrix stored with both triangles.
    """
    ids = sparse.csc_matrix(
        (np.arange(1, P.nnz + 1, dtype=float), P.indices, P.indptr), shape=P.shape
    )
    up = sparse.triu(ids, format="csc")
    up.sort_indices()
    pos = np.rint(up.data).astype(np.int64) - 1
    return sparse.csc_matrix((P.data[pos], up.indices, up.indptr), shape=P.shape), pos


def settings_names(settings: Any) -> tuple[str, ...]:
    """The public data attributes of a solver's settings object, sorted.

    Parameters
    ----------
    settings : object
        A binding's settings (PIQP's ``solver.settings``, OSQP's ``get_settings()``, ...).
    """
    return tuple(
        sorted(
            name
            for name in dir(settings)
            if not name.startswith("_") and not callable(getattr(settings, name))
        )
    )
