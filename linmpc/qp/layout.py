"""Index maps and the fixed sparsity pattern of the sparse (multiple-shooting) QP.

Decision vector ``z = (s_0 .. s_N, u_0 .. u_{N-1}, sigma)`` with the model's states ``s_k``
(``nx`` each, the pose (x, y, theta) first), its inputs ``u_k`` (``nu`` each) and, for each stage
1..N, ``M + 1`` slacks: one per obstacle slot, then one for the arena box.

Rows of ``l <= A z <= u``, in order:

* ``init``  (nx): ``s_0 = measured state``
* ``dyn``   (nx N): ``s_{k+1} - A_k s_k - B_k u_k = c_k``
* ``ubox``  (nu N): the model's input bounds
* ``srow``  (nc N): the model's linear state rows ``|C s_k| <= h``, k = 1..N (none for the unicycle)
* ``rate``  (nu N, if the model limits input rates): ``u_k - u_{k-1}``, ``u_0`` for k = 0
* ``pbox``  (4N): ``x_k + sigma_k >= xmin``, ``x_k - sigma_k <= xmax``, the same for y
* ``sbox``  (N(M+1)): ``sigma >= 0``
* ``obs``   (NM): ``n' p_k + sigma_kj >= b_kj``

With the progress reference (:mod:`linmpc.reference.progress`) the vector goes on with the progress
block ``(theta_0 .. theta_N, nu_0 .. nu_{N-1}, e_1 .. e_N)``: the path parameter in metres, its
speed in m/s, and each stage's contouring and lag errors ``e_k = (c_k, l_k)`` in metres; and the
rows go on with

* ``pinit`` (1): ``theta_0 = the robot's progress``
* ``pdyn``  (N): ``theta_{k+1} - theta_k - dt nu_k = 0``
* ``pbox``  (2N): ``0 <= nu_k <= v_max``, ``theta_k <= length`` (k = 1..N)
* ``err``   (2N): ``c_k - n_k' p_k = -n_k' pbar_k`` and
  ``l_k - t_k' p_k + theta_k = thetabar_k - t_k' pbar_k``, with the path's unit tangent ``t_k``
  and normal ``n_k`` at the nominal progress ``thetabar_k`` (point ``pbar_k``) of stage k.

Every structural non-zero of A keeps its place whatever its value, so one step differs from the
next only in the value arrays. The values are written in a natural order (``values``, with views
``dyn_values`` and ``obs_values``) and gathered into CSC order by one permutation.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from linmpc.models import Model, Unicycle
from linmpc.models.weights import ProgressWeights, QPWeights

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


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
        Step in seconds (the constant entries of the model's Jacobians).
    model : Model
        The robot model; the unicycle by default.
    v_max, w_max : float
        The robot's speed and turn-rate limits (for the model's state rows, if it has any).
    progress : ProgressWeights, optional
        With these, the progress block (the progress reference's columns and rows).
    """

    def __init__(
        self,
        horizon: int,
        slots: int,
        weights: QPWeights,
        dt: float,
        model: Model | None = None,
        v_max: float = 0.0,
        w_max: float = 0.0,
        progress: ProgressWeights | None = None,
    ) -> None:
        N, M = horizon, slots
        self.model = model = Unicycle() if model is None else model
        nx, nu = self.nx, self.nu = model.nx, model.nu
        self.N, self.M, self.dt = N, M, dt
        self.row_matrix, self.row_bounds = model.state_rows(v_max, w_max)
        self.has_rate = model.rate_bounds(dt) is not None
        self.n_states = nx * (N + 1)
        self.n_inputs = nu * N
        self.n_slacks = N * (M + 1)
        self.progress = progress
        self.n_progress = 0 if progress is None else 4 * N + 1
        self.u_start = self.n_states
        self.s_start = self.n_states + self.n_inputs
        self.p_start = self.s_start + self.n_slacks
        self.n = self.p_start + self.n_progress
        # The progress block's columns: theta (N + 1), nu (N), then (c, l) per stage.
        self.c_theta = slice(self.p_start, self.p_start + N + 1)
        self.c_nu = slice(self.c_theta.stop, self.c_theta.stop + N)
        self.c_err = slice(self.c_nu.stop, self.c_nu.stop + 2 * N)
        nc = len(self.row_bounds)
        rows = [nx, nx * N, nu * N, nc * N, nu * N if self.has_rate else 0]
        rows += [4 * N, N * (M + 1), N * M]
        rows += [0] * 4 if progress is None else [1, N, 2 * N, 2 * N]
        offsets = np.concatenate([[0], np.cumsum(rows)])
        (
            self.r_init,
            self.r_dyn,
            self.r_ubox,
            self.r_srow,
            self.r_rate,
            self.r_pbox,
            self.r_sbox,
            self.r_obs,
            self.r_pinit,
            self.r_pdyn,
            self.r_pbnd,
            self.r_err,
        ) = (slice(int(a), int(b)) for a, b in itertools.pairwise(offsets))
        self.m = int(offsets[-1])
        self.P = self._hessian(weights)
        self.A, self.perm, self.values = self._constraints()
        n_a, n_b = len(model.a_pattern), len(model.b_pattern)
        per_stage = n_a + nx + n_b
        self.dyn_values = self.values[nx : nx + per_stage * N].reshape(N, per_stage)
        # The Jacobians' values as the model fills them; -A_k and -B_k go into the rows.
        a0, b0 = model.jacobian_constants(dt)
        self.jac_A = np.tile(a0, (N, 1))
        self.jac_B = np.tile(b0, (N, 1))
        self.obs_values = self.values[self._obs_at : self._obs_at + 3 * N * M].reshape(N, M, 3)
        # Per stage: the contouring row's (-n_x, -n_y) and the lag row's (-t_x, -t_y).
        n_err = 0 if progress is None else N
        self.err_values = self.values[self._err_at : self._err_at + 4 * n_err].reshape(n_err, 2, 2)
        # Where the progress block's varying rows and columns start, for its compiled fill.
        starts = (self.r_err, self.r_pinit, self.r_pbnd, self.c_nu, self.c_theta, self.c_err)
        self._progress_at = np.array([r.start for r in starts], dtype=np.int64)
        self._progress_at[2] += N  # the progress's upper bounds follow the path speed's

    # Index maps ------------------------------------------------------------------------------
    def state(self, k: int | IntArray, i: int | IntArray) -> IntArray:
        """Column of state component ``i`` (0 x, 1 y, 2 theta, then the model's) at stage
        ``k`` (0..N).

        Parameters
        ----------
        k : int
            Stage, 0..N.
        i : int
            Component, 0..nx-1.
        """
        return np.asarray(self.nx * np.asarray(k) + np.asarray(i), dtype=np.int64)

    def input(self, k: int | IntArray, j: int | IntArray) -> IntArray:
        """Column of input component ``j`` (for the unicycle 0 v, 1 w) at stage ``k`` (0..N-1).

        Parameters
        ----------
        k : int
            Stage, 0..N-1.
        j : int
            Component, 0..nu-1.
        """
        return np.asarray(self.u_start + self.nu * np.asarray(k) + np.asarray(j), dtype=np.int64)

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
        """Views of ``z`` as states (N+1, nx), inputs (N, nu) and slacks (N, M + 1).

        Parameters
        ----------
        z : array (n,)
            A decision vector.
        """
        return (
            z[: self.n_states].reshape(self.N + 1, self.nx),
            z[self.u_start : self.s_start].reshape(self.N, self.nu),
            z[self.s_start : self.p_start].reshape(self.N, self.M + 1),
        )

    # Pattern ---------------------------------------------------------------------------------
    def _hessian(self, w: QPWeights) -> sparse.csc_matrix:
        N, nu = self.N, self.nu
        diag = np.zeros(self.n)
        diag[: self.nx * N] = np.tile(w.state + w.energy_state, N)
        diag[self.nx * N : self.n_states] = w.terminal
        r = w.input + w.energy_input
        rate = w.rate
        # Rate terms: (u_0 - u_prev) and (u_k - u_{k-1}) for k = 1..N-1.
        rate_diag = np.tile(rate, N) * np.r_[np.full(nu * (N - 1), 2.0), np.ones(nu)]
        rate_diag[:nu] = rate * (2.0 if N > 1 else 1.0)
        diag[self.u_start : self.s_start] = np.tile(r, N) + rate_diag
        diag[self.s_start : self.p_start] = w.slack_l2 * np.repeat(
            stage_scale(N, w.first_stage), self.M + 1
        )
        pw = self.progress
        if pw is not None:
            diag[self.c_nu] = pw.speed
            end = np.ones(N)
            end[-1] = pw.terminal_factor
            diag[self.c_err] = (np.array([pw.contour, pw.lag])[None, :] * end[:, None]).ravel()
        cols = self.input(np.arange(1, N)[:, None], np.arange(nu)[None, :]).ravel()
        off = -np.tile(rate, N - 1)
        H = sparse.diags(diag, format="coo")
        if N > 1:
            off_m = sparse.coo_matrix((off, (cols - nu, cols)), shape=(self.n, self.n))
            H = H + off_m + off_m.T
        return sparse.csc_matrix(2.0 * H)

    def _dyn_pattern(self) -> tuple[IntArray, IntArray, Array]:
        """Rows, columns and constant values of the dynamics block.

        Per stage k, in order: the entries of ``-A_k`` (the model's ``a_pattern``), the
        identity on ``s_{k+1}``, the entries of ``-B_k`` (``b_pattern``). The Jacobians'
        varying entries are filled at every step (:attr:`jac_A`, :attr:`jac_B`).
        """
        N, nx, model = self.N, self.nx, self.model
        k = np.arange(N)[:, None]
        a_rows, a_cols = np.array(model.a_pattern, dtype=np.int64).T
        b_rows, b_cols = np.array(model.b_pattern, dtype=np.int64).T
        row0 = self.r_dyn.start + nx * k
        rows = np.hstack([row0 + a_rows, row0 + np.arange(nx), row0 + b_rows])
        cols = np.hstack(
            [self.state(k, a_cols), self.state(k + 1, np.arange(nx)), self.input(k, b_cols)]
        )
        a0, b0 = model.jacobian_constants(self.dt)
        const = np.concatenate([-a0, np.ones(nx), -b0])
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

        nx, nu = self.nx, self.nu
        add(np.arange(nx), np.arange(nx), np.ones(nx))
        add(*self._dyn_pattern())
        add(
            np.arange(self.r_ubox.start, self.r_ubox.stop),
            np.arange(self.u_start, self.s_start),
            np.ones(nu * N),
        )
        C = self.row_matrix
        ci, cj = np.nonzero(C)
        kk = np.arange(1, N + 1)[:, None]
        add(self.r_srow.start + len(C) * (kk - 1) + ci, self.state(kk, cj), np.tile(C[ci, cj], N))
        if self.has_rate:
            j = np.arange(self.r_rate.start, self.r_rate.stop)
            add(j, np.arange(self.u_start, self.s_start), np.ones(nu * N))
            add(j[nu:], np.arange(self.u_start, self.s_start - nu), -np.ones(nu * (N - 1)))
        box_rows = (self.r_pbox.start + 4 * (kk - 1) + np.arange(4)[None, :]).repeat(2, axis=1)
        xy = self.state(kk, np.array([0, 0, 1, 1])[None, :])
        sig = np.broadcast_to(self.slack(kk, M), (N, 4))
        box_cols = np.stack([xy, sig], axis=2).reshape(N, 8)
        add(box_rows, box_cols, np.tile([1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0], N))
        add(
            np.arange(self.r_sbox.start, self.r_sbox.stop),
            np.arange(self.s_start, self.p_start),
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
        self._obs_at = sum(len(v) for v in parts_v)
        add(obs_row, obs_col, obs_val)
        self._err_at = sum(len(v) for v in parts_v)
        if self.progress is not None:
            self._progress_pattern(add)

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

    def _progress_pattern(self, add: Any) -> None:
        """The progress block's entries: the path parameter's rows and the error rows."""
        N, dt = self.N, self.dt
        theta = np.arange(self.c_theta.start, self.c_theta.stop)
        nu = np.arange(self.c_nu.start, self.c_nu.stop)
        err = np.arange(self.c_err.start, self.c_err.stop).reshape(N, 2)
        kk = np.arange(1, N + 1)
        # The error rows' varying entries first (err_values), then their constant ones.
        rows = self.r_err.start + 2 * (kk - 1)[:, None, None] + np.arange(2)[None, :, None]
        xy = np.broadcast_to(self.state(kk[:, None, None], np.arange(2)[None, None, :]), (N, 2, 2))
        add(np.broadcast_to(rows, (N, 2, 2)), xy, np.zeros((N, 2, 2)))
        add(rows[:, :, 0], err, np.ones((N, 2)))
        add(rows[:, 1, 0], theta[1:], np.ones(N))
        add([self.r_pinit.start], [theta[0]], [1.0])
        pdyn = np.arange(self.r_pdyn.start, self.r_pdyn.stop)
        add(pdyn, theta[1:], np.ones(N))
        add(pdyn, theta[:-1], -np.ones(N))
        add(pdyn, nu, np.full(N, -dt))
        add(np.arange(self.r_pbnd.start, self.r_pbnd.start + N), nu, np.ones(N))
        add(np.arange(self.r_pbnd.start + N, self.r_pbnd.stop), theta[1:], np.ones(N))

    def fill_progress(
        self,
        theta: Array,
        points: Array,
        tangents: Array,
        target: Array,
        length: float,
        states: Array,
        into: tuple[Array, Array, Array, Array],
        kernel: Any = None,
    ) -> None:
        """Write one step's progress block: the robot's progress, the path's end, each
        stage's contouring and lag rows, the path speed's target, and the block's nominal.

        Parameters
        ----------
        theta : array (N + 1,)
            Nominal progress, metres; ``theta[0]`` the robot's.
        points, tangents : array (N, 2)
            The path's points (metres) and unit tangents at stages 1..N's nominal progress.
        target : array (N,)
            The path speed's target, m/s.
        length : float
            The path's length, metres.
        states : array (N + 1, nx)
            The nominal states, C-ordered; the position leads each, metres.
        into : (l, u, q, zbar)
            The row bounds, the linear cost and the nominal decision vector, written in place.
        kernel : function, optional
            :func:`linmpc.compiled.progress.progress_rows_loop` compiled
            (:func:`linmpc.compiled.kernels.get`), to write the same numbers in one call.
        """
        assert self.progress is not None
        l, u, q, zbar = into
        N = self.N
        if kernel is not None:
            kernel(
                theta,
                points,
                tangents,
                target,
                length,
                states,
                self.err_values,
                *into,
                self._progress_at,
                self.progress.speed,
                self.dt,
            )
            return
        nominal = states[1:, :2]
        t, p = tangents, points
        n = np.column_stack([-t[:, 1], t[:, 0]])
        self.err_values[:, 0] = -n
        self.err_values[:, 1] = -t
        rows = np.empty((N, 2))
        rows[:, 0] = -(n * p).sum(axis=1)
        rows[:, 1] = theta[1:] - (t * p).sum(axis=1)
        l[self.r_err] = u[self.r_err] = rows.ravel()
        l[self.r_pinit] = u[self.r_pinit] = theta[0]
        u[self.r_pbnd.start + N : self.r_pbnd.stop] = length
        q[self.c_nu] = -2.0 * self.progress.speed * target
        # The nominal: the progress, and the errors of the nominal states along the path.
        zbar[self.c_theta] = theta
        zbar[self.c_nu] = np.diff(theta) / self.dt
        off = nominal - p
        err = np.column_stack([(n * off).sum(axis=1), (t * off).sum(axis=1)])
        zbar[self.c_err] = err.ravel()

    def store_jacobians(self) -> None:
        """Write :attr:`jac_A` and :attr:`jac_B`, negated, into the dynamics rows' values."""
        n_a, nx = self.jac_A.shape[1], self.nx
        np.negative(self.jac_A, out=self.dyn_values[:, :n_a])
        np.negative(self.jac_B, out=self.dyn_values[:, n_a + nx :])

    def a_data(self, out: Array | None = None) -> Array:
        """The values of A in CSC order (gathered from :attr:`values`).

        Parameters
        ----------
        out : array (nnz,)
            Filled in place with the values in CSC order.
        """
        return np.take(self.values, self.perm, out=out)
