"""The CasADi/Ipopt NMPC: the paper's constraint, its agreement with the LTV tracker."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("casadi")

from linmpc import Circle, LTVTracker, Reference, exact_step
from linmpc.control.nonlinear import NMPC


@pytest.fixture(scope="module")
def ref() -> Reference:
    return Reference.from_path([[2, 2], [20, 2], [20, 15]], 0.1, start_heading=0.0)


def test_agrees_with_ltv_near_the_reference(ref):
    """Where the linearisation is exact (on the reference, no active obstacle), the two
    controllers solve nearly the same problem and give nearly the same first input."""
    for t in (3.0, 10.0, 21.0):
        state = ref.state_at(t) + np.array([0.05, -0.04, 0.02])
        u_nl, rec = NMPC(ref).step(state, t)
        u_lin, _ = LTVTracker(
            ref, linearize="reference", solver_options={"eps_abs": 1e-8, "eps_rel": 1e-8}
        ).step(state, t)
        assert rec.status == "solved"
        np.testing.assert_allclose(u_nl, u_lin, atol=2e-2)


def test_keeps_the_papers_obstacle_constraint(ref):
    disc = Circle(11.0, 3.5, 1.0)
    ctl = NMPC(ref, arena=(0, 0, 30, 30))
    s, t = ref.states[0].copy(), 0.0
    worst = np.inf
    while t < ref.duration + 10:
        u, rec = ctl.step(s, t, [disc])
        assert np.isfinite(u).all() and abs(u[0]) <= 2.0 and abs(u[1]) <= np.pi / 4
        # At the prediction's own stages the constraint holds (Ipopt's tolerance).
        d = np.hypot(rec.states[1:, 0] - 11.0, rec.states[1:, 1] - 3.5) - 1.5 - 0.03
        assert d.min() > -1e-4 or rec.fallback is not None
        s = exact_step(s, u, 0.1)
        worst = min(worst, np.hypot(s[0] - 11.0, s[1] - 3.5) - 1.5)
        t += 0.1
    assert worst > -0.05
    assert np.linalg.norm(s[:2] - ref.goal[:2]) < 0.3


def test_warm_start_is_the_shifted_solution(ref):
    ctl = NMPC(ref)
    s = ref.state_at(5.0)
    _, first = ctl.step(s, 5.0)
    s = exact_step(s, first.control, 0.1)
    x0, lam_x, lam_g = ctl._initial_guess(s, *ref.window(5.1, 20), 5.1)
    states = x0[: 3 * 21].reshape(21, 3)
    np.testing.assert_allclose(states[0], s)
    np.testing.assert_allclose(states[1:-1], first.states[2:])
    np.testing.assert_allclose(x0[3 * 21 :].reshape(20, 2)[:-1], first.inputs[1:])
    assert np.shape(lam_x) != () and np.shape(lam_g) != ()  # the duals are passed on too
    # A cold start (no previous step at t - dt) uses the reference instead.
    cold = ctl._initial_guess(s, *ref.window(9.0, 20), 9.0)[0]
    np.testing.assert_allclose(cold[3:6], ref.window(9.0, 20)[0][1])
