"""The condensed formulation: eliminate the states, keep a dense QP in the inputs and slacks.

The sparse QP's equality rows (the initial state and the linearised dynamics) give the states as
an affine map of the inputs, ``s = T u + f``. For the unicycle the map has a closed form: every
A_k is the identity plus a heading column, so products of A_k are sums of those columns and
``T`` comes from cumulative sums, with no matrix inversion and no large products. Substituting it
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
        self._mask = (np.arange(N)[None, :] < np.arange(N + 1)[:, None]).astype(float)
        self.T = np.zeros((N + 1, 3, N, 2))
        self.f = np.zeros(self.ns)
        self._A_c = np.zeros((self.in_rows.size, self.nw))

    def _state_map(self, l: Array) -> None:
        """T and f of ``s = T u + f`` from the dynamics values and the equality rows' rhs."""
        lay = self.layout
        N, dt = lay.N, lay.dt
        dyn = lay.dyn_values
        a = -dyn[:, [1, 5]]  # d(x, y)_{k+1} / d theta_k - 1 (the heading column of A_k)
        b = -dyn[:, [3, 7]]  # d(x, y)_{k+1} / d v_k
        s0 = l[lay.r_init]
        d = l[lay.r_dyn].reshape(N, 3)
        S = np.vstack([np.zeros((1, 2)), np.cumsum(a, axis=0)])
        mask = self._mask
        T = self.T
        T[:, 0:2, :, 0] = (mask[..., None] * b[None, :, :]).transpose(0, 2, 1)
        T[:, 0:2, :, 1] = (dt * mask[..., None] * (S[:, None, :] - S[None, 1:, :])).transpose(
            0, 2, 1
        )
        T[:, 2, :, 1] = dt * mask
        theta = s0[2] + np.concatenate([[0.0], np.cumsum(d[:, 2])])
        step = a * theta[:N, None] + d[:, :2]
        pos = s0[:2] + np.vstack([np.zeros((1, 2)), np.cumsum(step, axis=0)])
        f = self.f.reshape(N + 1, 3)
        f[:, :2] = pos
        f[:, 2] = theta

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
