"""The condensed formulation: eliminate the states, keep a dense QP in the inputs and slacks.

The sparse QP's equality rows (the initial state and the linearised dynamics) give the states as
an affine map of the other variables, ``s = T w + t``. Substituting it leaves a dense QP in
``w = (u, sigma)`` with the sparse QP's inequality rows, which dense active-set solvers (daqp,
quadprog, ProxQP dense) handle well for short horizons. It is built from the sparse QP's values
at every step, so both formulations describe exactly the same problem.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import linalg, sparse

from linmpc.qp.layout import SparseLayout

Array = NDArray[np.float64]


def _dense_pattern(rows: int, cols: int) -> sparse.csc_matrix:
    """A CSC matrix whose every entry is structural (values 1)."""
    indptr = np.arange(cols + 1, dtype=np.int32) * rows
    indices = np.tile(np.arange(rows, dtype=np.int32), cols)
    return sparse.csc_matrix((np.ones(rows * cols), indices, indptr), shape=(rows, cols))


class Condenser:
    """Condense the QP of a :class:`~linmpc.qp.layout.SparseLayout` at every step.

    Parameters
    ----------
    layout : SparseLayout
        The sparse QP whose values are condensed.

    Attributes
    ----------
    P, A : scipy.sparse.csc_matrix
        Dense patterns of the condensed Hessian (nw x nw) and constraints (m_in x nw).
    """

    def __init__(self, layout: SparseLayout) -> None:
        lay = self.layout = layout
        self.eq_rows = np.r_[lay.r_init.start : lay.r_dyn.stop]
        self.in_rows = np.r_[lay.r_dyn.stop : lay.m]
        self.ns = lay.n_states
        self.nw = lay.n - lay.n_states
        self.P = _dense_pattern(self.nw, self.nw)
        self.A = _dense_pattern(self.in_rows.size, self.nw)
        self._P_full = layout.P.toarray()
        self._A_pattern = layout.A
        self.M = np.zeros((lay.n, self.nw))
        self.M[self.ns :, :] = np.eye(self.nw)
        self.m0 = np.zeros(lay.n)

    def condense(
        self,
        q: Array,
        A_data: Array,
        l: Array,
        u: Array,
    ) -> tuple[Array, Array, Array, Array, Array]:
        """The condensed QP's values from the sparse QP's.

        Returns
        -------
        P_data, q_c, A_data_c, l_c, u_c : ndarray
            Values in the CSC order of :attr:`P` and :attr:`A` (column-major), and the
            condensed linear cost and row bounds.
        """
        A = sparse.csc_matrix(
            (A_data, self._A_pattern.indices, self._A_pattern.indptr), shape=self._A_pattern.shape
        ).toarray()
        E = A[self.eq_rows]
        e = u[self.eq_rows]
        E_s, E_w = E[:, : self.ns], E[:, self.ns :]
        lu = linalg.lu_factor(E_s, check_finite=False)
        self.M[: self.ns] = -linalg.lu_solve(lu, E_w, check_finite=False)
        self.m0[: self.ns] = linalg.lu_solve(lu, e, check_finite=False)
        PM = self._P_full @ self.M
        H = self.M.T @ PM
        H = 0.5 * (H + H.T)
        q_c = self.M.T @ (self._P_full @ self.m0 + q)
        A_in = A[self.in_rows]
        A_c = A_in @ self.M
        shift = A_in @ self.m0
        return (
            H.ravel(order="F"),
            q_c,
            A_c.ravel(order="F"),
            l[self.in_rows] - shift,
            u[self.in_rows] - shift,
        )

    def expand(self, w: Array) -> Array:
        """The sparse decision vector z for a condensed solution w."""
        return np.asarray(self.M @ w + self.m0)
