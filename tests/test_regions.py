"""The convex free regions along the path (linmpc.constraints.regions) and the detour round an
obstacle the path runs into (linmpc.constraints.detour): properties checked against the obstacles'
own clearances, not against the code that builds the regions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from linmpc.constraints.detour import detour
from linmpc.constraints.regions import MAX_PLANES, SIMPLIFY, Corridor, pieces
from linmpc.obstacles import Box, Circle, ObstacleSet, Polygon
from linmpc.reference.polyline import simplify

INFLATION = 0.53


def _obstacles(draw: st.DrawFn, count: int) -> list[object]:
    """Obstacles placed beside the straight path y = 0, x in [0, 20], never on it."""
    out: list[object] = []
    for _ in range(count):
        x = draw(st.floats(1.0, 19.0))
        side = draw(st.sampled_from([-1.0, 1.0]))
        gap = draw(st.floats(INFLATION + 0.05, 3.0))
        size = draw(st.floats(0.2, 1.5))
        kind = draw(st.sampled_from(["disc", "box", "triangle"]))
        if kind == "disc":
            out.append(Circle(x, side * (gap + size), size))
        elif kind == "box":
            y0 = gap if side > 0 else -gap - size
            out.append(Box(x - size / 2, y0, x + size / 2, y0 + size))
        else:
            base = side * gap
            tip = side * (gap + size)
            out.append(Polygon([(x - size, base), (x + size, base), (x, tip)]))
    return out


@st.composite
def scenes(draw: st.DrawFn) -> tuple[np.ndarray, ObstacleSet]:
    bend = draw(st.floats(-0.6, 0.6))
    path = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 10.0 * np.tan(bend)]])
    dense = np.vstack([np.linspace(a, b, 200) for a, b in itertools.pairwise(path)])
    # Only the obstacles the path clears, grown (the bend may bring one nearer).
    kept = [
        ob
        for ob in _obstacles(draw, draw(st.integers(1, 6)))
        if ObstacleSet([ob]).least_clearance(dense, np.zeros(len(dense))).min() >= INFLATION + 0.01
    ]
    return path, ObstacleSet(kept)


@settings(max_examples=60, deadline=None)
@given(scenes())
def test_every_region_holds_its_piece_and_no_obstacle(
    scene: tuple[np.ndarray, ObstacleSet],
) -> None:
    """Each piece's region holds the whole piece, and no point of the region within its local
    box comes nearer than the inflation to any obstacle (checked on random points, with each
    obstacle's own clearance)."""
    path, static = scene
    corridor = Corridor(path, static, INFLATION)
    corridor.build(np.arange(len(corridor)))
    rng = np.random.default_rng(0)
    for j in range(len(corridor)):
        n, b = corridor.normals[j], corridor.offsets[j]
        used = np.isfinite(b)
        assert used.sum() <= MAX_PLANES
        for end in (corridor.starts[j], corridor.ends[j]):
            assert (n[used] @ end >= b[used] - 1e-9).all(), f"piece {j} not held"
        if not len(static) or used.sum() == MAX_PLANES:
            continue
        box = corridor.boxes[j]
        pts = rng.uniform(box[:2], box[2:], size=(4000, 2))
        inside = (pts @ n[used].T >= b[used]).all(axis=1)
        if inside.any():
            clear = static.least_clearance(pts[inside], np.zeros(int(inside.sum())))
            assert clear.min() >= INFLATION - 1e-6, f"piece {j}: a region point in an obstacle"


def test_a_stage_near_an_obstacle_has_rows() -> None:
    """A stage beside an obstacle gets its lines (a corridor that silently dropped them would
    still reach goals by tracking the path)."""
    static = ObstacleSet([Circle(5.0, 1.2, 0.5), Box(8.0, -2.0, 9.0, -0.8)])
    corridor = Corridor(np.array([[0.0, 0.0], [12.0, 0.0]]), static, INFLATION)
    points = np.column_stack([np.linspace(3.0, 10.0, 20), np.zeros(20)])
    stages = corridor.assign(points, corridor.locate(points[0], 20), 20)
    for k, p in enumerate(points):
        used = np.isfinite(corridor.offsets[stages[k]])
        if static.least_clearance(p[None], np.zeros(1))[0] < 1.5:
            assert used.any(), f"stage at x = {p[0]:.1f} has no line"


def test_stages_go_forward_and_ties_go_forward() -> None:
    corridor = Corridor(np.array([[0.0, 0.0], [5.0, 0.0]]), ObstacleSet(), INFLATION)
    points = np.column_stack([np.linspace(0.0, 5.0, 30), np.zeros(30)])
    stages = corridor.assign(points, 0, 10)
    assert (np.diff(stages) >= 0).all()
    joint = corridor.ends[0]
    assert corridor.assign(joint[None], 0, 10)[0] == 1  # at the joint: the next piece


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.3, 1.5),
    st.floats(-0.3, 0.3),
    st.floats(4.0, 16.0),
)
def test_a_detour_clears_the_obstacle_the_path_runs_into(r: float, dy: float, x: float) -> None:
    """A disc on the path: the way round clears it, grown, everywhere; the ends stay."""
    # The path's samples (every 0.1 m) run into it; a disc that only grazes the path between
    # two samples gets no detour, and the regions' nearest lines push the robot aside instead.
    assume(abs(dy) <= r - 0.05)
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    static = ObstacleSet([Circle(x, dy, r)])
    found = detour(path, static, INFLATION, (-2.0, -8.0, 22.0, 8.0))
    assert found.sides, "no way round in an open arena"
    clear = static.least_clearance(found.path, np.zeros(len(found.path)))
    assert clear.min() >= INFLATION
    np.testing.assert_allclose(found.path[0], path[0])
    np.testing.assert_allclose(found.path[-1], path[-1])
    # The path's own points through the disc are moved onto the way round.
    half = np.sqrt(r**2 - dy**2)
    through = np.column_stack([np.linspace(x - half, x + half, 9), np.zeros(9)])
    moved = found.around(through)
    assert static.least_clearance(moved, np.zeros(9)).min() >= INFLATION - 0.05


def test_a_sealed_way_is_left_as_it_is() -> None:
    """A disc that fills a corridor from wall to wall: no way round, no side, the path kept."""
    walls = [Box(0.0, 1.0, 20.0, 2.0), Box(0.0, -2.0, 20.0, -1.0)]
    static = ObstacleSet([*walls, Circle(10.0, 0.0, 1.0)])
    path = np.array([[1.0, 0.0], [19.0, 0.0]])
    found = detour(path, static, INFLATION, (0.0, -2.0, 20.0, 2.0))
    assert not found.sides and not found.stretches
    corridor = Corridor(path, static, INFLATION, (0.0, -2.0, 20.0, 2.0))
    j = int(np.argmin(np.hypot(*(0.5 * (corridor.starts + corridor.ends) - [10.0, 0.0]).T)))
    corridor.build(np.array([j]))
    n, b = corridor.normals[j], corridor.offsets[j]
    wall = np.isfinite(b) & (n[:, 0] < -0.99)
    assert wall.any(), "no wall in front of the disc that seals the way"


def test_simplify_and_pieces() -> None:
    pts = np.column_stack([np.linspace(0.0, 10.0, 101), np.zeros(101)])
    assert len(simplify(pts, SIMPLIFY)) == 2
    starts, ends = pieces(simplify(pts, SIMPLIFY), 1.0)
    assert len(starts) == 10
    np.testing.assert_allclose(np.hypot(*(ends - starts).T), 1.0)
    np.testing.assert_allclose(starts[1:], ends[:-1])  # the pieces join up


def test_the_safe_input_keeps_the_hard_cuts_or_comes_nearest_to_them() -> None:
    """Closed-form unicycle steps against one hard cut ``x <= 2.9`` (its normal (-1, 0))."""
    from linmpc.control.safety import safe_input
    from linmpc.models import Unicycle

    model, dt = Unicycle(), 0.1
    hard = (np.array([[-1.0, 0.0]]), np.array([-2.9]))
    brake = np.zeros(2)
    # Standing at x = 2.8 keeps the cut: an input that drives past it is cut back to the
    # share that stops at it, x = 2.8 + 0.1 * share * 2 = 2.9.
    s = np.array([2.8, 6.0, 0.0])
    out = safe_input(model, dt, hard, s, np.array([2.0, 0.0]), brake)
    assert out[0] == pytest.approx(1.0, abs=1e-3)
    # Inside (x = 3.0) braking breaks it too (the leave rule asks to back out): the input that
    # comes nearer is applied, whether it keeps the cut or falls just short of it.
    s = np.array([3.0, 6.0, 0.0])
    short = np.array([-0.99, 0.0])  # to x = 2.901
    np.testing.assert_array_equal(safe_input(model, dt, hard, s, short, brake), short)
    worse = np.array([0.5, 0.0])  # forwards, deeper in: braking is nearer
    np.testing.assert_array_equal(safe_input(model, dt, hard, s, worse, brake), brake)


@st.composite
def static_sets(draw: st.DrawFn) -> ObstacleSet:
    """Up to 80 boxes (more than the exact window test takes), a few discs and a triangle."""
    coords = st.floats(0.0, 12.0)
    boxes = []
    for _ in range(draw(st.integers(0, 80))):
        x, y = draw(coords), draw(coords)
        w, h = draw(st.floats(0.05, 2.0)), draw(st.floats(0.05, 2.0))
        boxes.append(Box(x, y, x + w, y + h))
    discs = [
        Circle(draw(coords), draw(coords), draw(st.floats(0.1, 1.5)))
        for _ in range(draw(st.integers(0, 3)))
    ]
    extra = [Polygon([[5.0, 5.0], [6.0, 5.0], [5.5, 6.0]])] if draw(st.booleans()) else []
    return ObstacleSet([*discs, *boxes, *extra])


@settings(max_examples=60, deadline=None)
@given(static_sets(), st.floats(0.1, 0.8))
def test_the_detours_windowed_clearances_agree_with_every_obstacle(static, reach):
    """The detour's local cell clearances (boxes by their grown blocks, capped at the reach)
    and its path clearances (a chunk at a time, against the obstacles in reach) agree with
    every obstacle's distance to every point, at the thresholds the detour reads."""
    from linmpc.constraints.detour import GRID, _cell_clearance, _path_clearance

    corner, rows, cols = np.array([1.3, 0.7]), 60, 70
    gx, gy = np.meshgrid(corner[0] + GRID * np.arange(cols), corner[1] + GRID * np.arange(rows))
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    full = static.least_clearance(centres, np.zeros(len(centres)))
    cells = _cell_clearance(static, centres, corner, rows, cols, reach)
    np.testing.assert_allclose(cells, np.clip(full, 0.0, reach), atol=1e-12)
    path = np.column_stack([np.linspace(0.0, 12.0, 150), np.linspace(12.0, 3.0, 150)])
    clear = _path_clearance(static, path, reach)
    exact = static.least_clearance(path, np.zeros(len(path)))
    np.testing.assert_array_equal(clear <= 0.0, exact <= 0.0)
    np.testing.assert_array_equal(clear >= reach, exact >= reach)
    near = exact < reach
    np.testing.assert_allclose(clear[near], exact[near])
