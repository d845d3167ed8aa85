"""The values of one QP over a backend's fixed pattern, as handed to the backend.

A backend is built once from the sparsity patterns of P and A (:class:`~linmpc.solvers.base.
QPBackend`); each solve then gets a :class:`Problem`: ``min 1/2 z'Pz + q'z`` subject to
``l <= A z <= u``, with A's values in the CSC order of its pattern, P's new values when they
change, and an optional warm start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(slots=True)
class Problem:
    """One QP's values over the fixed pattern, and its warm start.

    A caller that solves at every step may keep one and change its arrays and fields in place:
    a backend reads them during :meth:`~linmpc.solvers.base.QPBackend.solve` only.

    Attributes
    ----------
    q : ndarray (n,)
        Linear cost.
    A_data : ndarray (nnz,)
        Values of A in the CSC order of the pattern the backend was built with.
    l, u : ndarray (m,)
        Row bounds; +-inf for a free side.
    x0, y0 : ndarray or None
        Warm start: primal (n,) and dual (m,) guesses.
    P_data : ndarray or None
        New values of P in the CSC order of its pattern (both triangles); None keeps P.
    """

    q: Array
    A_data: Array
    l: Array
    u: Array
    x0: Array | None = None
    y0: Array | None = None
    P_data: Array | None = None
