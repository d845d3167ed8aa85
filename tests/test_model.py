"""The unicycle: Euler as in the paper, the exact plant, and the Jacobians."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import euler_step, exact_step, jacobians, wrap_angle

finite = st.floats(-10, 10)
states = st.tuples(finite, finite, st.floats(-7, 7))
inputs = st.tuples(st.floats(-2, 2), st.floats(-0.8, 0.8))


@settings(max_examples=100)
@given(states, inputs, st.floats(0.01, 0.5))
def test_jacobians_match_finite_differences(s, u, dt):
    A, B = jacobians(s, u, dt)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd = (euler_step(np.add(s, e), u, dt) - euler_step(np.subtract(s, e), u, dt)) / (2 * h)
        np.testing.assert_allclose(A[:, i], fd, atol=1e-6)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (euler_step(s, np.add(u, e), dt) - euler_step(s, np.subtract(u, e), dt)) / (2 * h)
        np.testing.assert_allclose(B[:, j], fd, atol=1e-6)


@settings(max_examples=100)
@given(states, inputs, st.floats(0.01, 1.0))
def test_exact_step_matches_fine_integration(s, u, dt):
    x = np.array(s, dtype=float)
    n = 4000
    for _ in range(n):  # RK-free reference: Euler with a tiny step converges to the flow
        x = euler_step(x, u, dt / n)
    np.testing.assert_allclose(exact_step(s, u, dt), x, atol=2e-3 * max(1.0, abs(u[0]) * dt))


def test_exact_step_closed_forms():
    # Straight line.
    np.testing.assert_allclose(
        exact_step([1, 2, np.pi / 2], [2, 0], 0.5), [1, 3, np.pi / 2], atol=1e-12
    )
    # Quarter circle of radius 1 from the origin heading +x turning left.
    np.testing.assert_allclose(
        exact_step([0, 0, 0], [1, 1], np.pi / 2), [1, 1, np.pi / 2], atol=1e-12
    )
    # Vectorised over a batch.
    out = exact_step(np.zeros((4, 3)), np.tile([1.0, 0.5], (4, 1)), np.array([0.1, 0.2, 0.3, 0.4]))
    assert out.shape == (4, 3)


def test_euler_is_the_papers_formula():
    s, u, dt = np.array([1.0, 2.0, 0.3]), np.array([1.5, -0.2]), 0.1
    expected = s + dt * np.array([u[0] * np.cos(s[2]), u[0] * np.sin(s[2]), u[1]])
    np.testing.assert_allclose(euler_step(s, u, dt), expected)


@given(st.floats(-100, 100))
def test_wrap_angle(a):
    w = float(wrap_angle(a))
    assert -np.pi <= w < np.pi
    assert np.isclose(np.cos(w), np.cos(a)) and np.isclose(np.sin(w), np.sin(a), atol=1e-9)
