"""Fault injection: a backend that raises, returns NaN, the wrong shape, or reports infeasible.

In every case the tracker returns a finite input within its limits (the shifted previous plan,
then braking), records the status, and recovers once the backend behaves again.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

import linmpc
from linmpc import LTVTracker, Reference, exact_step
from linmpc.solvers import base
from linmpc.solvers.base import Outcome, QPBackend
from linmpc.solvers.osqp_ import OSQPBackend


class Faulty(QPBackend):
    """Solves with OSQP, except on the calls in ``bad`` where it misbehaves as ``kind`` says."""

    kind: ClassVar[str] = "raise"
    bad: ClassVar[set[int]] = set()

    def __init__(self, P, A, **options):
        super().__init__(P, A)
        self.inner = OSQPBackend(P, A)
        self.calls = 0

    def _solve(self, problem):
        self.calls += 1
        if self.calls not in self.bad:
            return self.inner._solve(problem)
        if self.kind == "raise":
            raise RuntimeError("solver crashed")
        if self.kind == "nan":
            return Outcome(base.SOLVED, np.full(problem.q.shape, np.nan))
        if self.kind == "shape":
            return Outcome(base.SOLVED, np.zeros(problem.q.size + 3))
        return Outcome(base.INFEASIBLE)


EXPECTED_STATUS = {
    "raise": "failed",
    "nan": "failed",
    "shape": "failed",
    "infeasible": "infeasible",
}


@pytest.mark.parametrize("kind", sorted(EXPECTED_STATUS))
def test_tracker_stays_safe_and_recovers(kind):
    Faulty.kind, Faulty.bad = kind, set(range(6, 16))
    linmpc.register("faulty-test", Faulty, overwrite=True)
    ref = Reference.from_path([[0, 0], [12, 0], [12, 6]], 0.1, start_heading=0.0)
    tracker = LTVTracker(ref, solver="faulty-test", max_fallbacks=4, v_max=1.5, w_max=0.6)
    s, t, log = ref.states[0].copy(), 0.0, []
    for _ in range(40):
        u, rec = tracker.step(s, t)
        log.append(rec)
        assert np.isfinite(u).all() and abs(u[0]) <= 1.5 and abs(u[1]) <= 0.6
        s = exact_step(s, u, 0.1)
        t += 0.1
    statuses = [r.status for r in log]
    fallbacks = [r.fallback for r in log]
    assert statuses[5:15] == [EXPECTED_STATUS[kind]] * 10
    assert fallbacks[5:9] == ["shifted"] * 4
    assert fallbacks[9:15] == ["brake"] * 6
    assert all(np.array_equal(r.control, [0.0, 0.0]) for r in log[9:15])
    assert statuses[15] == "solved" and fallbacks[15] is None
    assert log[-1].control[0] > 0.1  # moving again
    errors = {r.error for r in log[5:15]}
    assert all(r.error is None for r in log[:5] + log[15:])
    assert errors == {EXPECTED_ERROR[kind]}


EXPECTED_ERROR = {
    "raise": "RuntimeError: solver crashed",
    "nan": "returned a non-finite solution",
    "shape": None,  # set below, once the size is known
    "infeasible": None,  # the solver's own verdict: a status, not an error
}


@pytest.fixture(autouse=True)
def _shape_message():
    ref = Reference.from_path([[0, 0], [12, 0], [12, 6]], 0.1, start_heading=0.0)
    n = LTVTracker(ref, max_fallbacks=4, v_max=1.5, w_max=0.6).layout.n
    EXPECTED_ERROR["shape"] = f"returned a solution of shape ({n + 3},), not ({n},)"


def test_fault_counts_reach_the_result_json(caplog):
    from linmpc.scenarios.factory import mpc_config
    from linmpc.scenarios.files import parse_scenario
    from linmpc.scenarios.planning import plan
    from linmpc.sim.metrics import result
    from linmpc.sim.run import simulate

    Faulty.kind, Faulty.bad = "raise", {3, 4}
    linmpc.register("faulty-test", Faulty, overwrite=True)
    sc = parse_scenario(
        {
            "arena": {"width": 20.0, "height": 10.0},
            "start": {"x": 2.0, "y": 5.0},
            "goal": {"x": 17.0, "y": 5.0},
        }
    )
    p = plan(sc)
    with caplog.at_level("WARNING", logger="linmpc"):
        sim = simulate(p, LTVTracker(p.reference, mpc_config(sc, solver="faulty-test")))
    res = result(sim, controller="ltv", solver="faulty-test", horizon=20)
    assert res["status_counts"]["failed"] == 2 and res["status_counts"]["shifted"] == 2
    assert res["reached_goal"] and res["limit_violation"] == 0.0
    # Counted in the result, and logged once for the two failures with the same message.
    assert res["errors"] == {"RuntimeError: solver crashed": 2}
    logged = [r for r in caplog.records if r.name == "linmpc"]
    assert len(logged) == 1 and "RuntimeError: solver crashed" in logged[0].getMessage()


class Slow(QPBackend):
    """Solves with OSQP, but sleeps first on the calls in ``slow``."""

    slow: ClassVar[set[int]] = set()

    def __init__(self, P, A, **options):
        super().__init__(P, A)
        self.inner = OSQPBackend(P, A)
        self.calls = 0

    def _solve(self, problem):
        import time

        self.calls += 1
        if self.calls in self.slow:
            time.sleep(0.03)
        return self.inner._solve(problem)


def test_time_limit_turns_a_late_solve_into_a_fallback():
    Slow.slow = {4, 5}
    linmpc.register("slow-test", Slow, overwrite=True)
    ref = Reference.from_path([[0, 0], [12, 0]], 0.1, start_heading=0.0)
    tracker = LTVTracker(ref, solver="slow-test", time_limit=0.02)
    s, t, log = ref.states[0].copy(), 0.0, []
    for _ in range(8):
        u, rec = tracker.step(s, t)
        log.append(rec)
        s = exact_step(s, u, 0.1)
        t += 0.1
    assert [r.status for r in log[3:5]] == ["failed", "failed"]
    assert [r.fallback for r in log[3:5]] == ["shifted", "shifted"]
    assert log[5].status == "solved" and log[5].fallback is None
    with pytest.raises(linmpc.ConfigError, match="time_limit"):
        LTVTracker(ref, time_limit=0.0)
