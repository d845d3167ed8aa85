"""What a solve gives: the statuses, a backend's own report (:class:`Outcome`) and the result
every backend returns (:class:`QPResult`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

SOLVED = "solved"
INACCURATE = "inaccurate"
INFEASIBLE = "infeasible"
FAILED = "failed"
STATUSES = (SOLVED, INACCURATE, INFEASIBLE, FAILED)
"""Every backend reports one of these."""


@dataclass
class QPResult:
    """The outcome of one solve.

    Attributes
    ----------
    x : ndarray or None
        Primal solution (None when the solver returned nothing usable). ``x`` and ``y`` are the
        result's own arrays, never views of a solver's workspace that its next solve overwrites.
    y : ndarray or None
        Dual solution of the rows of A, if the solver gives it.
    status : str
        One of :data:`STATUSES`.
    iterations : int or None
        Iterations, if the solver reports them.
    solve_time_s : float
        The solver's own time in seconds (its update plus its solve when it reports them; the
        wall time of the call otherwise).
    wall_time_s : float
        Wall time of the whole backend call in seconds, conversions included.
    error : str or None
        Why the solve failed when the backend raised or returned something unusable (the
        exception's type and message); None otherwise.
    """

    x: Array | None
    y: Array | None
    status: str
    iterations: int | None
    solve_time_s: float
    wall_time_s: float
    error: str | None = None


@dataclass
class Outcome:
    """What a backend's :meth:`~linmpc.solvers.base.QPBackend._solve` reports;
    :meth:`~linmpc.solvers.base.QPBackend.solve` does the rest.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.
    x, y : ndarray or None
        Primal solution, and the duals of the rows of A if the solver gives them.
    iterations : int or None
        Iterations, if the solver reports them.
    solve_time_s : float or None
        The solver's own time in seconds; None to use the wall time of the call.
    """

    status: str
    x: Any = None
    y: Any = None
    iterations: int | None = None
    solve_time_s: float | None = None
