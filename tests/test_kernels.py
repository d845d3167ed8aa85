"""The compiled kernels (numba, the ``fast`` extra): how they load, and the closed loop with them
against the numpy step, to the last bit; each twin on its own is ``tests/test_twins.py``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import ConfigError, DiffDrive, LTVTracker, ObstacleSet, Unicycle
from linmpc.compiled import kernels
from linmpc.constraints.cuts import stage_cuts
from linmpc.obstacles import Box, Circle
from linmpc.scenarios.factory import mpc_config
from linmpc.scenarios.files import load_scenario, shipped_scenarios
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

pytestmark = pytest.mark.slow  # left out of the quick subset (README)


def box_cuts(s: ObstacleSet, pts: np.ndarray, inflation: float, slots: int):  # type: ignore[no-untyped-def]
    """The boxes' own nearest cuts (:meth:`Boxes.nearest_tangents`), sources as the set's."""
    (boxes,) = s.groups
    got = boxes.nearest_tangents(np.ascontiguousarray(pts, dtype=float), inflation, slots)
    return None if got is None else (*got[:3], s.source[got[3]])


def _fresh(code: str, jit: str = "1") -> list[str]:
    """What ``code`` prints in a fresh Python with ``LINMPC_JIT=jit``, split into words."""
    env = {**os.environ, "LINMPC_JIT": jit}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def _boxes(rng: np.random.Generator, n: int, grid: bool) -> list[Box]:
    """Boxes anywhere, or on a 5 cm grid as a map's are (many exact ties in distance)."""
    if grid:
        lo = rng.integers(0, 120, (n, 2)) * 0.05
        size = rng.integers(1, 20, (n, 2)) * 0.05
    else:
        lo = rng.uniform(0, 6, (n, 2))
        size = rng.uniform(0.01, 1.5, (n, 2))
    return [Box(x, y, x + w, y + h) for (x, y), (w, h) in zip(lo, size, strict=True)]


@pytest.mark.kernels
@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(2, 150),
    st.integers(1, 6),
    st.booleans(),
    st.booleans(),
)
def test_box_kernel_gives_the_numpy_cuts(seed, n, slots, grid, on_grid_points):
    """Per stage, the kernel keeps the boxes of the k least clearances of all n (brute force
    over the general path's cuts, ties included), nearest first, as the numpy path does, and
    each of its cuts is the general path's tangent of the box it names, to the last bit; a
    point inside a box gives None on both paths."""
    slots = min(slots, n - 1)
    rng = np.random.default_rng(seed)
    s = ObstacleSet(_boxes(rng, n, grid))
    pts = rng.integers(-10, 130, (20, 2)) * 0.05 if on_grid_points else rng.uniform(-1, 7, (20, 2))
    got = box_cuts(s, pts, 0.23, slots)
    with kernels.disabled():
        want = box_cuts(s, pts, 0.23, slots)
    if want is None:
        assert got is None
        return
    assert got is not None
    normal, offset, clear, source = got
    assert normal.shape == (20, slots, 2) and source.shape == offset.shape == (20, slots)
    np.testing.assert_array_equal(clear, np.sort(clear, axis=1))  # nearest first
    np.testing.assert_array_equal(clear, np.sort(want[2], axis=1))
    # The numpy cuts of every box (the general path), in the boxes' columns.
    e_normal, e_offset, e_clear = stage_cuts(s, pts, np.zeros(20), np.zeros(20), [0.0, 0.0], 0.23)
    np.testing.assert_array_equal(clear, np.sort(e_clear, axis=1)[:, :slots])
    for i in range(20):
        assert len(set(source[i].tolist())) == slots
        np.testing.assert_array_equal(e_clear[i, source[i]], clear[i])
        np.testing.assert_array_equal(e_offset[i, source[i]], offset[i])
        np.testing.assert_array_equal(e_normal[i, source[i]], normal[i])


@pytest.mark.kernels
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 300), st.booleans(), st.floats(0.0, 3.0))
def test_window_kernel_keeps_the_numpy_columns(seed, n, discs, size):
    """The compiled window test keeps exactly the columns numpy's keeps, in order, for boxes
    and for discs, moving ones swept over the times (the bounding boxes' edges included, and
    windows that only touch an obstacle): those whose own ``bounds`` at the first or the last
    time, or between, meet the window."""
    rng = np.random.default_rng(seed)
    obs: list = _boxes(rng, n, grid=bool(seed % 2))
    if discs:
        obs += [
            Circle(
                *rng.uniform(0, 6, 2), 0.3, tuple(rng.normal(0, 1, 2)), float(rng.uniform(-1, 1))
            )
            for _ in range(3)
        ]
        obs += [Circle(*rng.uniform(0, 6, 2), float(rng.uniform(0.1, 1.0))) for _ in range(3)]
    s = ObstacleSet(obs)
    side = seed % 5
    if side == 4 or not obs:
        x, y = rng.integers(0, 120, 2) * 0.05  # on the grid: edges that touch the window
        lo, hi = (float(x), float(y)), (float(x + size), float(y + size))
    else:  # a window that just touches one side of one obstacle's box at t = 0
        x0, y0, x1, y1 = s.obstacles[int(rng.integers(len(obs)))].bounds(0.0)
        lo, hi = [
            ((x1, y0), (x1 + size, y1)),
            ((x0 - size, y0), (x0, y1)),
            ((x0, y1), (x1, y1 + size)),
            ((x0, y0 - size), (x1, y0)),
        ][side]
    times = np.array([0.0, 2.0])
    got = s.within(lo, hi, times)
    with kernels.disabled():
        want = s.within(lo, hi, times)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)
    # The reference: each obstacle's own bounding boxes at both ends (motion is straight).
    meets = []
    for j, ob in enumerate(s.obstacles):
        (a0, b0, a1, b1), (c0, d0, c1, d1) = ob.bounds(0.0), ob.bounds(2.0)
        x0, y0, x1, y1 = min(a0, c0), min(b0, d0), max(a1, c1), max(b1, d1)
        if x1 >= lo[0] and x0 <= hi[0] and y1 >= lo[1] and y0 <= hi[1]:
            meets.append(j)
    np.testing.assert_array_equal(got, meets)


@pytest.mark.kernels
def test_box_kernel_refuses_a_point_inside_a_box():
    s = ObstacleSet([Box(0, 0, 1, 1), Box(3, 3, 4, 4), Box(5, 0, 6, 1)])
    assert box_cuts(s, np.array([[0.5, 0.5], [2.0, 2.0]]), 0.2, 2) is None
    assert box_cuts(s, np.array([[2.0, 2.0], [2.5, 2.0]]), 0.2, 2) is not None


def test_jit_switch(monkeypatch):
    """``LINMPC_JIT=0`` turns the kernels off; any value but 0 or 1 is refused by name."""
    monkeypatch.setattr(kernels, "_loaded", False)
    monkeypatch.setattr(kernels, "_kernels", {})
    monkeypatch.setattr(kernels, "_numba", None)
    monkeypatch.setenv("LINMPC_JIT", "0")
    kernels.load()
    assert kernels.get("box_cuts") is None and not kernels.enabled()
    monkeypatch.setattr(kernels, "_loaded", False)
    monkeypatch.setenv("LINMPC_JIT", "yes")
    with pytest.raises(ConfigError, match=r"LINMPC_JIT.*'yes'"):
        kernels.load()


def test_a_numba_that_cannot_compile_leaves_the_numpy_path_with_a_warning(monkeypatch):
    pytest.importorskip("numba")

    def broken(*args, **kwargs):
        raise TypeError("no such signature")

    monkeypatch.setattr(kernels, "_loaded", False)
    monkeypatch.setattr(kernels, "_kernels", {})
    monkeypatch.setattr(kernels, "_numba", None)
    monkeypatch.setenv("LINMPC_JIT", "1")
    monkeypatch.setattr(kernels, "_compile", broken)
    with pytest.warns(RuntimeWarning, match="could not compile.*no such signature"):
        kernels.load()
    assert kernels.get("box_cuts") is None and kernels.get("in_window") is None
    assert kernels.get("assemble") is None and kernels.model_kernel(Unicycle()) is None


def test_without_the_kernels_their_tests_skip_or_fail_when_they_are_required():
    """LINMPC_REQUIRE_KERNELS=1 (.ci/run) turns the skip of a test marked ``kernels`` into a
    failure: a numba that cannot compile them (here: LINMPC_JIT=0) is seen, not passed over."""
    root = Path(__file__).resolve().parent.parent
    test = "tests/test_twins.py::test_every_twin_gives_its_numpy_code_s_bits[assemble]"
    outcomes = []
    for required in ("0", "1"):
        env = {**os.environ, "LINMPC_JIT": "0", "LINMPC_REQUIRE_KERNELS": required}
        out = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", test],
            capture_output=True,
            text=True,
            env=env,
            cwd=root,
        )
        outcomes.append((out.returncode, out.stdout))
    (skip_code, skipped), (fail_code, failed) = outcomes
    assert skip_code == 0 and "1 skipped" in skipped
    assert fail_code == 1 and "LINMPC_REQUIRE_KERNELS=1 asks for them" in failed


def test_importing_linmpc_does_not_import_numba():
    """numba is imported where it is used, not by ``import linmpc``."""
    code = (
        "import sys, linmpc; a = 'numba' in sys.modules; "
        "from linmpc.compiled import kernels; kernels.load(); "
        "print(a, 'numba' in sys.modules, kernels.enabled())"
    )
    words = _fresh(code, "1")
    before, after, enabled = words
    assert before == "False"
    assert after == enabled


def test_the_kernels_load_for_the_scenarios_that_use_them_before_the_first_step():
    """A run among a few discs never imports numba (half a second of a short run); one with
    boxes gets its kernels when its tracker is built, not in a step."""
    code = (
        "import sys\n"
        "import linmpc\n"
        "from linmpc.compiled import kernels\n"
        "p = linmpc.plan(linmpc.load_scenario('uturn'))\n"
        "linmpc.simulate(p, linmpc.make_tracker(p))\n"
        "print('numba' in sys.modules, kernels._loaded)\n"
        "q = linmpc.plan(linmpc.load_scenario('corridor'))\n"
        "linmpc.make_tracker(q)\n"
        "print(kernels._loaded, kernels.enabled() == ('numba' in sys.modules))\n"
    )
    words = _fresh(code, "1")
    assert words == ["False", "False", "True", "True"]


def test_a_test_run_keeps_numbas_cache_out_of_the_checkout():
    numba = pytest.importorskip("numba")
    root = Path(kernels.__file__).resolve().parent.parent
    cache = Path(numba.config.CACHE_DIR).resolve()
    assert numba.config.CACHE_DIR and root not in cache.parents


# The compiled step ----------------------------------------------------------------------------
def _runs(p, **overrides):  # type: ignore[no-untyped-def]
    """The closed loop of ``p`` with every kernel, and all in numpy (the obstacles' own kernels
    off too)."""
    cfg = mpc_config(p.scenario, **overrides)
    tracker = LTVTracker(p.reference, cfg, compiled=True)
    assert tracker.compiled
    fast = simulate(p, tracker)
    with kernels.disabled():
        tracker = LTVTracker(p.reference, cfg)
        assert not tracker.compiled
        slow = simulate(p, tracker)
    return fast, slow


def _same_run(a, b) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert len(a.records) == len(b.records)
    for x, y in zip(a.records, b.records, strict=True):
        np.testing.assert_array_equal(x.states, y.states)
        np.testing.assert_array_equal(x.inputs, y.inputs)
        assert (x.status, x.iterations, x.warm_started) == (y.status, y.iterations, y.warm_started)


@pytest.mark.kernels
@pytest.mark.parametrize("name", shipped_scenarios())
def test_the_compiled_step_runs_the_numpy_steps_closed_loop_to_the_last_bit(name):
    """Every shipped scenario, the time reference and the progress one, every plan and every
    input the same bits with the kernels and without (the QPs of each step below)."""
    _same_run(*_runs(plan(load_scenario(name))))


@pytest.mark.kernels
@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("warehouse", {"horizon": 40}),
        ("clutter", {"horizon": 10, "reference": "time"}),
        ("paper", {"horizon": 30, "formulation": "condensed", "solver": "daqp"}),
        ("sealed_gap", {"horizon": 15, "solver": "piqp"}),
        ("uturn", {"reference": "progress"}),
        ("sealed_pocket", {"reference": "progress"}),
        ("along_path", {"reference": "progress", "horizon": 25}),
        ("warehouse", {"reference": "progress", "energy_weight": 0.5}),
    ],
)
def test_the_compiled_step_is_the_numpy_step_at_other_horizons_solvers_and_references(
    name, overrides
):
    pytest.importorskip(overrides.get("solver", "osqp"))
    _same_run(*_runs(plan(load_scenario(name)), **overrides))


@pytest.mark.kernels
def test_the_compiled_step_is_the_numpy_step_for_the_diffdrive_model():
    import dataclasses

    p = plan(dataclasses.replace(load_scenario("polygons"), model=DiffDrive()))
    _same_run(*_runs(p))


@pytest.mark.kernels
@pytest.mark.parametrize("name", ["corridor", "crossing", "polygons", "along_path"])
def test_each_step_s_qp_is_the_same_with_the_kernels_and_without(name):
    """Two trackers fed the same inputs step by step (scenarios with no replanning): the QP
    handed to the solver, its values, bounds, cost and nominal, bit for bit."""
    p = plan(load_scenario(name))
    cfg = mpc_config(p.scenario)
    fast = LTVTracker(p.reference, cfg, compiled=True)
    slow = LTVTracker(p.reference, cfg, compiled=False)
    own = fast.step
    count = 0

    def both(state, t, obstacles=()):  # type: ignore[no-untyped-def]
        nonlocal count
        u, record = own(state, t, obstacles)
        with kernels.disabled():
            v, _ = slow.step(state, t, obstacles)
        a, b = fast.last_qp(), slow.last_qp()
        for x, y in [(a.q, b.q), (a.l, b.l), (a.u, b.u), (a.A.data, b.A.data), (a.zbar, b.zbar)]:
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(u, v)
        count += 1
        return u, record

    fast.step = both  # type: ignore[method-assign]
    sim = simulate(p, fast)
    assert count == len(sim.records) > 100 and sim.replans == 0


def test_a_tracker_keeps_its_numpy_step_when_told_and_refuses_compiled_without_kernels():
    p = plan(load_scenario("uturn"))
    assert not LTVTracker(p.reference, compiled=False).compiled
    with kernels.disabled():
        assert not LTVTracker(p.reference).compiled  # built without them: keeps numpy
        with pytest.raises(ConfigError, match=r"compiled=True needs numba"):
            LTVTracker(p.reference, compiled=True)


def test_linmpc_jit_0_runs_the_numpy_step():
    code = (
        "import sys, linmpc\n"
        "p = linmpc.plan(linmpc.load_scenario('corridor'))\n"
        "t = linmpc.LTVTracker(p.reference)\n"
        "sim = linmpc.simulate(p, t)\n"
        "print(t.compiled, 'numba' in sys.modules, sim.reached_goal)\n"
    )
    words = _fresh(code, "0")
    assert words == ["False", "False", "True"]


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 4), st.integers(1, 20), st.booleans())
def test_the_disc_cuts_follow_the_rule_written_in_angles(seed, n, P, moving):
    """The cuts, compared as unit vectors, against the rule written in angles (arctan2,
    arccos): the radial cut, or the tangent through the robot turned to the passing side where
    the radial direction has not yet turned past it. A moving disc by the same rule in its own
    frame: the robot where it is relative to the disc now, the nominal relative to the disc at
    each stage, the side from the relative motion, the disc grown by the prediction. Wherever
    the decision is not within rounding of its boundary, the normals agree to 1e-9 and every
    cut is tangent to the (grown) disc."""
    rng = np.random.default_rng(seed)
    discs = [
        Circle(*rng.uniform(0, 5, 2), float(rng.uniform(0.1, 0.6)), tuple(rng.normal(0, 1, 2)))
        if moving
        else Circle(*rng.uniform(0, 5, 2), float(rng.uniform(0.1, 0.6)))
        for _ in range(n)
    ]
    s = ObstacleSet(discs)
    p, h = rng.uniform(0, 5, (P, 2)), rng.uniform(-4, 4, P)
    times, position, inflation = np.sort(rng.uniform(0, 2, P)), rng.uniform(0, 5, 2), 0.3
    now = float(times[0]) - 0.1
    grow = np.minimum(0.1 * (times - now), 0.3) if moving else np.zeros(P)
    side = np.empty(n)
    normal, offset, clear = stage_cuts(
        s, p, h, times, position, inflation, None, now=now, grow=grow
    )
    centre = s.centres(times)  # (P, n, 2)
    r = s.radii
    grown = r + inflation + grow[:, None]  # (P, n)
    d = p[:, None, :] - centre
    np.testing.assert_allclose(clear, np.hypot(d[..., 0], d[..., 1]) - r, atol=1e-12)
    e = position - s.centres(np.array([now])) if moving else position - centre
    phi, phi0 = np.arctan2(d[..., 1], d[..., 0]), np.arctan2(e[..., 1], e[..., 0])
    reach = np.arccos(np.minimum(grown / np.hypot(e[..., 0], e[..., 1]), 1.0))
    k = np.argmin(clear[:-1] if moving and P > 1 else clear, axis=0)  # (not the reseeded last)
    velocity = np.array([c.velocity for c in discs])
    for j in range(n):  # the side, without the ties and the groups
        a = h[k[j]]
        if moving:  # the direction of the nominal's motion relative to the disc, from now
            m = p[k[j]] - position - velocity[j] * (times[k[j]] - now)
            a = np.arctan2(m[1], m[0])
        cross = np.cos(a) * d[k[j], j, 1] - np.sin(a) * d[k[j], j, 0]
        side[j] = -np.sign(cross)
    centres_k = centre[k, range(n)]
    touching = np.hypot(*(centres_k[:, None] - centres_k[None]).T)
    plain = r + inflation
    if n > 1 and (touching < plain[:, None] + plain[None, :]).sum() > n:
        return  # a group shares one side: the rule above has no groups
    rel = side * ((phi - phi0 + np.pi) % (2 * np.pi) - np.pi)
    turned = (rel < reach) | (clear - grow[:, None] < inflation)
    angle = np.where(turned, phi0 + side * reach, phi)
    clear_of_boundary = np.abs(rel - reach) > 1e-6
    want = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    np.testing.assert_allclose(normal[clear_of_boundary], want[clear_of_boundary], atol=1e-9)
    np.testing.assert_allclose(np.hypot(normal[..., 0], normal[..., 1]), 1.0, atol=1e-12)
    # Tangent to the grown disc: the centre is grown behind the line.
    inside = np.einsum("pnd,pnd->pn", normal, centre) + grown
    np.testing.assert_allclose(offset, inside, atol=1e-12)
