"""The QP's assembly loop, in numba's subset of Python: the cut slots and the Jacobians into the
constraint values, the gather into CSC order and the deviation shift
(:func:`linmpc.qp.assemble.assemble`).

It does its numpy twin's operations in the same order, so both give the same numbers to the last
bit (:mod:`linmpc.compiled.kernels`). This module imports only numpy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled.twin import Twin

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def assemble_loop(
    jac_A: Array,
    jac_B: Array,
    dyn_values: Array,
    normal: Array,
    offset: Array,
    empty: float,
    steady: bool,
    obs_values: Array,
    lower: Array,
    ids: IntArray,
    values: Array,
    perm: IntArray,
    a_data: Array,
    p_data: Array,
    p_indices: Any,
    p_indptr: Any,
    a_indices: Any,
    a_indptr: Any,
    zbar: Array,
    q: Array,
    l: Array,
    u: Array,
    q_dev: Array,
    l_dev: Array,
    u_dev: Array,
    shift: Array,
) -> None:
    """:func:`~linmpc.qp.assemble.assemble` as one loop, on the arrays of
    :func:`~linmpc.qp.assemble.arguments`; the same
    operations in the same order (scipy's CSC product accumulates column by column).

    Parameters
    ----------
    jac_A, jac_B, dyn_values : arrays
        The Jacobians' values and the dynamics rows' (:class:`~linmpc.qp.layout.SparseLayout`).
    normal, offset, empty, steady, obs_values, lower, ids
        The cut slots (:class:`~linmpc.qp.assemble.Cuts`) and the cut rows' values.
    values, perm, a_data : arrays
        A's values in natural order, the permutation to CSC order, and A's values written.
    p_data, p_indices, p_indptr : arrays
        P in CSC form.
    a_indices, a_indptr : arrays
        A's pattern in CSC form.
    zbar, q, l, u, q_dev, l_dev, u_dev, shift : arrays
        As in :class:`~linmpc.qp.assemble.Deviations`.
    """
    n_a, nx = jac_A.shape[1], dyn_values.shape[1] - jac_A.shape[1] - jac_B.shape[1]
    for k in range(jac_A.shape[0]):
        for i in range(n_a):
            dyn_values[k, i] = -jac_A[k, i]
        for i in range(jac_B.shape[1]):
            dyn_values[k, n_a + nx + i] = -jac_B[k, i]
    for k in range(offset.shape[0]):
        for j in range(offset.shape[1]):
            bound = offset[k, j]
            used = math.isfinite(bound)
            on = 1.0 if used else 0.0
            obs_values[k, j, 0] = normal[k, j, 0] * on
            obs_values[k, j, 1] = normal[k, j, 1] * on
            lower[k, j] = bound if used else empty
            if steady:
                obs_values[k, j, 2] = on
            if not used:
                ids[k, j] = -1
    for i in range(perm.shape[0]):
        a_data[i] = values[perm[i]]
    q_dev[:] = 0.0
    shift[:] = 0.0
    for j in range(zbar.shape[0]):
        x = zbar[j]
        for i in range(p_indptr[j], p_indptr[j + 1]):
            q_dev[p_indices[i]] += p_data[i] * x
        for i in range(a_indptr[j], a_indptr[j + 1]):
            shift[a_indices[i]] += a_data[i] * x
    for i in range(q.shape[0]):
        q_dev[i] = q[i] + q_dev[i]
    for i in range(l.shape[0]):
        l_dev[i] = l[i] - shift[i]
        u_dev[i] = u[i] - shift[i]


ASSEMBLE = Twin(
    "assemble",
    assemble_loop,
    signature=(
        "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8, b1, "
        "f8[:, :, ::1], f8[:, ::1], intp[:, ::1], f8[::1], intp[::1], f8[::1], f8[::1], "
        "i4[::1], i4[::1], i4[::1], i4[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], "
        "f8[::1], f8[::1], f8[::1])"
    ),
    numpy="linmpc.qp.assemble:assemble",
)
"""The ``assemble`` kernel."""
