"""Tests generated for every available solver, and the registry's contract."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

import linmpc
from linmpc import Circle, LTVTracker, Reference
from linmpc.obstacles import ObstacleSet
from linmpc.solvers import base, make_backend
from linmpc.solvers.base import Outcome, Problem, QPBackend

TIGHT = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 400000, "polishing": True}
# Stated agreement of the first input with the high-accuracy solve, from a cold start. OSQP's
# defaults (eps 1e-3, 400 iterations, no polishing) are chosen for warm-started steps, where they
# change no closed-loop result (docs/benchmarks/realtime.md); a cold start with deeply violated
# cuts needs a tighter relative tolerance and more iterations, given here. (qpsolvers reports
# OSQP out of iterations as "not found", so qpsolvers:osqp is checked by the closed-loop tests.)
TOLERANCE = {("osqp", "sparse"): 1e-2, ("osqp", "condensed"): 1e-2}
# ADMM's residuals can meet 1e-4 while a flat cost leaves the inputs 0.03 off (one instance of
# these, with rho adapting every 25 iterations); at 1e-5 every instance is within 1e-3 (8e-3
# condensed).
COLD_OPTIONS = {"osqp": {"eps_abs": 1e-5, "eps_rel": 1e-5, "max_iter": 20000}}
DEFAULT_TOL = 1e-4
AVAILABLE = [n for n in linmpc.available_solvers() if n != "testplugin"]
GENERIC = ["qpsolvers:" + n for n in ("piqp", "clarabel") if n in AVAILABLE]


def instances(count: int = 50):
    """Random states, references and obstacles (seeded, so every solver sees the same ones)."""
    rng = np.random.default_rng(1234)
    out = []
    for _ in range(count):
        pts = np.cumsum(rng.uniform(-6, 6, size=(rng.integers(2, 5), 2)), axis=0) + 20
        ref = Reference.from_path(pts, 0.1, start_heading=float(rng.uniform(-3, 3)))
        t = float(rng.uniform(0, ref.duration))
        r = ref.state_at(t)
        state = r + np.r_[rng.normal(0, 0.4, 2), rng.normal(0, 0.3)]
        obstacles = []
        for _ in range(rng.integers(0, 4)):
            ahead = ref.state_at(t + float(rng.uniform(0.5, 2.5)))[:2]
            obstacles.append(Circle(*(ahead + rng.normal(0, 0.8, 2)), float(rng.uniform(0.3, 1.2))))
        horizon = int(rng.choice([5, 12, 20]))
        out.append((ref, t, state, obstacles, horizon))
    return out


CASES = instances()


# The high-accuracy reference: an interior-point solve to 1e-10 (Clarabel, else PIQP). ADMM
# (OSQP) even at 1e-10 was seen 1e-4 off on two of these instances.
if "clarabel" in AVAILABLE:
    REFERENCE = (
        "qpsolvers:clarabel",
        {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    )
else:
    REFERENCE = ("piqp", {"eps_abs": 1e-10, "eps_rel": 1e-10})


@pytest.fixture(scope="module")
def reference_inputs():
    """First inputs of a high-accuracy solve of each instance."""
    solver, options = REFERENCE
    return [
        LTVTracker(
            ref, solver=solver, horizon=N, arena=(0, 0, 60, 60), solver_options=options
        ).step(state, t, obs)[0]
        for ref, t, state, obs, N in CASES
    ]


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
@pytest.mark.parametrize("solver", AVAILABLE + GENERIC)
def test_first_input_matches_high_accuracy_solve(solver, formulation, reference_inputs):
    tol = TOLERANCE.get((solver, formulation), DEFAULT_TOL)
    for (ref, t, state, obs, N), u_ref in zip(CASES, reference_inputs, strict=True):
        tr = LTVTracker(
            ref,
            solver=solver,
            horizon=N,
            arena=(0, 0, 60, 60),
            formulation=formulation,
            solver_options=COLD_OPTIONS.get(solver, {}),
        )
        u, rec = tr.step(state, t, obs)
        assert rec.status in ("solved", "inaccurate"), (solver, rec.status)
        np.testing.assert_allclose(u, u_ref, atol=tol, err_msg=f"{solver} {formulation}")


@pytest.mark.parametrize("solver", [n for n in AVAILABLE if linmpc.solvers.is_native(n)])
def test_native_backend_keeps_one_workspace(solver, monkeypatch):
    """No new set-up after the first step: the same workspace object serves every solve."""
    ref, t, state, obs, N = CASES[0]
    tr = LTVTracker(ref, solver=solver, horizon=N)
    tr.step(state, t, obs)

    def workspace():
        return getattr(tr.backend, "_solver", None) or getattr(tr.backend, "_qp", None)

    first = workspace()
    assert first is not None
    for k in range(1, 6):
        tr.step(state, t + 0.1 * k, obs)
        assert workspace() is first


def infeasible_qp():
    P = sparse.csc_matrix(np.eye(2))
    A = sparse.csc_matrix(np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    l = np.array([1.0, -np.inf, -1.0])
    u = np.array([np.inf, 0.0, 1.0])  # x0 >= 1 and x0 <= 0
    return P, A, l, u


@pytest.mark.parametrize("solver", [n for n in AVAILABLE if linmpc.solvers.is_native(n)])
def test_infeasible_qp_maps_to_infeasible(solver):
    P, A, l, u = infeasible_qp()
    res = make_backend(solver, P, A).solve(Problem(np.zeros(2), A.data.copy(), l, u))
    assert res.status in ("infeasible", "failed")
    assert res.x is None


@pytest.mark.parametrize("solver", AVAILABLE)
def test_small_qp_solution(solver):
    """A QP with a known optimum: min (x-2)^2 + (y+1)^2 s.t. x + y = 0.5, 0 <= x <= 1."""
    P = sparse.csc_matrix(2.0 * np.eye(2))
    A = sparse.csc_matrix(np.array([[1.0, 1.0], [1.0, 0.0]]))
    res = make_backend(solver, P, A).solve(
        Problem(np.array([-4.0, 2.0]), A.data.copy(), np.array([0.5, 0.0]), np.array([0.5, 1.0]))
    )
    assert res.status == "solved"
    # OSQP stops at its default tolerance, 1e-3 (osqp_.DEFAULTS); the others solve to 1e-6.
    np.testing.assert_allclose(res.x, [1.0, -0.5], atol=2e-3 if solver == "osqp" else 1e-4)


class Infeasible(QPBackend):
    def _solve(self, problem):
        return Outcome(base.INFEASIBLE, iterations=3)


def test_infeasible_status_triggers_fallback():
    """With no plan the robot brakes; a robot that overlaps an obstacle, which braking leaves
    where it is, backs out instead (never deeper in)."""
    linmpc.register("always-infeasible", Infeasible, overwrite=True)
    kinds = set()
    for ref, t, state, obs, N in CASES[:8]:
        tr = LTVTracker(ref, solver="always-infeasible", horizon=N)
        u, rec = tr.step(state, t, obs)
        assert rec.status == "infeasible" and rec.fallback == "brake"
        radius = tr.config.robot_radius
        before = ObstacleSet(obs).clearance(state[None, :2], [t]).min(initial=np.inf) - radius
        if before > 0.0:
            np.testing.assert_array_equal(u, [0.0, 0.0])
            kinds.add("braked")
        else:
            after = tr.model.step(state, u, tr.config.step)[:2]
            deeper = before - (ObstacleSet(obs).clearance(after[None], [t]).min() - radius)
            assert deeper <= 1e-9, deeper
            kinds.add("backed out" if deeper < -1e-3 else "held")
    assert {"braked", "backed out"} <= kinds  # both cases were met


def test_entry_point_plugin_is_found_by_name():
    """The package under tests/plugin, installed by CI, registers 'testplugin'."""
    assert "testplugin" in linmpc.available_solvers()
    import linmpc_testplugin

    ref, t, state, obs, N = CASES[2]
    before = linmpc_testplugin.CountingBackend.calls
    u, _ = LTVTracker(ref, solver="testplugin", horizon=N).step(state, t, obs)
    assert linmpc_testplugin.CountingBackend.calls == before + 1
    u_osqp, _ = LTVTracker(ref, solver="osqp", horizon=N, solver_options=TIGHT).step(state, t, obs)
    np.testing.assert_allclose(u, u_osqp, atol=1e-4)


def test_a_disabled_plugin_is_not_loaded(monkeypatch):
    import linmpc.solvers as solvers

    assert "testplugin" in linmpc.available_solvers()
    monkeypatch.setattr(solvers, "_registry", dict(solvers._registry))  # restored afterwards
    monkeypatch.setattr(solvers, "_entry_points_loaded", False)
    del solvers._registry["testplugin"]
    monkeypatch.setenv("LINMPC_DISABLE_PLUGINS", "other, testplugin")
    assert "testplugin" not in linmpc.available_solvers()
    with pytest.raises(linmpc.SolverNotFound):
        solvers.resolve("testplugin")


def test_register_and_not_found():
    with pytest.raises(linmpc.ConfigError):
        linmpc.register("bad:name", Infeasible)
    with pytest.raises(linmpc.ConfigError):
        linmpc.register("osqp", Infeasible)
    with pytest.raises(linmpc.SolverNotFound, match="available: osqp"):
        linmpc.solvers.resolve("qpsolvers:nosuch")
    with pytest.raises(linmpc.SolverNotFound, match="unknown or uninstalled solver 'nosuch'"):
        linmpc.solvers.resolve("nosuch")


def test_a_known_solver_that_is_not_installed_says_so(monkeypatch):
    """Not "did you mean 'osqp'" for osqp itself: the name is right, the package is missing."""
    from linmpc.solvers import generic

    monkeypatch.setattr(linmpc.solvers, "_registry", {})
    monkeypatch.setattr(linmpc.solvers, "_load_natives", lambda: None)
    monkeypatch.setattr(linmpc.solvers, "_load_entry_points", lambda: None)
    monkeypatch.setattr(generic, "qpsolvers_names", lambda: ())
    with pytest.raises(linmpc.SolverNotFound) as err:
        linmpc.solvers.resolve("OSQP")
    assert str(err.value) == (
        "solver 'OSQP' is not installed; available: none; to get it: pip install osqp "
        "(or, from a linmpc checkout, pip install '.[solvers]')"
    )
    with pytest.raises(linmpc.SolverNotFound, match="did you mean 'piqp'"):
        linmpc.solvers.resolve("piqpp")


def test_install_hint():
    # Commands that work where linmpc is on no index: the solver's own package, or the extra
    # from a checkout.
    assert linmpc.solvers.install_hint("proxsuite") == (
        "pip install proxsuite (or, from a linmpc checkout, pip install '.[proxsuite]')"
    )
    assert linmpc.solvers.install_hint("qpsolvers:highs").startswith("pip install highspy ")


@pytest.mark.parametrize("solver", [n for n in ("daqp", "quadprog", "piqp") if n in AVAILABLE])
def test_condensed_matches_sparse(solver):
    """Eliminating the states changes the QP's form, not its solution (to 1e-5)."""
    for ref, t, state, obs, N in CASES[:20]:
        u_sparse, _ = LTVTracker(
            ref, solver=f"qpsolvers:{solver}", horizon=N, arena=(0, 0, 60, 60)
        ).step(state, t, obs)
        u_cond, _ = LTVTracker(
            ref,
            solver=f"qpsolvers:{solver}",
            horizon=N,
            arena=(0, 0, 60, 60),
            formulation="condensed",
        ).step(state, t, obs)
        np.testing.assert_allclose(u_cond, u_sparse, atol=1e-5)


@pytest.mark.skipif("proxsuite" not in AVAILABLE, reason="needs proxsuite installed")
def test_proxsuite_bounds_its_inner_iterations_too():
    """ProxQP's max_iter counts outer iterations only; the inner ones are capped as well, in
    the workspace itself, unless the user asks otherwise."""
    P, A, l, u = infeasible_qp()
    u = np.array([np.inf, 2.0, 1.0])  # feasible now
    for options, cap in (({}, 200), ({"max_iter_in": 30}, 30)):
        backend = make_backend("proxsuite", P, A.copy(), **options)
        assert backend.solve(Problem(np.zeros(2), A.data.copy(), l, u)).status == "solved"
        assert backend._qp.settings.max_iter_in == cap
        assert backend._qp.settings.max_iter == 100
