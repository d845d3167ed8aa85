"""The robot models: their steps, Jacobians, plants, limits and reference lifts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import ConfigError, DiffDrive, Unicycle, euler_step, exact_step, make_model, wrap_angle
from linmpc.models import MODELS

MODELS_UNDER_TEST = [Unicycle(), Unicycle(accel_max=1.0, angular_accel_max=2.0), DiffDrive()]

finite = st.floats(-10, 10)
states = st.tuples(finite, finite, st.floats(-7, 7))
inputs = st.tuples(st.floats(-2, 2), st.floats(-0.8, 0.8))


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


def random_point(model, rng):
    s = rng.uniform(-3, 3, model.nx)
    s[2] = rng.uniform(-7, 7)
    return s, rng.uniform(-1.5, 1.5, model.nu)


def dense(model, A_vals, B_vals):
    A, B = np.zeros((model.nx, model.nx)), np.zeros((model.nx, model.nu))
    for (i, j), v in zip(model.a_pattern, A_vals, strict=True):
        A[i, j] = v
    for (i, j), v in zip(model.b_pattern, B_vals, strict=True):
        B[i, j] = v
    return A, B


@pytest.mark.parametrize("model", MODELS_UNDER_TEST, ids=lambda m: repr(m))
def test_linearisation_matches_finite_differences_and_is_exact_at_the_nominal(model):
    rng = np.random.default_rng(3)
    dt, h = 0.1, 1e-6
    for _ in range(20):
        s, u = random_point(model, rng)
        A0, B0 = model.jacobian_constants(dt)
        A_vals, B_vals, c = A0[None].copy(), B0[None].copy(), np.zeros((1, model.nx))
        model.linearise(s[None], u[None], dt, np.zeros(1), A_vals, B_vals, c)
        A, B = dense(model, A_vals[0], B_vals[0])
        for i in range(model.nx):
            e = np.zeros(model.nx)
            e[i] = h
            fd = (model.step(s + e, u, dt) - model.step(s - e, u, dt)) / (2 * h)
            np.testing.assert_allclose(A[:, i], fd, atol=1e-6)
        for j in range(model.nu):
            e = np.zeros(model.nu)
            e[j] = h
            fd = (model.step(s, u + e, dt) - model.step(s, u - e, dt)) / (2 * h)
            np.testing.assert_allclose(B[:, j], fd, atol=1e-6)
        np.testing.assert_allclose(A @ s + B @ u + c[0], model.step(s, u, dt), atol=1e-12)


def diffdrive_flow(s, u):
    return np.array([s[3] * np.cos(s[2]), s[3] * np.sin(s[2]), s[4], u[0], u[1]])


@settings(max_examples=50, deadline=None)
@given(
    st.tuples(finite, finite, st.floats(-7, 7), st.floats(-2, 2), st.floats(-1, 1)),
    st.tuples(st.floats(-1, 1), st.floats(-2, 2)),
    st.floats(0.01, 0.5),
)
def test_diffdrive_plant_matches_a_fine_integration(s, u, dt):
    x = np.array(s, dtype=float)
    n = 400
    for _ in range(n):  # classic RK4, an independent integrator
        k1 = diffdrive_flow(x, u)
        k2 = diffdrive_flow(x + 0.5 * dt / n * k1, u)
        k3 = diffdrive_flow(x + 0.5 * dt / n * k2, u)
        k4 = diffdrive_flow(x + dt / n * k3, u)
        x = x + dt / n / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(DiffDrive().plant_step(s, u, dt), x, atol=1e-9)


def test_diffdrive_step_is_second_order_accurate():
    # Halving dt cuts the one-step position error against the plant about eightfold (O(dt^3)).
    m = DiffDrive()
    s, u = np.array([0.0, 0.0, 0.3, 1.5, 0.6]), np.array([0.8, -1.5])
    errors = [np.abs(m.step(s, u, dt) - m.plant_step(s, u, dt)).max() for dt in (0.2, 0.1)]
    assert 6.0 < errors[0] / errors[1] < 10.0
    # The speeds and the heading are exact under constant accelerations.
    np.testing.assert_allclose(m.step(s, u, 0.2)[2:], m.plant_step(s, u, 0.2)[2:], atol=1e-14)


@pytest.mark.parametrize("model", MODELS_UNDER_TEST, ids=lambda m: repr(m))
def test_casadi_step_is_the_same_step(model):
    ca = pytest.importorskip("casadi")
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
    f = ca.Function("f", [x, u], [model.casadi_step(ca, x, u, 0.1)])
    rng = np.random.default_rng(0)
    for _ in range(10):
        s, v = random_point(model, rng)
        np.testing.assert_allclose(np.asarray(f(s, v)).ravel(), model.step(s, v, 0.1), atol=1e-12)


@settings(max_examples=200)
@given(
    st.floats(-2, 2),
    st.floats(-0.78, 0.78),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
)
def test_diffdrive_clip_keeps_every_limit(v, w, u):
    m = DiffDrive()
    left, right = m.wheel_speeds(np.array([0, 0, 0, v, w]))
    if max(abs(left), abs(right)) > m.wheel_speed_max:
        return  # a state outside the limits: nothing to keep
    s = np.array([0.0, 0.0, 0.0, v, w])
    a = m.clip(s, np.array(u), np.zeros(2), 0.1, 2.0, np.pi / 4)
    assert abs(a[0]) <= m.accel_max + 1e-12 and abs(a[1]) <= m.angular_accel_max + 1e-12
    nxt = m.plant_step(s, a, 0.1)
    assert abs(nxt[3]) <= 2.0 + 1e-9 and abs(nxt[4]) <= np.pi / 4 + 1e-9
    assert np.abs(m.wheel_speeds(nxt)).max() <= m.wheel_speed_max + 1e-9
    assert m.violation(np.array([s, nxt]), a[None], 0.1, 2.0, np.pi / 4) <= 1e-9


def test_diffdrive_brake_slows_down_within_the_limits():
    m = DiffDrive()
    s = np.array([0.0, 0.0, 0.0, 1.5, 0.3])
    a = m.clip(s, m.brake(s, 0.1), np.zeros(2), 0.1, 2.0, np.pi / 4)
    np.testing.assert_allclose(a, [-m.accel_max, -m.accel_max * 0.3 / 1.5], atol=1e-12)


def test_unicycle_rate_limits_clip_the_change_of_input():
    m = Unicycle(accel_max=1.0, angular_accel_max=2.0)
    u = m.clip(np.zeros(3), np.array([2.0, -0.7]), np.array([0.5, 0.0]), 0.1, 2.0, np.pi / 4)
    np.testing.assert_allclose(u, [0.6, -0.2])


def test_lift_gives_a_reference_the_diffdrive_step_follows():
    m = DiffDrive()
    poses = np.column_stack([np.arange(6.0), np.zeros(6), np.zeros(6)])
    vel = np.column_stack([np.linspace(0, 1, 5), np.linspace(0, 0.5, 5)])
    states, inputs = m.lift(poses, vel, 0.1)
    assert states.shape == (6, 5) and inputs.shape == (5, 2)
    np.testing.assert_allclose(states[1:, 3:] - states[:-1, 3:], 0.1 * inputs)
    np.testing.assert_allclose(m.velocities(states[:-1], inputs), vel)


def test_the_registry_names_every_model_and_refuses_an_unknown_one():
    assert set(MODELS) == {"unicycle", "diffdrive"}
    assert make_model("diffdrive", wheel_base=0.5).wheel_base == 0.5
    with pytest.raises(ConfigError, match="allowed: diffdrive, unicycle"):
        make_model("tank")
    with pytest.raises(ConfigError, match="wheel_base"):
        make_model("unicycle", wheel_base=0.5)
    with pytest.raises(ConfigError, match=r"robot\.accel_max"):
        DiffDrive(accel_max=-1.0)


def test_one_state_s_euler_step_is_the_array_step_to_the_last_bit():
    """The one-state path of the unicycle's step (floats, the C library's cos and sin) gives
    what the array path gives for the same state in a batch."""
    from linmpc.models.unicycle import euler_step

    rng = np.random.default_rng(3)
    states = rng.normal(0, 10, (5000, 3)) * rng.choice([1e-3, 1.0, 100.0], (5000, 1))
    inputs = rng.normal(0, 1, (5000, 2))
    batch = euler_step(states, inputs, np.full(5000, 0.1))
    for s, u, want in zip(states, inputs, batch, strict=True):
        np.testing.assert_array_equal(euler_step(s, u, 0.1), want)
