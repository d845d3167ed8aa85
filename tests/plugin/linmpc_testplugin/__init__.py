"""A third-party backend, found by linmpc through the entry-point group ``linmpc.solvers``.

It solves each QP with Clarabel through qpsolvers and counts its calls, so the tests can tell
that the plugin, and not a built-in backend, did the work. The entry point names the backend
class itself: a class is a factory ``(P, A, **options) -> QPBackend``.
"""

from __future__ import annotations

from typing import Any

from scipy import sparse

from linmpc.solvers.base import Outcome, Problem, QPBackend
from linmpc.solvers.generic import QpsolversBackend


class CountingBackend(QPBackend):
    """Delegates to qpsolvers' Clarabel and counts the solves."""

    name = "testplugin"
    calls = 0

    def __init__(self, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any) -> None:
        super().__init__(P, A, **options)
        self._inner = QpsolversBackend(P, A, solver="clarabel")

    def _solve(self, problem: Problem) -> Outcome:
        """Solve through Clarabel."""
        CountingBackend.calls += 1
        return self._inner._solve(problem)
