"""A solver given as a plain function: registered by name, checked like any backend."""

from __future__ import annotations

import numpy as np
import pytest

from linmpc import LTVTracker, Reference, exact_step
from linmpc.solvers import from_function, register


def osqp_once(P, q, A, l, u, x0):
    import osqp

    m = osqp.OSQP()
    m.setup(P, q, A, l, u, verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=True)
    res = m.solve(raise_error=False)
    return res.x if res.info.status_val in (1, 2) else None


def run(solver: str, steps: int = 30) -> tuple[np.ndarray, list[str], list[np.ndarray]]:
    ref = Reference.from_path([[0.0, 0.0], [6.0, 0.0], [6.0, 4.0]], dt=0.1)
    tracker = LTVTracker(ref, solver=solver, horizon=10)
    state = np.zeros(3)
    statuses, controls = [], []
    for k in range(steps):
        u, rec = tracker.step(state, 0.1 * k)
        statuses.append(rec.status)
        controls.append(u)
        state = exact_step(state, u, 0.1)
    return state, statuses, controls


def test_function_backend_matches_the_native_backend():
    register("test-osqp-function", from_function(osqp_once), overwrite=True)
    state_f, statuses, controls_f = run("test-osqp-function")
    state_n, _, controls_n = run("osqp")
    assert set(statuses) == {"solved"}
    np.testing.assert_allclose(np.array(controls_f), np.array(controls_n), atol=2e-2)
    np.testing.assert_allclose(state_f, state_n, atol=5e-2)


@pytest.mark.parametrize(
    "bad",
    [
        lambda P, q, A, l, u, x0: None,
        lambda P, q, A, l, u, x0: np.full(q.shape, np.nan),
        lambda P, q, A, l, u, x0: np.zeros(3),
        lambda P, q, A, l, u, x0: 1 / 0,
    ],
    ids=["none", "nan", "shape", "raises"],
)
def test_a_bad_function_fails_softly(bad):
    register("test-bad-function", from_function(bad), overwrite=True)
    _, statuses, controls = run("test-bad-function", steps=5)
    assert set(statuses) == {"failed"}
    for u in controls:
        assert np.isfinite(u).all() and abs(u[0]) <= 2.0 + 1e-12


def test_a_record_tells_the_steps_cpu_time_from_its_wall_time():
    """A solver that waits (for a lock, a device, another process) shows in the wall time,
    not in the CPU time the step's thread spent: ``step_cpu_s`` beside ``step_time_s``."""
    import time

    def waits_then_solves(P, q, A, l, u, x0):
        time.sleep(0.02)
        return osqp_once(P, q, A, l, u, x0)

    register("test-waiting-function", from_function(waits_then_solves), overwrite=True)
    ref = Reference.from_path([[0.0, 0.0], [6.0, 0.0]], dt=0.1)
    tracker = LTVTracker(ref, solver="test-waiting-function", horizon=10)
    for k in range(3):
        _, rec = tracker.step(np.zeros(3), 0.1 * k)
        assert rec.status == "solved"
        assert rec.step_time_s >= 0.02 > rec.step_cpu_s > 0.0
