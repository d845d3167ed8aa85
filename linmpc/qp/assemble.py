"""The last part of a tracker step before the solver: the cut slots and the Jacobians into the
constraint values, the values gathered into CSC order, and the QP moved into deviations.

:func:`assemble` does it with numpy and scipy, :func:`linmpc.compiled.assembly.assemble_loop` in one
loop (compiled by :mod:`linmpc.compiled.kernels`); both give the same numbers to the last bit.

The QP in deviations ``d = z - zbar`` from the nominal has the linear cost ``q + P zbar`` and the
row bounds ``l - A zbar``, ``u - A zbar`` (see :doc:`/concepts/qp`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from linmpc.qp.layout import SparseLayout

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class Cuts:
    """One step's cut slots, before they are written into the QP.

    Attributes
    ----------
    normal : array (N, M, 2)
        Each slot's unit normal.
    offset : array (N, M)
        Each slot's offset, metres (``-inf``: the slot is empty).
    ids : array (N, M) of intp
        Each slot's obstacle or line; set to -1 where the slot is empty.
    lower : array (N, M)
        The cut rows' lower bounds in the QP (a view of its ``l``).
    empty : float
        The lower bound of an empty slot's row.
    steady : bool
        Whether a slot's slack column holds 1 only while the slot is used (a backend that
        refactors when a row changes between free and bounded).
    """

    normal: Array
    offset: Array
    ids: IntArray
    lower: Array
    empty: float
    steady: bool


@dataclass(frozen=True)
class Deviations:
    """The QP's bounds and cost, and where their deviation form goes.

    Attributes
    ----------
    zbar : array (n,)
        The nominal.
    q, l, u : arrays
        Linear cost (n,) and row bounds (m,) in ``z``.
    q_dev, l_dev, u_dev : arrays
        Written with the same in ``d``.
    shift : array (m,)
        Scratch: ``A zbar``.
    """

    zbar: Array
    q: Array
    l: Array
    u: Array
    q_dev: Array
    l_dev: Array
    u_dev: Array
    shift: Array


def csc_times(data: Array, indices: Any, columns: IntArray, x: Array, rows: int) -> Array:
    """``M @ x`` for a CSC matrix M given by its values, row indices and each entry's column,
    in scipy's order (column by column, each product rounded, then added into its row), so to
    the last bit; without scipy's product, whose call keeps a block of memory every few
    hundred calls (scipy 1.17: ``tests/test_allocation.py``).

    Parameters
    ----------
    data, indices : arrays (nnz,)
        The values and their rows.
    columns : array (nnz,) of intp
        Each entry's column.
    x : array (n,)
        The vector.
    rows : int
        M's rows.
    """
    return np.asarray(np.bincount(indices, weights=data * x[columns], minlength=rows), float)


def entry_columns(M: sparse.csc_matrix) -> IntArray:
    """Each stored entry's column (nnz,) of the CSC matrix ``M``.

    Parameters
    ----------
    M : scipy.sparse.csc_matrix
        The matrix.
    """
    return np.repeat(np.arange(M.shape[1]), np.diff(M.indptr))


def assemble(
    lay: SparseLayout, cuts: Cuts, dev: Deviations, a_data: Array, columns: tuple[Any, Any]
) -> None:
    """Write the cut slots and the Jacobians into ``lay.values``, gather them into ``a_data``
    (CSC order), and fill the deviation form, in numpy and scipy.

    Parameters
    ----------
    lay : SparseLayout
        The layout; its :attr:`~SparseLayout.jac_A`, :attr:`~SparseLayout.jac_B` hold this
        step's Jacobians.
    cuts : Cuts
        The slots.
    dev : Deviations
        Bounds, cost and their deviation form.
    a_data : array (nnz,)
        A's values in CSC order, written.
    columns : (array, array)
        Each entry's column in P and in A (:func:`entry_columns`).
    """
    lay.store_jacobians()
    used = np.isfinite(cuts.offset)
    vals = lay.obs_values
    vals[..., :2] = cuts.normal * used[..., None]
    cuts.lower[:] = np.where(used, cuts.offset, cuts.empty)
    if cuts.steady:
        vals[..., 2] = used
    cuts.ids[~used] = -1
    lay.a_data(out=a_data)
    P, A = lay.P, lay.A
    np.add(dev.q, csc_times(P.data, P.indices, columns[0], dev.zbar, lay.n), out=dev.q_dev)
    shift = csc_times(a_data, A.indices, columns[1], dev.zbar, lay.m)
    np.subtract(dev.l, shift, out=dev.l_dev)
    np.subtract(dev.u, shift, out=dev.u_dev)


def arguments(lay: SparseLayout, cuts: Cuts, dev: Deviations, a_data: Array) -> tuple[Any, ...]:
    """The arguments of :func:`linmpc.compiled.assembly.assemble_loop` for one tracker: views of its
    arrays, made once.

    Parameters
    ----------
    lay, cuts, dev, a_data
        As for :func:`assemble`.
    """
    P: sparse.csc_matrix = lay.P

    def index(a: Any) -> Any:
        return np.ascontiguousarray(a, dtype=np.int32)  # scipy's own dtype while it fits

    return (
        lay.jac_A,
        lay.jac_B,
        lay.dyn_values,
        cuts.normal,
        cuts.offset,
        cuts.empty,
        cuts.steady,
        lay.obs_values,
        cuts.lower,
        cuts.ids,
        lay.values,
        lay.perm,
        a_data,
        P.data,
        index(P.indices),
        index(P.indptr),
        index(lay.A.indices),
        index(lay.A.indptr),
        dev.zbar,
        dev.q,
        dev.l,
        dev.u,
        dev.q_dev,
        dev.l_dev,
        dev.u_dev,
        dev.shift,
    )


class Assembler:
    """One tracker's :func:`assemble`: compiled (``kernel``, :func:`linmpc.compiled.kernels.get`) or
    in numpy, over the same arrays.

    Parameters
    ----------
    lay : SparseLayout
        The layout.
    cuts : Cuts
        The cut slots.
    dev : Deviations
        Bounds, cost and their deviation form.
    a_data : array (nnz,)
        A's values in CSC order.
    kernel : function, optional
        :func:`linmpc.compiled.assembly.assemble_loop` compiled; None: numpy.
    """

    def __init__(
        self, lay: SparseLayout, cuts: Cuts, dev: Deviations, a_data: Array, kernel: Any = None
    ) -> None:
        self._lay, self._cuts, self._dev, self._a_data = lay, cuts, dev, a_data
        self.kernel = kernel
        self._args = arguments(lay, cuts, dev, a_data)
        self._columns = entry_columns(lay.P), entry_columns(lay.A)

    def __call__(self) -> None:
        """Assemble this step's QP (see :func:`assemble`)."""
        if self.kernel is not None:
            self.kernel(*self._args)
        else:
            assemble(self._lay, self._cuts, self._dev, self._a_data, self._columns)
