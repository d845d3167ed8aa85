"""The condensed formulation: eliminate the states, keep a dense QP in the inputs and slacks.

The sparse QP's equality rows (the initial state and the linearised dynamics) give the states as
an affine map of the inputs, ``s = T u + f``, by the forward recursion ``T_{k+1} = A_k T_k +
[.. B_k ..]``, ``f_{k+1} = A_k f_k + c_k`` on the model's Jacobians: N small products, no matrix
inversion. Substituting it
leaves a dense QP in ``w = (u, sigma)`` with the sparse QP's inequality rows, which dense
active-set solvers (daqp, quadprog, ProxQP dense) handle well for short horizons. It is built
from the sparse QP's values at every step, so both formulations describe the same problem.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from linmpc.qp.layout import SparseLayout

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _dense_pattern(rows: int, cols: int) -> sparse.csc_matrix:
    """A CSC matrix whose every entry is structural (values 1)."""
    indptr = np.arange(cols + 1, dtype=np.int32) * rows
    indices = np.tile(np.arange(rows, dtype=np.int32), cols)
    return sparse.csc_matrix((np.ones(rows * cols), indices, indptr), shape=(rows, cols))


def _block(
    ids: sparse.csc_matrix, rows: IntArray, cols: IntArray
) -> tuple[sparse.csr_matrix, IntArray]:
    """The (rows, cols) block of a pattern as CSR, and each entry's position in ``ids.data``."""
    sub = sparse.csr_matrix(ids.tocsr()[rows][:, cols])
    sub.sort_indices()
    pos = np.rint(sub.data).astype(np.int64) - 1
    return sub, pos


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
        N = lay.N
        self.in_rows = np.r_[lay.r_dyn.stop : lay.m].astype(np.int64)
        self.ns, self.nu = lay.n_states, lay.n_inputs
        self.nw = lay.n - lay.n_states
        self.P = _dense_pattern(self.nw, self.nw)
        self.A = _dense_pattern(self.in_rows.size, self.nw)
        ids = sparse.csc_matrix(
            (np.arange(1, lay.A.nnz + 1, dtype=float), lay.A.indices, lay.A.indptr), lay.A.shape
        )
        self._A_s, self._s_pos = _block(ids, self.in_rows, np.arange(self.ns))
        self._A_w, self._w_pos = _block(ids, self.in_rows, np.arange(self.ns, lay.n))
        P = lay.P.toarray()
        self._p_s = np.diag(P)[: self.ns].copy()  # the state block of P is diagonal
        self._H = P[self.ns :, self.ns :].copy()
        self._H_uu0 = self._H[: self.nu, : self.nu].copy()
        model = lay.model
        self._a_rows, self._a_cols = np.array(model.a_pattern, dtype=np.int64).T
        self._b_rows, self._b_cols = np.array(model.b_pattern, dtype=np.int64).T
        self._Ak = np.zeros((N, lay.nx, lay.nx))
        self._Bk = np.zeros((N, lay.nx, lay.nu))
        self.T = np.zeros((N + 1, lay.nx, N, lay.nu))
        self.f = np.zeros(self.ns)
        self._A_c = np.zeros((self.in_rows.size, self.nw))

    def _state_map(self, l: Array) -> None:
        """T and f of ``s = T u + f`` from the Jacobians and the equality rows' rhs."""
        lay = self.layout
        N, nx = lay.N, lay.nx
        self._Ak[:, self._a_rows, self._a_cols] = lay.jac_A
        self._Bk[:, self._b_rows, self._b_cols] = lay.jac_B
        c = l[lay.r_dyn].reshape(N, nx)
        T = self.T
        f = self.f.reshape(N + 1, nx)
        f[0] = l[lay.r_init]
        for k in range(N):
            T[k + 1, :, :k] = np.einsum("ij,jkl->ikl", self._Ak[k], T[k, :, :k])
            T[k + 1, :, k] = self._Bk[k]
            f[k + 1] = self._Ak[k] @ f[k] + c[k]

    def condense(
        self, q: Array, A_data: Array, l: Array, u: Array
    ) -> tuple[Array, Array, Array, Array, Array]:
        """The condensed QP's values from the sparse QP's (whose layout views hold A's values).

        Parameters
        ----------
        q : array (n,)
            Linear cost of the sparse QP.
        A_data : array (nnz,)
            Values of the sparse QP's A, in its CSC order.
        l, u : array (m,)
            Row bounds of the sparse QP.

        Returns
        -------
        P_data, q_c, A_data_c, l_c, u_c : ndarray
            Values in the CSC order of :attr:`P` and :attr:`A` (column-major), and the
            condensed linear cost and row bounds.
        """
        self._state_map(l)
        T = self.T.reshape(self.ns, self.nu)
        TP = T.T * self._p_s[None, :]
        H = self._H
        H[: self.nu, : self.nu] = self._H_uu0 + TP @ T
        q_c = q[self.ns :].copy()
        q_c[: self.nu] += TP @ self.f + T.T @ q[: self.ns]
        A_s = self._A_s
        A_s.data = A_data[self._s_pos]
        A_w = self._A_w
        A_w.data = A_data[self._w_pos]
        A_c = self._A_c
        A_c[:] = A_w.toarray()
        A_c[:, : self.nu] += A_s @ T
        shift = A_s @ self.f
        return (
            H.ravel(order="F"),
            q_c,
            A_c.ravel(order="F"),
            l[self.in_rows] - shift,
            u[self.in_rows] - shift,
        )

    def expand(self, w: Array) -> Array:
        """The sparse decision vector z for a condensed solution w.

        Parameters
        ----------
        w : array
            A solution of the condensed QP (inputs and slacks).
        """
        z = np.empty(self.layout.n)
        z[: self.ns] = self.T.reshape(self.ns, self.nu) @ w[: self.nu] + self.f
        z[self.ns :] = w
        return z
