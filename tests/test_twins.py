"""Every compiled twin on its own against the numpy code it stands in for, to the last bit.

The test is generated from the registry (:func:`linmpc.compiled.kernels.twins`, and each
model's :attr:`~linmpc.models.Model.linearise_loop`): one case a twin, on inputs drawn from a
seed, runs the twin's numpy code (named by the twin, ``module:qualname``) without the kernels and
with them, and the outputs must be the same bytes. A twin that has no case fails, and so does a
case whose compiled run never reaches its twin (the numpy code it names does not run it).

The tests that need numba are marked ``kernels``: skipped without it, failed with
``LINMPC_REQUIRE_KERNELS=1`` (``.ci/run``), so that a numba that cannot compile is seen.
"""

from __future__ import annotations

import contextlib
import copy
import importlib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc.compiled import kernels
from linmpc.compiled.twin import Twin
from linmpc.constraints import rows
from linmpc.constraints.cuts import CutContext
from linmpc.constraints.regions import Corridor
from linmpc.control.config import MPCConfig
from linmpc.models import MODELS, Model
from linmpc.obstacles import Box, Circle, ObstacleSet, Polygon
from linmpc.obstacles.box import Boxes
from linmpc.obstacles.circle import Discs
from linmpc.obstacles.polygon import Polygons
from linmpc.qp import assemble
from linmpc.qp.layout import SparseLayout
from linmpc.reference.progress import Progress

Rng = np.random.Generator
Case = Callable[[Callable[..., Any], "Counted", Rng], tuple[Any, Any]]


class Counted:
    """A kernel that counts its calls, so a case shows that its compiled run reached it."""

    def __init__(self, kernel: Any) -> None:
        self.kernel, self.calls = kernel, 0

    def __call__(self, *args: Any) -> Any:
        self.calls += 1
        return self.kernel(*args)


def numpy_code(twin: Twin) -> Callable[..., Any]:
    """The function a twin names (``module:qualname``)."""
    module, _, qualname = twin.numpy.partition(":")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    assert callable(obj), twin.numpy
    return obj  # type: ignore[no-any-return]


@contextlib.contextmanager
def registered(name: str, kernel: Counted) -> Iterator[None]:
    """The registry hands out ``kernel`` for ``name`` within the block."""
    saved = kernels._kernels[name]
    kernels._kernels[name] = kernel  # type: ignore[assignment]
    try:
        yield
    finally:
        kernels._kernels[name] = saved


def both(name: str, kernel: Counted, run: Callable[[], Any]) -> tuple[Any, Any]:
    """``run`` without the kernels, then with ``kernel`` registered for ``name``."""
    with kernels.disabled():
        want = run()
    with registered(name, kernel):
        got = run()
    return want, got


def same(want: Any, got: Any, where: str = "") -> None:
    """The same structure, and the same bytes in every array (so -0.0 is not 0.0)."""
    if isinstance(want, tuple | list):
        assert isinstance(got, tuple | list) and len(want) == len(got), where
        for i, (a, b) in enumerate(zip(want, got, strict=True)):
            same(a, b, f"{where}[{i}]")
        return
    if isinstance(want, np.ndarray) or isinstance(got, np.ndarray):
        a, b = np.asarray(want), np.asarray(got)
        assert a.shape == b.shape, (where, a.shape, b.shape)
        assert a.dtype == b.dtype, (where, a.dtype, b.dtype)
        if a.tobytes() != b.tobytes():
            np.testing.assert_array_equal(a, b, err_msg=where)  # shows where they differ
            raise AssertionError(f"{where}: equal values, other bits (signed zeros)")
        return
    assert want == got or (want != want and got != got), (where, want, got)


# Generated obstacles ---------------------------------------------------------------------------
def discs(rng: Rng, n: int, moving: bool = True, chain: bool = False) -> list[Circle]:
    """Discs, some moving; with ``chain``, in a row whose grown radii overlap (one group)."""
    out = []
    for i in range(n):
        centre = (1.0 + 0.5 * i, 2.0) if chain else tuple(rng.uniform(0, 5, 2))
        velocity = tuple(rng.normal(0, 1, 2)) if moving and rng.random() < 0.7 else (0.0, 0.0)
        out.append(
            Circle(*centre, float(rng.uniform(0.05, 0.6)), velocity, float(rng.uniform(0, 1)))
        )
    return out


def boxes(rng: Rng, n: int) -> list[Box]:
    """Boxes anywhere, or on a 5 cm grid as a map's are (many exact ties in distance)."""
    if rng.random() < 0.5:
        lo, size = rng.integers(0, 120, (n, 2)) * 0.05, rng.integers(1, 20, (n, 2)) * 0.05
    else:
        lo, size = rng.uniform(0, 6, (n, 2)), rng.uniform(0.01, 1.5, (n, 2))
    return [Box(x, y, x + w, y + h) for (x, y), (w, h) in zip(lo, size, strict=True)]


def polygons(rng: Rng, n: int) -> list[Polygon]:
    out = []
    for _ in range(n):
        centre, k = rng.uniform(1, 5, 2), int(rng.integers(3, 8))
        angles = np.sort(rng.choice(64, k, replace=False)) * (2 * np.pi / 64)
        ring = centre + rng.uniform(0.3, 1.0) * np.c_[np.cos(angles), np.sin(angles)]
        out.append(Polygon(ring.tolist()))
    return out


def points(rng: Rng, count: int, near: list[Any]) -> np.ndarray:
    """Points anywhere, on the 5 cm grid (edges and corners), and at the first discs' centres."""
    pts = [rng.uniform(-1, 7, (count, 2)), rng.integers(0, 120, (count, 2)) * 0.05]
    pts.append(np.array([[ob.x, ob.y] for ob in near[:2] if isinstance(ob, Circle)]).reshape(-1, 2))
    return np.ascontiguousarray(np.vstack(pts))


def fallback(count: int) -> np.ndarray:
    fb = np.zeros((count, 2))
    fb[:, 0] = 1.0
    return fb


# The cases, one a twin -------------------------------------------------------------------------
def nearest_case(name: str, kind: Callable[[Rng, int], list[Any]], group: type) -> Case:
    """The nearest points of one kind's group: points on edges and corners, at centres."""

    def case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
        members = kind(rng, int(rng.integers(1, 12)))
        g = group(members)
        p = points(rng, int(rng.integers(1, 6)), members)
        t = rng.uniform(0, 2, len(p)) if rng.random() < 0.5 else np.zeros(len(p))
        return both(name, kernel, lambda: fn(g, p, t, fallback(len(p))))

    return case


def box_cuts_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    n = int(rng.integers(2, 150))
    g = Boxes(boxes(rng, n))
    p = points(rng, 10, [])
    slots, inflation = int(rng.integers(1, min(6, n - 1) + 1)), float(rng.uniform(0, 0.5))
    return both("box_cuts", kernel, lambda: fn(g, p, inflation, slots))


def in_window_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    s = ObstacleSet(boxes(rng, int(rng.integers(0, 300))) + discs(rng, 3, moving=False))
    box = np.ascontiguousarray(np.hstack([g.bbox() for g in s.groups] or [np.zeros((4, 0))]))
    lo = tuple(rng.integers(0, 120, 2) * 0.05)
    hi = (lo[0] + float(rng.uniform(0, 3)), lo[1] + float(rng.uniform(0, 3)))
    return both("in_window", kernel, lambda: fn(box, lo, hi))


def swept_window_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    mover = Circle(*rng.uniform(0, 5, 2), float(rng.uniform(0.05, 0.6)), tuple(rng.normal(0, 1, 2)))
    obs = boxes(rng, int(rng.integers(0, 100))) + discs(rng, int(rng.integers(0, 8))) + [mover]
    s = ObstacleSet(obs)
    x0, y0 = rng.uniform(-1, 6, 2)
    lo, hi = (float(x0), float(y0)), (float(x0 + rng.uniform(0, 3)), float(y0 + rng.uniform(0, 3)))
    times = np.sort(rng.uniform(0, 3, int(rng.integers(2, 21))))
    return both("swept_window", kernel, lambda: fn(s, lo, hi, times))


def spread_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    k = int(rng.integers(1, 400))
    xy = rng.uniform(0, 5, (k, 2))
    if rng.random() < 0.5:  # a straight wall with a millimetre's noise, and a point on p
        xy[: k // 2, 1] = 1.0 + rng.normal(0, 1e-3, k // 2)
    p = rng.uniform(0, 5, (int(rng.integers(1, 25)), 2))
    p[0] = xy[0]
    radii = rng.uniform(0, 0.3, k) * (rng.random() < 0.5)
    count, inflation = int(rng.integers(1, 9)), float(rng.uniform(0, 0.5))
    within = [np.inf, float(rng.uniform(0.5, 4))][int(rng.integers(0, 2))]
    return both("spread", kernel, lambda: fn(xy, radii, p, inflation, count, within))


def first_stage_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    n = int(rng.integers(1, 10))
    obs: list[Any] = [Circle(*rng.uniform(0, 4, 2), float(rng.uniform(0.1, 0.8))) for _ in range(n)]
    obs += boxes(rng, n)
    if rng.random() < 0.5:  # the same disc twice, and one mirrored about the robot: equal gaps
        obs += [obs[0], Circle(2 * 2.0 - obs[0].x, obs[0].y, obs[0].radius)]
    s = ObstacleSet(obs)
    state = np.array([2.0, float(rng.uniform(0, 4)), float(rng.uniform(-3, 3))])
    limits = rows.Limits.of(MODELS["unicycle"](accel_max=1.0), 0.1, 1.0, 1.5)
    applied, slots = rng.uniform(-1, 1, 2), int(rng.integers(1, 7))

    def run() -> tuple[Any, ...]:
        out = (np.zeros((4, slots, 2)), np.full((4, slots), -np.inf), np.full((4, slots), -1))
        return (*fn(s, state, 0.0, 0.35, 0.3, limits, applied, *out), *out)

    return both("first_stage", kernel, run)


def disc_cuts_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    n, P = int(rng.integers(1, 7)), int(rng.integers(1, 26))
    members = discs(rng, n, moving=rng.random() < 0.5, chain=rng.random() < 0.3)
    s = ObstacleSet(members)
    p, h = rng.uniform(0, 5, (P, 2)), rng.uniform(-4, 4, P)
    position = rng.uniform(0, 5, 2)
    times = np.sort(rng.uniform(0, 2, P))
    at = rng.integers(4)
    if at == 1:  # a nominal point at a centre
        p[-1] = members[0].x, members[0].y
    elif at == 2:  # the robot at a centre
        position = np.array([members[0].x, members[0].y])
    elif at == 3:  # a nominal that runs through a centre, along its heading
        p = np.array([members[0].x, members[0].y]) + np.outer(np.linspace(-1, 1, P), [1.0, 0.0])
        h, times = np.zeros(P), np.zeros(P)
    ((group, own),) = s.parts()
    turn = bool(rng.random() < 0.8)
    now = float(times[0] - rng.uniform(0, 0.2)) if P else 0.0
    grow = np.minimum(rng.uniform(0, 0.1) * (times - now), 0.3)  # as prediction_growth's
    inflation = float(rng.uniform(0, 0.5))
    ctx = CutContext(h, times, position, inflation, (0, 0, 5, 5), turn, s, own, now, grow)
    return both("disc_cuts", kernel, lambda: fn(group, p, ctx))


def corridor(rng: Rng) -> tuple[Corridor, np.ndarray, np.ndarray]:
    """A corridor along a random path among random boxes and discs, and nominal states near the
    path with the robot at the first."""
    n = int(rng.integers(2, 8))
    angles = np.cumsum(rng.uniform(-1.2, 1.2, n - 1))
    lengths = rng.uniform(0.5, 3.0, (n - 1, 1))
    path = np.vstack([[0.0, 0.0], np.cumsum(lengths * np.c_[np.cos(angles), np.sin(angles)], 0)])
    lo, hi = path.min(axis=0) - 2.0, path.max(axis=0) + 2.0
    obs: list[Any] = []
    for _ in range(int(rng.integers(1, 12))):
        corner = rng.uniform(lo, hi)
        obs.append(Box(*corner, *(corner + rng.uniform(0.1, 1.0, 2))))
    obs += [Circle(*rng.uniform(lo, hi), float(rng.uniform(0.1, 0.5))) for _ in range(3)]
    static = ObstacleSet(obs)
    N = int(rng.integers(5, 30))
    along = np.linspace(0, 1, N + 1) ** 2 * (len(path) - 1) * rng.uniform(0.2, 1.0)
    if rng.random() < 0.5:  # at the path's vertices and halfway: pieces tied at a stage
        along = np.round(2 * along) / 2
    idx = np.minimum(along.astype(int), len(path) - 2)
    frac = (along - idx)[:, None]
    noise = rng.normal(0, 0.2, (N + 1, 2)) * (rng.random() < 0.5)
    states = np.zeros((N + 1, 3))
    states[:, :2] = path[idx] + frac * (path[idx + 1] - path[idx]) + noise
    states[:, 2] = rng.uniform(-3, 3, N + 1)
    arena = (float(lo[0] - 1), float(lo[1] - 1), float(hi[0] + 1), float(hi[1] + 1))
    return Corridor(path, static, 0.3, arena), np.ascontiguousarray(states), path


def stages_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    state = rng.bit_generator.state

    def run(k: Any) -> tuple[Any, ...]:
        rng.bit_generator.state = state  # the same corridor and states, built afresh
        corr, states, _ = corridor(rng)
        out = np.zeros(len(states) - 1, dtype=np.intp)
        pieces = fn(corr, states[0, :2].copy(), states, 8, k, out)
        return np.asarray(pieces, dtype=np.intp).copy(), corr.piece

    return run(None), run(kernel)


def region_rows_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    corr, states, _ = corridor(rng)
    stages = corr.stages(states[0, :2].copy(), states, 8)
    N, M = len(states) - 1, int(rng.integers(1, 9))
    taken = rng.integers(0, M + 1, N)  # slots some moving discs' cuts hold already
    arena_lo, arena_hi = np.full((N, 4), -np.inf), np.full((N, 4), np.inf)
    arena_lo[:, 0], arena_hi[:, 1] = corr_arena(corr)[0] + 0.3, corr_arena(corr)[2] - 0.3

    def slots() -> tuple[np.ndarray, ...]:
        free = (M - taken).astype(np.intp)
        normal = np.zeros((N, M, 2))
        offset = np.full((N, M), -np.inf)
        ids = np.full((N, M), -1, dtype=np.intp)
        for k in range(N):
            normal[k, : taken[k], 0], offset[k, : taken[k]], ids[k, : taken[k]] = 1.0, 0.5, 7
        return free, normal, offset, ids, np.zeros((N, 4)), np.zeros((N, 4))

    want, got = slots(), slots()
    fn(corr, stages, states[1:, :2], *want[:4])
    rows.region_boxes(stages, corr.boxes, arena_lo, arena_hi, *want[4:])
    lines = (corr.normals, corr.offsets, rows.LINE_IDS)
    kernel(*lines, stages, states, *got[:4], corr.boxes, arena_lo, arena_hi, *got[4:])
    return want, got


def corr_arena(corr: Corridor) -> tuple[float, float, float, float]:
    assert corr.arena is not None
    return corr.arena


def qp_layout(rng: Rng, progress: bool) -> SparseLayout:
    N, M = int(rng.integers(1, 25)), int(rng.integers(0, 6))
    model = MODELS[str(rng.choice(sorted(MODELS)))]()
    cfg = MPCConfig(model=model, reference="progress" if progress else "time")
    weights, path = cfg.weights(), cfg.progress_weights
    return SparseLayout(N, M, weights, 0.1, model, v_max=1.5, w_max=1.0, progress=path)


def assemble_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    state = rng.bit_generator.state

    def run(k: Any) -> tuple[Any, ...]:
        rng.bit_generator.state = state  # the same QP, on arrays of its own
        lay = qp_layout(rng, bool(rng.random() < 0.5))
        N, M = lay.N, lay.M
        lay.jac_A[:] = rng.normal(0, 1, lay.jac_A.shape)
        lay.jac_B[:] = rng.normal(0, 1, lay.jac_B.shape)
        offset = np.where(rng.random((N, M)) < 0.6, rng.normal(0, 3, (N, M)), -np.inf)
        normal = rng.normal(0, 1, (N, M, 2))
        ids = rng.integers(-1, 9, (N, M)).astype(np.intp)
        lower = np.zeros(lay.m)
        steady = bool(rng.random() < 0.5)
        cuts = assemble.Cuts(normal, offset, ids, lower[lay.r_obs].reshape(N, M), -1.0, steady)
        vectors = [rng.normal(0, 2, lay.n), rng.normal(0, 1, lay.n)]
        bounds = [lower, rng.normal(0, 1, lay.m) + 5.0]
        out = [np.empty(lay.n), np.empty(lay.m), np.empty(lay.m), np.empty(lay.m)]
        dev = assemble.Deviations(*vectors, *bounds, *out)
        a_data = np.empty(lay.A.nnz)
        assemble.Assembler(lay, cuts, dev, a_data, k)()
        return a_data, out[:3], lay.values.copy(), lower, ids

    return run(None), run(kernel)


def progress_rows_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    state = rng.bit_generator.state

    def run(k: Any) -> tuple[Any, ...]:
        rng.bit_generator.state = state
        lay = qp_layout(rng, True)
        N = lay.N
        theta = np.sort(rng.uniform(0, 10, N + 1))
        where = rng.normal(0, 3, (N, 2))
        angles = rng.uniform(-4, 4, N)
        tangents = np.ascontiguousarray(np.c_[np.cos(angles), np.sin(angles)])
        target = rng.uniform(0, 1.5, N)
        states = np.ascontiguousarray(rng.normal(0, 3, (N + 1, lay.nx)))
        into = (np.zeros(lay.m), np.zeros(lay.m), np.zeros(lay.n), np.zeros(lay.n))
        fn(lay, theta, where, tangents, target, float(theta[-1] + 1.0), states, into, k)
        return into, lay.values.copy()

    return run(None), run(kernel)


def progress_window_case(fn: Callable[..., Any], kernel: Counted, rng: Rng) -> tuple[Any, Any]:
    """Random paths (segments shorter than the heading span among them: repeated knots in the
    heading's interpolation), a robot anywhere near, a last plan to shift or none."""
    n, short, follows = int(rng.integers(2, 13)), bool(rng.random() < 0.5), rng.random() < 0.5
    angles = rng.uniform(-3, 3, n - 1)
    lengths = rng.uniform(0.01 if short else 0.3, 2.0, (n - 1, 1))
    path = np.vstack([[0.0, 0.0], np.cumsum(lengths * np.c_[np.cos(angles), np.sin(angles)], 0)])
    at = path[np.minimum(np.arange(4), n - 1)] + rng.normal(0, 0.3, (4, 2))
    headings = rng.uniform(-10, 10, 4)

    def run(k: Any) -> list[Any]:
        prog = Progress(15, 0.1, 1.0, 1.5)
        prog.kernel = k
        prog.use(path, lambda: path, 0.0)
        out = []
        for i in range(4):
            window = fn(prog, at[i], float(headings[i]), 0.8, follows and i > 0)
            prog.adopt(window.theta + 0.05 * np.arange(16))
            out.append([window.theta, window.points, window.tangents, window.headings])
            out.append([window.target, np.float64(prog.theta)])
        return out

    return run(None), run(kernel)


CASES: dict[str, Case] = {
    "disc_nearest": nearest_case("disc_nearest", lambda rng, n: discs(rng, n), Discs),
    "box_nearest": nearest_case("box_nearest", boxes, Boxes),
    "polygon_nearest": nearest_case("polygon_nearest", polygons, Polygons),
    "box_cuts": box_cuts_case,
    "in_window": in_window_case,
    "swept_window": swept_window_case,
    "first_stage": first_stage_case,
    "spread": spread_case,
    "disc_cuts": disc_cuts_case,
    "stages": stages_case,
    "region_rows": region_rows_case,
    "assemble": assemble_case,
    "progress_rows": progress_rows_case,
    "progress_window": progress_window_case,
}
"""Each twin's case: given its numpy code, its kernel and a generator, the outputs both ways."""

TWINS = sorted(kernels.twins(), key=lambda t: t.name)


def test_every_twin_has_its_case_and_names_numpy_code_that_exists():
    assert {t.name for t in TWINS} == set(CASES)
    assert len({t.name for t in TWINS}) == len(TWINS)
    for twin in TWINS:
        assert callable(numpy_code(twin)) and twin.signature


def test_the_comparison_sees_the_last_bit():
    same(np.array([1.0, 2.0]), np.array([1.0, 2.0]))
    for a, b in [([0.0], [-0.0]), ([1.0], [np.nextafter(1.0, 2.0)]), ([1], [1.0])]:
        with pytest.raises(AssertionError):
            same(np.array(a), np.array(b))


@pytest.mark.kernels
@pytest.mark.parametrize("twin", TWINS, ids=lambda t: t.name)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_every_twin_gives_its_numpy_code_s_bits(twin: Twin, seed: int) -> None:
    kernel = Counted(kernels.get(twin.name))
    want, got = CASES[twin.name](numpy_code(twin), kernel, np.random.default_rng(seed))
    assert kernel.calls > 0, f"{twin.numpy} did not run the {twin.name} kernel"
    same(want, got)


@pytest.mark.kernels
@pytest.mark.parametrize("name", sorted(MODELS))
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), N=st.integers(1, 40))
def test_every_model_s_loop_linearises_as_its_numpy_code(name: str, seed: int, N: int) -> None:
    """Each model's twin (its ``linearise`` and ``linearise_loop``): speeds near zero (the floor)
    and headings of many turns included."""
    model: Model = MODELS[name]()
    kernel = kernels.model_kernel(model)
    assert kernel is not None
    rng = np.random.default_rng(seed)
    states = rng.normal(0.0, 3.0, (N, model.nx)) * rng.choice([1e-3, 1.0, 30.0], (N, model.nx))
    inputs = rng.normal(0.0, 0.5, (N, model.nu)) * rng.choice([0.0, 1e-6, 1.0], (N, model.nu))
    floor = rng.uniform(0.0, 0.2, N)
    dt = float(rng.uniform(0.01, 0.5))
    want, got = [
        [np.tile(a, (N, 1)) for a in model.jacobian_constants(dt)] + [np.full((N, model.nx), 7.0)]
        for _ in range(2)
    ]
    model.linearise(states, inputs, dt, floor, *want)
    kernel(states, inputs, dt, floor, *got)
    same(want, got)


def test_copies_of_a_case_s_inputs_are_its_own():
    # The cases that rebuild their inputs do so from a saved generator state: the same draws.
    rng = np.random.default_rng(3)
    state = copy.deepcopy(rng.bit_generator.state)
    a = rng.normal(size=4)
    rng.bit_generator.state = state
    assert np.array_equal(a, rng.normal(size=4))
