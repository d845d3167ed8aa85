"""A QP solver given as a plain function, wrapped into a backend.

The shortest way to plug in a solver: write ``solve(P, q, A, l, u, x0) -> x`` and register
``from_function(solve)``. Each call gets fresh scipy matrices, so nothing persists between steps;
write a :class:`~linmpc.solvers.base.QPBackend` subclass when the solver has a workspace worth
keeping.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from scipy import sparse

from linmpc.solvers.base import FAILED, SOLVED, BackendFactory, Outcome, Problem, QPBackend

QPFunction = Callable[..., Any]
"""``solve(P, q, A, l, u, x0) -> x``: P and A are scipy CSC matrices, x0 the warm start (or
None); returns the primal solution, or None when it found none."""


class FunctionBackend(QPBackend):
    """Calls a plain QP function with the matrices rebuilt from the new values at each step.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        The fixed patterns, as for every backend.
    function : callable
        ``solve(P, q, A, l, u, x0) -> x or None``.
    **options
        Passed to ``function`` as keyword arguments.
    """

    def __init__(
        self, P: sparse.csc_matrix, A: sparse.csc_matrix, *, function: QPFunction, **options: Any
    ) -> None:
        self.function = function
        self.name = getattr(function, "__name__", "function")
        super().__init__(P, A, **options)

    def _solve(self, problem: Problem) -> Outcome:
        """Rebuild A (and P) from the values and call the function."""
        A = sparse.csc_matrix((problem.A_data, self.A.indices, self.A.indptr), shape=self.A.shape)
        P = self._P_with(problem.P_data)
        x = self.function(P, problem.q, A, problem.l, problem.u, problem.x0, **self.options)
        return Outcome(FAILED) if x is None else Outcome(SOLVED, x)


def from_function(function: QPFunction) -> BackendFactory:
    """A backend factory for :func:`linmpc.solvers.register` from a plain QP function.

    Parameters
    ----------
    function : callable
        ``solve(P, q, A, l, u, x0, **options) -> x or None`` for
        ``min 1/2 x'Px + q'x  s.t.  l <= Ax <= u`` (P and A scipy CSC, l and u may hold +-inf).
        Whatever it returns is checked like any backend's result: a wrong shape, a NaN or an
        exception becomes the "failed" status, and the tracker falls back safely.

    Returns
    -------
    callable
        ``factory(P, A, **options) -> FunctionBackend``.

    Examples
    --------
    >>> import numpy as np, osqp
    >>> def solve(P, q, A, l, u, x0):
    ...     m = osqp.OSQP()
    ...     m.setup(P, q, A, l, u, verbose=False)
    ...     return m.solve().x
    >>> from linmpc.solvers import register
    >>> register("my-osqp", from_function(solve), overwrite=True)
    """

    def factory(P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> FunctionBackend:
        return FunctionBackend(P, A, function=function, **options)

    return factory
