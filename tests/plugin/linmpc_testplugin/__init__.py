"""A third-party backend, found by linmpc through the entry-point group ``linmpc.solvers``.

It solves each QP with Clarabel through qpsolvers and counts its calls, so the tests can tell
that the plugin, and not a built-in backend, did the work.
"""

from __future__ import annotations

from typing import Any

from scipy import sparse

from linmpc.solvers.base import Array, Outcome, QPBackend
from linmpc.solvers.generic import QpsolversBackend


class CountingBackend(QPBackend):
    """Delegates to qpsolvers' Clarabel and counts the solves."""

    name = "testplugin"
    calls = 0

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **options)
        self._inner = QpsolversBackend(P, A, solver="clarabel")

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
        """Solve through Clarabel."""
        CountingBackend.calls += 1
        return self._inner._solve(q, A_data, l, u, x0, y0, P_data)


def factory(P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> CountingBackend:
    """The entry point: build the backend for the pattern of P and A."""
    return CountingBackend(P, A, **options)
