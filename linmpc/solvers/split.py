"""Split ``l <= A z <= u`` into the forms other solvers take, once for a fixed pattern.

Rows with ``l == u`` become equalities, single-entry rows variable bounds, the rest two-sided
inequalities. The row classes come from the first values seen and the pattern never changes, so
each later step only gathers value arrays through precomputed index maps: no new matrices.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


class RowSplit:
    """Row classes and value maps of one constraint pattern.

    Parameters
    ----------
    A : scipy.sparse.csc_matrix (m, n)
        The constraint pattern (its values are not used).
    l, u : ndarray (m,)
        Row bounds at the first solve; rows with ``l == u`` are taken as equalities for good.
    bounds : bool
        Turn single-entry rows into variable bounds (else they stay inequality rows).
    """

    def __init__(self, A: sparse.csc_matrix, l: Array, u: Array, *, bounds: bool = True):
        m, n = A.shape
        self.n = n
        counts = np.diff(A.tocsr().indptr)
        eq = np.isfinite(l) & (l == u)
        single = (counts == 1) & ~eq if bounds else np.zeros(m, dtype=bool)
        self.eq = np.flatnonzero(eq)
        self.bound = np.flatnonzero(single)
        self.ineq = np.flatnonzero(~eq & ~single)
        ids = sparse.csc_matrix(
            (np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=A.shape
        )
        self.A_eq, self._eq_map = _rows(ids, self.eq)
        self.G, self._ineq_map = _rows(ids, self.ineq)
        # Column and data position of the one entry of each bound row (CSC -> COO keeps order).
        coo = A.tocoo()
        where = np.full(m, -1, dtype=np.int64)
        where[coo.row] = np.arange(A.nnz)
        self._bound_pos = where[self.bound]
        self._bound_col = coo.col[self._bound_pos].astype(np.int64)

    def fill(self, A_data: Array) -> tuple[sparse.csc_matrix, sparse.csc_matrix]:
        """:attr:`A_eq` and :attr:`G` with the values of ``A_data``, written in place.

        Parameters
        ----------
        A_data : array (nnz,)
            Values of A in its CSC order.
        """
        np.take(A_data, self._eq_map, out=self.A_eq.data)
        np.take(A_data, self._ineq_map, out=self.G.data)
        return self.A_eq, self.G

    def box(self, A_data: Array, l: Array, u: Array) -> tuple[Array, Array]:
        """Variable bounds (n,) from the single-entry rows; +-inf where none applies.

        Parameters
        ----------
        A_data : array (nnz,)
            Values of A in its CSC order.
        l, u : array (m,)
            Row bounds.
        """
        lb = np.full(self.n, -np.inf)
        ub = np.full(self.n, np.inf)
        a = A_data[self._bound_pos]
        ok = a != 0.0
        lo_r, hi_r = l[self.bound], u[self.bound]
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(a > 0, lo_r / a, hi_r / a)
            hi = np.where(a > 0, hi_r / a, lo_r / a)
        np.maximum.at(lb, self._bound_col[ok], lo[ok])
        np.minimum.at(ub, self._bound_col[ok], hi[ok])
        return lb, ub


def _rows(ids: sparse.csc_matrix, rows: IntArray) -> tuple[sparse.csc_matrix, IntArray]:
    """The sub-matrix of ``rows`` (CSC, values 1) and, per entry, its position in ``ids.data``."""
    sub = sparse.csc_matrix(ids.tocsr()[rows])
    sub.sort_indices()
    pos = np.rint(sub.data).astype(np.int64) - 1
    sub.data = np.ones_like(sub.data)
    return sub, pos
