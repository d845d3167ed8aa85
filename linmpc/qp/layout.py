"""Index maps and the fixed sparsity pattern of the sparse (multiple-shooting) QP.

Decision vector ``z = (s_0 .. s_N, u_0 .. u_{N-1}, sigma)`` with ``s_k = (x, y, theta)``,
``u_k = (v, w)`` and, for each stage 1..N, ``M + 1`` slacks: one per obstacle slot, then one for
the arena box.

Rows of ``l <= A z <= u``, in order:

* ``init``  (3): ``s_0 = measured state``
* ``dyn``   (3N): ``s_{k+1} - A_k s_k - B_k u_k = c_k``
* ``ubox``  (2N): ``|v_k| <= v_max``, ``|w_k| <= w_max``
* ``pbox``  (4N): ``x_k + sigma_k >= xmin``, ``x_k - sigma_k <= xmax``, the same for y
* ``sbox``  (N(M+1)): ``sigma >= 0``
* ``obs``   (NM): ``n' p_k + sigma_kj >= b_kj``

Every structural non-zero of A keeps its place whatever its value, so one step differs from the
next only in the value arrays. The values are written in a natural order (``values``, with views
``dyn_values`` and ``obs_values``) and gathered into CSC order by one permutation.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

DYN_ENTRIES = 11
"""Non-zeros of the three dynamics rows of one stage (see :meth:`SparseLayout._dyn_pattern`)."""


@dataclass(frozen=True)
class QPWeights:
    """Cost weights of the tracking QP (all >= 0, diagonal).

    Attributes
    ----------
    state : (3,)  Q on (x, y, theta) errors, per m^2 and rad^2.
    terminal : (3,)  P on the last stage's error.
    input : (2,)  R on (v - v_ref, w - w_ref).
    rate : (2,)  S on the change of (v, w) from one stage to the next.
    energy : float  weight on v^2 (the paper's kinetic energy, m = 2 kg).
    slack_l1, slack_l2 : float  exact (L1) and quadratic penalty on each obstacle slack; both are
        scaled per stage by :func:`stage_scale`, heavier for the first stages.
    first_stage : float  the factor :func:`stage_scale` starts from at stage 1 (1: no scaling).
    """

    state: tuple[float, float, float]
    terminal: tuple[float, float, float]
    input: tuple[float, float]
    rate: tuple[float, float]
    energy: float
    slack_l1: float
    slack_l2: float
    first_stage: float = 10.0


def stage_scale(horizon: int, first: float = 10.0) -> Array:
    """Per-stage factor (N,) on the slack penalties: ``first`` at stage 1, halving towards 1.

    The near stages decide the input applied now, so their cuts are kept nearly hard, while a
    far stage may give way where the cuts of several obstacles cannot all hold.

    Parameters
    ----------
    horizon : int
        N, the number of stages.
    first : float
        Factor at stage 1 (>= 1).
    """
    k = np.arange(horizon, dtype=float)
    return np.asarray(np.maximum(1.0, first * 0.5**k))


class SparseLayout:
    """Index maps, the constant Hessian and the fixed pattern of A for horizon N, M slots.

    Parameters
    ----------
    horizon : int
        N, the number of steps.
    slots : int
        M, obstacle rows per stage.
    weights : QPWeights
        Cost weights; they fix the Hessian.
    dt : float
        Step in seconds (the constant entries of B).
    """

    def __init__(self, horizon: int, slots: int, weights: QPWeights, dt: float) -> None:
        N, M = horizon, slots
        self.N, self.M, self.dt = N, M, dt
        self.n_states = 3 * (N + 1)
        self.n_inputs = 2 * N
        self.n_slacks = N * (M + 1)
        self.n = self.n_states + self.n_inputs + self.n_slacks
        self.u_start = self.n_states
        self.s_start = self.n_states + self.n_inputs
        rows = [3, 3 * N, 2 * N, 4 * N, N * (M + 1), N * M]
        offsets = np.concatenate([[0], np.cumsum(rows)])
        (self.r_init, self.r_dyn, self.r_ubox, self.r_pbox, self.r_sbox, self.r_obs) = (
            slice(int(a), int(b)) for a, b in itertools.pairwise(offsets)
        )
        self.m = int(offsets[-1])
        self.P = self._hessian(weights)
        self.A, self.perm, self.values = self._constraints()
        n_dyn = DYN_ENTRIES * N
        base = 3
        self.dyn_values = self.values[base : base + n_dyn].reshape(N, DYN_ENTRIES)
        self.obs_values = self.values[self.values.size - 3 * N * M :].reshape(N, M, 3)

    # Index maps ------------------------------------------------------------------------------
    def state(self, k: int | IntArray, i: int | IntArray) -> IntArray:
        """Column of state component ``i`` (0 x, 1 y, 2 theta) at stage ``k`` (0..N).

        Parameters
        ----------
        k : int
            Stage, 0..N.
        i : int
            Component: 0 x, 1 y, 2 theta.
        """
        return np.asarray(3 * np.asarray(k) + np.asarray(i), dtype=np.int64)

    def input(self, k: int | IntArray, j: int | IntArray) -> IntArray:
        """Column of input component ``j`` (0 v, 1 w) at stage ``k`` (0..N-1).

        Parameters
        ----------
        k : int
            Stage, 0..N-1.
        j : int
            Component: 0 for v, 1 for w.
        """
        return np.asarray(self.u_start + 2 * np.asarray(k) + np.asarray(j), dtype=np.int64)

    def slack(self, k: int | IntArray, slot: int | IntArray) -> IntArray:
        """Column of the slack of obstacle ``slot`` (``M``: the arena box) at stage ``k`` (1..N).

        Parameters
        ----------
        k : int
            Stage, 1..N.
        slot : int
            Obstacle slot 0..M-1, or M for the arena box.
        """
        return np.asarray(
            self.s_start + (np.asarray(k) - 1) * (self.M + 1) + np.asarray(slot), dtype=np.int64
        )

    def split(self, z: Array) -> tuple[Array, Array, Array]:
        """Views of ``z`` as states (N+1, 3), inputs (N, 2) and slacks (N, M + 1).

        Parameters
        ----------
        z : array (n,)
            A decision vector.
        """
        return (
            z[: self.n_states].reshape(self.N + 1, 3),
            z[self.u_start : self.s_start].reshape(self.N, 2),
            z[self.s_start :].reshape(self.N, self.M + 1),
        )

    # Pattern ---------------------------------------------------------------------------------
    def _hessian(self, w: QPWeights) -> sparse.csc_matrix:
        N = self.N
        diag = np.zeros(self.n)
        diag[: 3 * N] = np.tile(w.state, N)
        diag[3 * N : self.n_states] = w.terminal
        r = np.array(w.input, dtype=float) + np.array([w.energy, 0.0])
        rate = np.array(w.rate, dtype=float)
        # Rate terms: (u_0 - u_prev) and (u_k - u_{k-1}) for k = 1..N-1.
        rate_diag = np.tile(rate, N) * np.r_[np.full(2 * (N - 1), 2.0), 1.0, 1.0]
        rate_diag[:2] = rate * (2.0 if N > 1 else 1.0)
        diag[self.u_start : self.s_start] = np.tile(r, N) + rate_diag
        diag[self.s_start :] = w.slack_l2 * np.repeat(stage_scale(N, w.first_stage), self.M + 1)
        cols = self.input(np.arange(1, N)[:, None], np.arange(2)[None, :]).ravel()
        off = -np.tile(rate, N - 1)
        H = sparse.diags(diag, format="coo")
        if N > 1:
            off_m = sparse.coo_matrix((off, (cols - 2, cols)), shape=(self.n, self.n))
            H = H + off_m + off_m.T
        return sparse.csc_matrix(2.0 * H)

    def _dyn_pattern(self) -> tuple[IntArray, IntArray, Array]:
        """Rows, columns and constant values of the dynamics block, DYN_ENTRIES per stage.

        Per stage k, in order: x row [x_k, th_k, x_{k+1}, v_k]; y row [y_k, th_k, y_{k+1}, v_k];
        theta row [th_k, th_{k+1}, w_k]. Entries 1, 3, 5, 7 change with the linearisation.
        """
        N = self.N
        k = np.arange(N)[:, None]
        row0 = self.r_dyn.start + 3 * k
        rows = np.hstack([row0.repeat(4, 1), (row0 + 1).repeat(4, 1), (row0 + 2).repeat(3, 1)])
        cols = np.hstack(
            [
                self.state(k, 0),
                self.state(k, 2),
                self.state(k + 1, 0),
                self.input(k, 0),
                self.state(k, 1),
                self.state(k, 2),
                self.state(k + 1, 1),
                self.input(k, 0),
                self.state(k, 2),
                self.state(k + 1, 2),
                self.input(k, 1),
            ]
        )
        const = np.array([-1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0, 1.0, -self.dt])
        return rows.ravel(), cols.ravel(), np.tile(const, N)

    def _constraints(self) -> tuple[sparse.csc_matrix, IntArray, Array]:
        N, M = self.N, self.M
        parts_r: list[IntArray] = []
        parts_c: list[IntArray] = []
        parts_v: list[Array] = []

        def add(r: IntArray, c: IntArray, v: Array) -> None:
            parts_r.append(np.asarray(r, dtype=np.int64).ravel())
            parts_c.append(np.asarray(c, dtype=np.int64).ravel())
            parts_v.append(np.asarray(v, dtype=float).ravel())

        add(np.arange(3), np.arange(3), np.ones(3))
        add(*self._dyn_pattern())
        add(
            np.arange(self.r_ubox.start, self.r_ubox.stop),
            np.arange(self.u_start, self.s_start),
            np.ones(2 * N),
        )
        kk = np.arange(1, N + 1)[:, None]
        box_rows = (self.r_pbox.start + 4 * (kk - 1) + np.arange(4)[None, :]).repeat(2, axis=1)
        xy = self.state(kk, np.array([0, 0, 1, 1])[None, :])
        sig = np.broadcast_to(self.slack(kk, M), (N, 4))
        box_cols = np.stack([xy, sig], axis=2).reshape(N, 8)
        add(box_rows, box_cols, np.tile([1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0], N))
        add(
            np.arange(self.r_sbox.start, self.r_sbox.stop),
            np.arange(self.s_start, self.n),
            np.ones(N * (M + 1)),
        )
        k3 = np.arange(1, N + 1)[:, None, None]
        j3 = np.arange(M)[None, :, None]
        obs_row = (self.r_obs.start + (k3 - 1) * M + j3).repeat(3, axis=2)
        obs_col = np.concatenate(
            [
                np.broadcast_to(self.state(k3, 0), (N, M, 1)),
                np.broadcast_to(self.state(k3, 1), (N, M, 1)),
                self.slack(k3, j3),
            ],
            axis=2,
        )
        obs_val = np.zeros((N, M, 3))
        obs_val[..., 2] = 1.0
        add(obs_row, obs_col, obs_val)

        rows = np.concatenate(parts_r)
        cols = np.concatenate(parts_c)
        values = np.concatenate(parts_v)
        # Build the pattern from entry ids, never from values, so explicit zeros keep their place.
        ids = sparse.csc_matrix(
            (np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=(self.m, self.n)
        )
        if ids.nnz != rows.size:
            raise AssertionError("duplicate entries in the constraint pattern")
        perm = (ids.data - 1).astype(np.int64)
        A = sparse.csc_matrix((values[perm], ids.indices.copy(), ids.indptr.copy()), ids.shape)
        return A, perm, values

    def a_data(self, out: Array | None = None) -> Array:
        """The values of A in CSC order (gathered from :attr:`values`).

        Parameters
        ----------
        out : array (nnz,)
            Filled in place with the values in CSC order.
        """
        return np.take(self.values, self.perm, out=out)
