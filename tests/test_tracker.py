"""The LTV tracker: limits, obstacle cuts, solver agreement and the fallback."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import linmpc
from linmpc import Circle, ConfigError, LTVTracker, Reference, exact_step
from linmpc.solvers import base
from linmpc.solvers.base import Outcome, QPBackend


@pytest.fixture(scope="module")
def ref() -> Reference:
    return Reference.from_path([[2, 2], [20, 2], [20, 15]], 0.1, start_heading=0.0)


def closed_loop(tracker, ref, obstacles=(), t_end=None, start=None):
    s = np.array(ref.states[0] if start is None else start, dtype=float)
    t, out = 0.0, []
    t_end = ref.duration + 3.0 if t_end is None else t_end
    while t < t_end:
        u, rec = tracker.step(s, t, obstacles)
        out.append((t, s.copy(), u.copy(), rec))
        s = exact_step(s, u, ref.dt)
        t += ref.dt
    return s, out


def test_tracks_without_obstacles(ref):
    s, log = closed_loop(LTVTracker(ref), ref)
    err = [np.linalg.norm(x[:2] - ref.state_at(t)[:2]) for t, x, _, _ in log]
    assert max(err) < 0.15
    assert np.linalg.norm(s[:2] - ref.goal[:2]) < 0.05
    assert all(rec.status == "solved" for *_, rec in log)


@pytest.mark.parametrize("linearize", ["previous", "reference"])
def test_goes_round_a_disc_on_the_path(ref, linearize):
    disc = Circle(11.0, 2.3, 1.0)
    tracker = LTVTracker(ref, linearize=linearize, arena=(0, 0, 30, 30))
    s, log = closed_loop(tracker, ref, [disc], t_end=ref.duration + 15)
    # Clearance checked finely between the control steps, on the exact plant.
    clear = []
    for _, x, u, _ in log:
        sub = exact_step(np.tile(x, (10, 1)), np.tile(u, (10, 1)), np.arange(1, 11) * 0.01)
        clear.append(np.hypot(sub[:, 0] - 11.0, sub[:, 1] - 2.3).min() - 1.5)
    assert min(clear) > -0.02 if linearize == "reference" else min(clear) >= 0.0
    assert np.linalg.norm(s[:2] - ref.goal[:2]) < 0.3


@settings(max_examples=40)
@given(st.floats(-5, 30), st.floats(-5, 30), st.floats(-10, 10), st.floats(0, 30))
def test_inputs_always_within_limits(x, y, th, t):
    ref = Reference.from_path([[2, 2], [20, 2], [20, 15]], 0.1)
    tr = LTVTracker(ref, v_max=1.5, w_max=0.5, arena=(0, 0, 25, 25))
    for _ in range(3):
        u, _ = tr.step([x, y, th], t, [Circle(10, 2, 1.0)])
        assert np.isfinite(u).all()
        assert abs(u[0]) <= 1.5 and abs(u[1]) <= 0.5
        t += 0.1


def test_native_and_generic_solvers_agree(ref):
    """The same QP solved by independent solvers gives the same first input."""
    state = np.array([8.0, 2.6, 0.2])
    obstacles = [Circle(11.0, 2.2, 1.0)]
    tight = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polishing": True}
    u_ref, _ = LTVTracker(ref, solver="osqp", solver_options=tight).step(state, 6.0, obstacles)
    u_default, _ = LTVTracker(ref, solver="osqp").step(state, 6.0, obstacles)
    np.testing.assert_allclose(u_default, u_ref, atol=1e-3)
    checked = 0
    for other in ("clarabel", "proxsuite", "piqp", "daqp", "quadprog", "highs"):
        if other not in linmpc.available_solvers():
            continue
        u, rec = LTVTracker(ref, solver=f"qpsolvers:{other}").step(state, 6.0, obstacles)
        assert rec.status == "solved", other
        np.testing.assert_allclose(u, u_ref, atol=1e-4, err_msg=other)
        checked += 1
    assert checked >= 1


class Flaky(QPBackend):
    """Fails on the steps listed in ``bad``; solves with OSQP otherwise."""

    name = "flaky"
    bad: ClassVar[set[int]] = set()

    def __init__(self, P, A, **options):
        super().__init__(P, A)
        from linmpc.solvers.osqp_ import OSQPBackend

        self.inner = OSQPBackend(P, A)
        self.calls = 0

    def _solve(self, problem):
        self.calls += 1
        if self.calls in self.bad:
            return Outcome(base.SOLVED, np.full(problem.q.shape, np.nan))
        return self.inner._solve(problem)


def test_fallback_shifts_then_brakes_then_recovers(ref):
    Flaky.bad = set(range(5, 13))
    linmpc.register("flaky-test", Flaky, overwrite=True)
    tracker = LTVTracker(ref, solver="flaky-test", max_fallbacks=3)
    _, log = closed_loop(tracker, ref, t_end=2.0)
    kinds = [rec.fallback for *_, rec in log]
    assert kinds[:4] == [None] * 4
    assert kinds[4:7] == ["shifted"] * 3
    assert kinds[7:12] == ["brake"] * 5
    assert kinds[12] is None
    for _, _, u, rec in log:
        assert np.isfinite(u).all()
        if rec.fallback == "brake":
            np.testing.assert_array_equal(u, [0.0, 0.0])
    # The shifted plan serves the next inputs of the last good plan.
    last_good = log[3][3]
    np.testing.assert_allclose(log[4][2], np.clip(last_good.inputs[1], -2, 2))


def test_bad_state_and_options(ref):
    tr = LTVTracker(ref)
    with pytest.raises(ConfigError, match="state"):
        tr.step([0, np.nan, 0], 0.0)
    with pytest.raises(ConfigError, match="state"):
        tr.step([0, 0], 0.0)
    with pytest.raises(ConfigError, match="horizon"):
        LTVTracker(ref, horizon=0)
    with pytest.raises(ConfigError, match="unknown tracker option"):
        LTVTracker(ref, horizon_typo=3)
    with pytest.raises(linmpc.SolverNotFound, match="available"):
        LTVTracker(ref, solver="no-such-solver")
    with pytest.raises(ConfigError, match="dt"):
        LTVTracker(ref, dt=0.2)


def test_reached_and_at_rest_say_when_the_robot_has_arrived():
    ref = Reference.from_path(np.array([[0.0, 0.0], [4.0, 0.0]]), 0.1, speed=0.8)
    tracker = LTVTracker(ref, horizon=8)
    end = ref.states[-1]
    assert tracker.reached([end[0] - 0.3, end[1], 0.0], tolerance=0.5)
    assert not tracker.reached([end[0] - 0.6, end[1], 0.0], tolerance=0.5)
    assert not tracker.reached([0.0, 0.0, 0.0])
    assert tracker.at_rest(end, [0.04, 0.5])  # turning on the spot is at rest
    assert not tracker.at_rest(end, [0.2, 0.0])
