"""The real-time tracker: its warm start, determinism under load, deadlines and option checks.

The speed itself is measured by ``benchmarks/realtime.py``, not here: these tests check the
mechanisms (what is passed to the solver, what is bit-identical, what is refused).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import linmpc
from linmpc import Box, Circle, ConfigError, LTVTracker, Reference, exact_step
from linmpc.errors import ScenarioError
from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import load_scenario, scenario_dir
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

NATIVE = [n for n in ("osqp", "piqp", "proxsuite") if n in linmpc.available_solvers()]


def _scenario(name: str):
    return plan(load_scenario(scenario_dir() / f"{name}.toml"))


def _warm_starts(monkeypatch, solver: str):
    """Six steps past two boxes and a disc (two slots a stage): per solve, the guesses
    passed to the solver, its result, and the obstacle in each cut slot then and at the step
    before."""
    ref = Reference.from_path([[0, 0], [8, 0], [8, 6]], 0.1, start_heading=0.0)
    tracker = LTVTracker(ref, solver=solver, obstacle_slots=2)
    seen = []
    solve = tracker.backend.solve

    def spy(problem):
        res = solve(problem)
        ids = tracker.slots.ids.copy(), tracker.slots.prev_ids.copy()
        guess = [None if g is None else g.copy() for g in (problem.x0, problem.y0)]
        seen.append((*guess, res, ids))
        return res

    monkeypatch.setattr(tracker.backend, "solve", spy)
    s, t = ref.states[0].copy(), 0.0
    for _ in range(6):
        # A new list at every step, as a user passes it: the same obstacles, the same columns.
        seen_now = [Box(1.5, 0.45, 2.5, 1.5), Box(2.5, -1.2, 3.5, -0.4), Circle(1.0, -0.6, 0.3)]
        u, _rec = tracker.step(s, t, seen_now)
        s, t = exact_step(s, u, 0.1), t + 0.1
    assert seen[0][0] is None and seen[0][1] is None  # nothing to start from: cold
    return tracker.layout, seen


def test_warm_start_is_the_previous_deviation_and_duals_but_cuts_follow_their_obstacle(
    monkeypatch,
):
    lay, seen = _warm_starts(monkeypatch, "osqp")
    N, M = lay.N, lay.M
    cut = np.zeros(lay.m, dtype=bool)
    cut[lay.r_obs] = True
    moved = 0
    for (x0, y0, _, (ids, prev_ids), *_), (_, _, prev, *_) in zip(seen[1:], seen[:-1], strict=True):
        np.testing.assert_array_equal(x0, prev.x)  # the deviation as it was, not shifted
        np.testing.assert_array_equal(y0[~cut], prev.y[~cut])  # so are the other duals
        old = prev.y[lay.r_obs].reshape(N, M)
        want = old.copy()  # a disc's cut, or an empty slot: its dual stays in its row
        if np.abs(old).max() <= 1e-6:  # no cut bound: nothing to move
            np.testing.assert_array_equal(y0[lay.r_obs].reshape(N, M), old)
            continue
        for k in range(N):
            for j in range(M):
                if ids[k, j] < 1:  # column 0 is the disc (discs come first)
                    continue
                src = min(k + 1, N - 1)  # one stage later before; the last stage stays
                hit = np.flatnonzero(prev_ids[src] == ids[k, j])
                want[k, j] = old[src, hit[0]] if hit.size else 0.0
        np.testing.assert_array_equal(y0[lay.r_obs].reshape(N, M), want)
        moved += int(np.count_nonzero(want != old))
    assert moved > 0  # the cuts did bind and their duals did move


@pytest.mark.skipif("proxsuite" not in NATIVE, reason="needs proxsuite installed")
@pytest.mark.parametrize("solver", NATIVE)
def test_an_empty_slot_is_a_free_row_or_for_osqp_a_zero_row_that_stays_bounded(solver):
    """Slots filled and emptied from one step to the next: for a backend with ``steady_rows``
    (OSQP) every cut row keeps a finite lower bound and an empty slot's row is zero, slack
    included, so that it holds for any z; for the others an empty slot is a free row."""
    ref = Reference.from_path([[0, 0], [8, 0], [8, 6]], 0.1, start_heading=0.0)
    tracker = LTVTracker(ref, solver=solver, obstacle_slots=3)
    lay = tracker.layout
    steady = tracker.backend.steady_rows
    assert steady == (solver == "osqp")
    s, t, counts = ref.states[0].copy(), 0.0, set()
    for k in range(8):
        seen = [Box(1.5, 0.45, 2.5, 1.5)]
        if k % 2:
            seen += [Box(2.5, -1.2, 3.5, -0.4), Circle(1.0, -0.6, 0.3)]
        u, _rec = tracker.step(s, t, seen)
        s, t = exact_step(s, u, 0.1), t + 0.1
        qp = tracker.last_qp()
        empty = (tracker.slots.ids == -1).ravel()
        counts.add(int(empty.sum()))
        lower = qp.l[lay.r_obs]
        rows = abs(qp.A.tocsr()[lay.r_obs]).max(axis=1).toarray().ravel()
        if steady:
            assert np.isfinite(lower).all()
            assert (rows[empty] == 0).all() and (lower[empty] < 0).all()
        else:
            assert np.isneginf(lower[empty]).all() and (rows[empty] == 1).all()
        assert np.isfinite(lower[~empty]).all() and (rows[~empty] > 0).all()
    assert len(counts) > 1  # slots did change between filled and empty


def test_a_solver_that_does_not_ask_gets_every_dual_unshifted(monkeypatch):
    _, seen = _warm_starts(monkeypatch, "proxsuite")
    for (x0, y0, *_), (_, _, prev, *_) in zip(seen[1:], seen[:-1], strict=True):
        np.testing.assert_array_equal(x0, prev.x)
        np.testing.assert_array_equal(y0, prev.y)


def test_warm_start_takes_fewer_iterations_than_a_cold_start():
    p = _scenario("paper")

    def iterations(warm: bool) -> np.ndarray:
        tracker = make_tracker(p)
        if not warm:
            step = tracker.step

            def cold(*args, **kwargs):
                tracker._d, tracker._y = None, None
                return step(*args, **kwargs)

            tracker.step = cold  # type: ignore[method-assign]
        run = simulate(p, tracker, max_time=40.0)
        return np.array([r.iterations for r in run.records])

    warm, cold = iterations(True), iterations(False)
    assert np.median(warm) * 1.5 <= np.median(cold) and warm.mean() < cold.mean()


def _burn(seconds: float) -> list[subprocess.Popen[bytes]]:
    """One busy process per core, each ending by itself after ``seconds``."""
    code = f"import time\nend = time.time() + {seconds}\nwhile time.time() < end: pass\n"
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(2)]


def test_same_scenario_gives_bit_identical_runs_under_load():
    p = _scenario("corridor_surprise")

    def run():
        sim = simulate(p, make_tracker(p), max_time=25.0)
        records = [(r.status, r.iterations, r.fallback) for r in sim.records]
        return sim.states, sim.controls, records

    quiet = run()
    burners = _burn(60.0)
    try:
        loaded = run()
    finally:
        for b in burners:
            b.kill()
            b.wait()
    assert np.array_equal(quiet[0], loaded[0])
    assert np.array_equal(quiet[1], loaded[1])
    assert quiet[2] == loaded[2]


def test_osqp_time_limit_bounds_a_hard_step_on_a_busy_machine():
    ref = Reference.from_path([[0, 0], [10, 0], [10, 10]], 0.1, start_heading=0.0)
    discs = [Circle(2.0 + 0.9 * i, 0.3 * (-1) ** i, 0.5) for i in range(8)]
    # Tolerances no ADMM reaches: without the limit this step runs to max_iter (seconds).
    hard = {"eps_abs": 1e-14, "eps_rel": 1e-14, "max_iter": 10**7}
    limit = 0.005
    tracker = LTVTracker(ref, horizon=40, time_limit=limit, solver_options=hard)
    # The first step builds the regions round the discs, once (docs/concepts/regions.md):
    # not the solver's time, which is what the limit bounds.
    tracker.step(ref.states[0] + [0.0, 0.2, 0.3], 0.0, discs)
    burners = _burn(20.0)
    try:
        _u, rec = tracker.step(ref.states[1] + [0.0, 0.2, 0.3], 0.1, discs)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    assert rec.status == "failed" and rec.fallback in ("brake", "shifted")
    # The solver stopped itself near the limit: the step took milliseconds, not seconds.
    assert rec.step_time_s < limit + 0.1


@pytest.mark.parametrize(
    "solver", [n for n in ("piqp", "proxsuite", "qpsolvers:osqp") if n.split(":")[-1] in NATIVE]
)
def test_time_limit_is_refused_where_it_cannot_be_kept(solver):
    ref = Reference.from_path([[0, 0], [5, 0]], 0.1)
    with pytest.raises(ConfigError, match=r"cannot keep time_limit=0\.01: .*deadline"):
        LTVTracker(ref, solver=solver, time_limit=0.01)


GENERIC = ["qpsolvers:" + n for n in ("osqp", "clarabel") if n in linmpc.available_solvers()]


@pytest.mark.parametrize("solver", NATIVE + GENERIC)
def test_unknown_solver_option_is_refused_when_the_tracker_is_built(solver):
    ref = Reference.from_path([[0, 0], [5, 0]], 0.1)
    with pytest.raises(ConfigError, match=rf"solver '{solver}' rejects solver_options\.bogus = 1"):
        LTVTracker(ref, solver=solver, solver_options={"bogus": 1})


@pytest.mark.parametrize("solver", NATIVE)
def test_bad_solver_option_value_is_refused(solver):
    ref = Reference.from_path([[0, 0], [5, 0]], 0.1)
    with pytest.raises(ConfigError) as info:
        LTVTracker(ref, solver=solver, solver_options={"eps_abs": 1e-3, "max_iter": "many"})
    # The setting at fault alone, and the solver's own words cut short (not a binding's dump).
    text = str(info.value)
    assert f"solver '{solver}' rejects solver_options.max_iter = 'many'" in text
    assert len(text) < 260, text


def test_a_scenario_s_bad_solver_option_names_its_file(tmp_path):
    scenario = tmp_path / "bad_option.toml"
    scenario.write_text(
        "[arena]\nwidth = 10.0\nheight = 10.0\n[start]\nx = 1.0\ny = 1.0\n"
        '[goal]\nx = 8.0\ny = 8.0\n[mpc]\nsolver_options = {max_iter = "lots"}\n'
    )
    planned = linmpc.plan(linmpc.load_scenario(scenario))
    with pytest.raises(ScenarioError, match=r"bad_option\.toml: \[mpc\] solver 'osqp' rejects"):
        linmpc.make_tracker(planned)


def test_valid_solver_options_reach_the_solver():
    ref = Reference.from_path([[0, 0], [10, 0], [10, 10]], 0.1, start_heading=0.0)
    discs = [Circle(2.0 + 0.9 * i, 0.3 * (-1) ** i, 0.5) for i in range(8)]
    state = ref.states[0] + [0.0, 0.2, 0.3]
    _u, free = LTVTracker(ref, horizon=40).step(state, 0.0, discs)
    _u, capped = LTVTracker(ref, horizon=40, solver_options={"max_iter": 5}).step(state, 0.0, discs)
    assert free.iterations > 5  # this cold step needs more than five iterations ...
    assert capped.iterations == 5 and capped.status != "solved"  # ... and was stopped at five


@pytest.mark.skipif("proxsuite" not in NATIVE, reason="proxsuite is not installed")
def test_proxqp_is_refused_beyond_the_horizons_it_handles():
    ref = Reference.from_path([[0, 0], [5, 0]], 0.1)
    LTVTracker(ref, solver="proxsuite", horizon=20)
    with pytest.raises(ConfigError, match=r"'proxsuite' is refused at horizon 40 .*piqp or osqp"):
        LTVTracker(ref, solver="proxsuite", horizon=40)


def _clocked_run(jitter: float, steps: int = 150, seed: int = 0):
    """A tracker driven along the paper's path by a loop whose clock is off by up to
    ``jitter`` seconds at each step: the records."""
    p = _scenario("paper")
    tracker = make_tracker(p)
    rng = np.random.default_rng(seed)
    s = np.array(p.scenario.start, dtype=float)
    obstacles = linmpc.ObstacleSet(p.known)
    records = []
    for k in range(steps):
        t = k * tracker.config.dt + rng.uniform(-jitter, jitter)
        u, rec = tracker.step(s, t, obstacles)
        s = exact_step(s, u, tracker.config.dt)
        records.append(rec)
    return records


def test_the_warm_start_survives_a_jittery_clock_and_the_record_says_so():
    """A wall clock's ±2 ms (and ±10 us) keeps every step after the first warm-started, and
    OSQP's median iterations within 1.2x those of an exact clock (#27: 10 -> 18 before)."""
    exact = _clocked_run(0.0)
    assert not exact[0].warm_started and all(r.warm_started for r in exact[1:])
    base = np.median([r.iterations for r in exact[1:]])
    for jitter in (1e-5, 2e-3):
        jittered = _clocked_run(jitter)
        assert all(r.warm_started for r in jittered[1:]), jitter
        assert np.median([r.iterations for r in jittered[1:]]) <= 1.2 * base, jitter


def test_a_missed_period_a_repeated_time_and_a_reset_start_cold():
    ref = Reference.from_path([[0, 0], [8, 0]], 0.1, start_heading=0.0)
    tracker = LTVTracker(ref)
    s = np.zeros(3)
    times = [0.0, 0.1, 0.3, 0.3, 0.4, 0.44, 0.56]  # a missed step, t twice, 0.4 dt, 1.2 dt
    warm = [tracker.step(s, t)[1].warm_started for t in times]
    assert warm == [False, True, False, False, True, False, True]
    tracker.reset()
    assert not tracker.step(s, 0.68)[1].warm_started
