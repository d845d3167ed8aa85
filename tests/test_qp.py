"""The sparse QP against the formulation written out by hand (docs/concepts/qp.md)."""

from __future__ import annotations

import numpy as np
import pytest

from linmpc import LTVTracker, Reference
from linmpc.models.weights import QPWeights
from linmpc.qp.layout import SparseLayout, stage_scale

ENERGY = 0.3
W = QPWeights(
    state=np.array([3.0, 2.0, 0.5]),
    terminal=np.array([7.0, 6.0, 1.5]),
    input=np.array([1.2, 0.7]),
    rate=np.array([0.4, 0.9]),
    energy_state=np.zeros(3),
    energy_input=np.array([ENERGY, 0.0]),
    slack_l1=50.0,
    slack_l2=4.0,
)


def euler_jacobians(s, u, dt):
    """The unicycle's Euler Jacobians, written out by hand."""
    th, v = s[2], u[0]
    A = np.array([[1.0, 0.0, -dt * v * np.sin(th)], [0.0, 1.0, dt * v * np.cos(th)], [0, 0, 1]])
    B = np.array([[dt * np.cos(th), 0.0], [dt * np.sin(th), 0.0], [0.0, dt]])
    return A, B


def hand_cost(z, lay, ref_s, ref_u, u_prev):
    s, u, sig = lay.split(z)
    J = 0.0
    for k in range(lay.N):
        e = s[k] - ref_s[k]
        J += e @ np.diag(W.state) @ e
        du = u[k] - ref_u[k]
        J += du @ np.diag(W.input) @ du + ENERGY * u[k, 0] ** 2
        prev = u_prev if k == 0 else u[k - 1]
        J += (u[k] - prev) @ np.diag(W.rate) @ (u[k] - prev)
    e = s[lay.N] - ref_s[lay.N]
    J += e @ np.diag(W.terminal) @ e
    scale = stage_scale(lay.N)[:, None]
    J += W.slack_l1 * (scale * sig).sum() + W.slack_l2 * (scale * sig**2).sum()
    return J


@pytest.mark.parametrize("N", [1, 2, 7])
def test_hessian_and_linear_term_match_hand_cost(N):
    lay = SparseLayout(N, 2, W, 0.1)
    rng = np.random.default_rng(N)
    ref_s = rng.normal(size=(N + 1, 3))
    ref_u = rng.normal(size=(N, 2))
    u_prev = rng.normal(size=2)
    # The tracker's q for this reference, built the way the tracker builds it.
    ref = Reference(np.vstack([ref_s, ref_s[-1:]]), np.vstack([ref_u, np.zeros((2, 2))]), 0.1)
    tr = LTVTracker(
        ref,
        horizon=N,
        obstacle_slots=2,
        state_weights=tuple(W.state),
        terminal_factor=1.0,
        input_weights=tuple(W.input),
        rate_weights=tuple(W.rate),
        energy_weight=ENERGY,
        slack_l1=W.slack_l1,
        slack_l2=W.slack_l2,
    )
    # Use the hand weights' terminal (not a multiple of Q) through a layout of our own.
    tr._q_factor[-1] = -2.0 * W.terminal  # the linear cost's factor, -2 Q
    tr._applied = u_prev
    tr._fill_cost(ref_s, ref_u)  # the absolute form, before the shift to deviations
    q = tr._q
    P = lay.P.toarray()
    assert np.allclose(P, P.T)
    z0 = np.zeros(lay.n)
    const = hand_cost(z0, lay, ref_s, ref_u, u_prev)
    for _ in range(5):
        z = rng.normal(size=lay.n)
        assert 0.5 * z @ P @ z + q @ z + const == pytest.approx(
            hand_cost(z, lay, ref_s, ref_u, u_prev), rel=1e-10
        )


def test_plan_obeys_the_linearised_dynamics():
    ref = Reference.from_path([[0, 0], [6, 0], [6, 6]], 0.1)
    tr = LTVTracker(ref, linearize="reference", horizon=15)
    t = 5.0
    u, rec = tr.step(ref.state_at(t) + np.array([0.2, -0.1, 0.05]), t)
    ref_s, ref_u = ref.window(t, 15)
    for k in range(15):
        A, B = euler_jacobians(ref_s[k], ref_u[k], 0.1)
        c = ref_s[k] + 0.1 * np.array(
            [ref_u[k, 0] * np.cos(ref_s[k, 2]), ref_u[k, 0] * np.sin(ref_s[k, 2]), ref_u[k, 1]]
        )
        c = c - A @ ref_s[k] - B @ ref_u[k]
        pred = A @ rec.states[k] + B @ rec.inputs[k] + c
        np.testing.assert_allclose(rec.states[k + 1], pred, atol=1e-4)
    np.testing.assert_allclose(u, rec.inputs[0])


def test_pattern_is_fixed_whatever_the_values():
    lay = SparseLayout(10, 3, W, 0.1)
    indices, indptr = lay.A.indices.copy(), lay.A.indptr.copy()
    expected = 3 + 11 * 10 + 2 * 10 + 8 * 10 + 40 + 3 * 30
    assert lay.A.nnz == expected
    lay.values[:] = 0.0  # every value zero: the pattern must not lose an entry
    data = lay.a_data()
    assert data.shape == (expected,)
    np.testing.assert_array_equal(lay.A.indices, indices)
    np.testing.assert_array_equal(lay.A.indptr, indptr)
    lay.values[:] = np.arange(expected)
    dense_from_values = np.zeros((lay.m, lay.n))
    coo = lay.A.tocoo()
    dense_from_values[coo.row, coo.col] = lay.a_data()
    # Each natural-order value lands at a distinct place.
    assert len(np.unique(dense_from_values[coo.row, coo.col])) == expected
