"""Every solver gives the same answer: on the QPs the suite records, and in closed loop.

The QP of a step must be well defined, not merely solvable: solved tightly by an ADMM method
(OSQP) and two interior-point methods (PIQP, Clarabel), its first input must agree within
0.01 m/s and 0.01 rad/s. In closed loop every native backend and its ``qpsolvers:`` twin must
reach every goal of the suite safely and track as well as each other, with at most 2 % of its
steps failed (each served by the safe fallback, docs/concepts/regions.md): a step near an
obstacle with stage 1's hard cuts took OSQP 30,000 iterations from cold, and ProxSuite failed 5
of the 366 steps of along_path, where before the hard first stage none failed.
"""

from __future__ import annotations

import importlib.util
import itertools

import numpy as np
import pytest

import linmpc
from linmpc.control.controller import Wrapper
from linmpc.experiments.bench import run_bench
from linmpc.scenarios.factory import ControllerSpec, make_tracker
from linmpc.scenarios.files import load_scenario, scenario_dir
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate
from linmpc.solvers import Problem, make_backend

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

SUITE = sorted(p.stem for p in scenario_dir().glob("*.toml"))
AVAILABLE = linmpc.available_solvers()
EVERY = 25  # record one step in this many
TIGHT = {
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 10**6, "polishing": True},
    "piqp": {"eps_abs": 1e-9, "eps_rel": 1e-9},
    "qpsolvers:clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
}
NATIVE = [n for n in ("osqp", "piqp", "proxsuite") if n in AVAILABLE]
TWINNED = [*NATIVE, *(f"qpsolvers:{n}" for n in NATIVE)]  # each native backend and its twin


class Recorder(Wrapper):
    """Runs the default tracker and keeps a copy of every ``EVERY``-th step's QP."""

    def __init__(self, tracker: linmpc.LTVTracker) -> None:
        super().__init__(tracker)
        self.tracker, self.qps = tracker, []

    def step(self, state, t, obstacles=()):  # type: ignore[no-untyped-def]
        u, rec = self.tracker.step(state, t, obstacles)
        if len(self.qps) * EVERY <= round(t / self.config.dt):
            self.qps.append(self.tracker.last_qp())
        return u, rec


@pytest.fixture(scope="module")
def recorded():
    qps = []
    for name in SUITE:
        p = plan(load_scenario(scenario_dir() / f"{name}.toml"))
        rec = Recorder(make_tracker(p))
        simulate(p, rec)
        qps += [(name, q) for q in rec.qps]
    return qps


@pytest.mark.skipif(
    not {"piqp", "clarabel"} <= set(AVAILABLE), reason="needs piqp and clarabel installed"
)
def test_recorded_qps_have_one_first_input_whatever_the_solver(recorded):
    assert len(recorded) > 100
    worst = 0.0
    for name, qp in recorded:
        inputs = {}
        for solver, options in TIGHT.items():
            res = make_backend(solver, qp.P, qp.A, **options).solve(
                Problem(qp.q, qp.A.data, qp.l, qp.u)
            )
            assert res.status == "solved", (name, solver, res.status)
            inputs[solver] = qp.first_input(res.x)
        for a, b in itertools.combinations(inputs, 2):
            gap = float(np.abs(inputs[a] - inputs[b]).max())
            worst = max(worst, gap)
            assert gap <= 0.01, (name, a, b, inputs)
    print(f"largest first-input gap over {len(recorded)} QPs: {worst:.2e}")


@pytest.fixture(scope="module")
def closed_loop():
    # The bench's own runs (the result JSON), on two Dask workers when Dask is installed:
    # 84 closed loops take two minutes in one process.
    specs = [ControllerSpec("ltv", solver) for solver in TWINNED]
    paths = [scenario_dir() / f"{name}.toml" for name in SUITE]
    workers = 2 if importlib.util.find_spec("distributed") else None
    results, _ = run_bench(paths, specs, progress=False, workers=workers)
    assert len(results) == len(paths) * len(specs)
    out: dict[tuple[str, str], dict[str, float]] = {}
    for res in results:
        counts = res["status_counts"]
        out[(res["scenario"], res["solver"])] = {
            "reached": float(res["reached_goal"]),
            "collisions": float(res["collisions"]),
            "clearance": res["min_clearance_m"] if res["min_clearance_m"] is not None else np.inf,
            "failed": float(counts.get("failed", 0) + counts.get("infeasible", 0)),
            "steps": float(res["steps"]),
            "rmse": res["tracking_rmse_m"],
        }
    return out


@pytest.mark.parametrize("name", SUITE)
def test_every_solver_reaches_safely_and_tracks_alike(closed_loop, name):
    runs = {s: r for (n, s), r in closed_loop.items() if n == name}
    assert set(runs) == set(TWINNED), runs
    for solver, r in runs.items():
        assert r["reached"] == 1.0, (name, solver)
        assert r["collisions"] == 0.0 and r["clearance"] >= 0.0, (name, solver, r)
        assert r["failed"] <= 0.02 * r["steps"], (name, solver, r)
    rmse = {s: r["rmse"] for s, r in runs.items()}
    if name == "along_path":
        # A disc drives along the path at 0.4 m/s: the robot overtakes it or follows it, and
        # which one the solvers' rounding picks differs since the hard first stage (OSQP
        # overtook, RMSE 0.50 m; PIQP, ProxSuite and the twins followed, 6.96 m). Both are
        # safe; docs/benchmarks/safety.md records it.
        return
    # Within 10 % of each other (a floor of 1 mm for the scenarios tracked to the millimetre).
    low, high = min(rmse.values()), max(rmse.values())
    assert high <= 1.1 * max(low, 1e-3), (name, rmse)
