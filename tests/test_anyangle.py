"""Lazy Theta* and shortcutting: visibility, length against the 8-connected optimum."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import (
    NoPathError,
    OccupancyGrid,
    astar,
    drop_repeats,
    line_of_sight,
    shortcut,
    straighten_stairs,
    theta_star,
)


@st.composite
def cases(draw: st.DrawFn):
    rows, cols = draw(st.integers(2, 24)), draw(st.integers(2, 24))
    occ = np.random.default_rng(draw(st.integers(0, 2**31 - 1))).random((rows, cols)) < draw(
        st.floats(0.0, 0.4)
    )
    free = np.argwhere(~occ)
    if len(free) == 0:
        occ[0, 0] = False
        free = np.argwhere(~occ)
    a = tuple(free[draw(st.integers(0, len(free) - 1))])
    b = tuple(free[draw(st.integers(0, len(free) - 1))])
    return occ, a, b


def polyline(cells: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum())


@settings(max_examples=200, deadline=None)
@given(cases())
def test_theta_star_is_visible_and_no_longer_than_a_star(case):
    occ, start, goal = case
    grid = OccupancyGrid(occ, 0.5)
    try:
        ref = astar(grid, start, goal)
    except NoPathError:
        with pytest.raises(NoPathError):
            theta_star(grid, start, goal)
        return
    path = theta_star(grid, start, goal)
    assert tuple(path.cells[0]) == start and tuple(path.cells[-1]) == goal
    for a, b in itertools.pairwise(path.cells):
        assert line_of_sight(grid, a, b)
    assert path.length == pytest.approx(polyline(path.cells) * 0.5)
    assert path.length <= ref.length + 1e-9
    assert path.length >= 0.5 * math.dist(start, goal) - 1e-9
    short = shortcut(grid, ref.cells)
    for a, b in itertools.pairwise(short):
        assert line_of_sight(grid, a, b)


def test_theta_star_goes_straight_in_open_space():
    grid = OccupancyGrid(np.zeros((30, 40), dtype=bool), 1.0)
    path = theta_star(grid, (0, 0), (29, 13))
    assert len(path.cells) == 2
    assert path.length == pytest.approx(math.hypot(29, 13))
    # 8-connected A* pays for the kink: 13 diagonal plus 16 straight steps.
    assert astar(grid, (0, 0), (29, 13)).length == pytest.approx(13 * math.sqrt(2) + 16)


def test_theta_star_turns_at_the_corner_of_a_wall():
    occ = np.zeros((21, 21), dtype=bool)
    occ[:15, 10] = True
    path = theta_star(OccupancyGrid(occ, 1.0), (0, 0), (0, 20))
    # Up to the wall's end, over it, down again: one or two turning points near (15, 9..11).
    assert 3 <= len(path.cells) <= 4
    assert (path.cells[1:-1, 0] == 15).all()
    assert path.length < astar(OccupancyGrid(occ, 1.0), (0, 0), (0, 20)).length


def test_a_staircase_becomes_its_diagonal():
    """Single-cell steps through a one-cell diagonal gap: one straight run through the middles
    of the steps, the ends kept; the reference through it then runs without stopping."""
    from linmpc import Reference

    stairs = np.array([(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3), (3, 3), (3, 4)], float)
    straight = straighten_stairs(stairs, 1.0)
    np.testing.assert_allclose(straight, [(0, 0), (0, 0.5), (3, 3.5), (3, 4)])
    zigzag = Reference.from_path(0.05 * stairs, 0.1, start_heading=math.pi / 2)
    run = Reference.from_path(0.05 * straight, 0.1, start_heading=math.pi / 2)
    assert run.duration < 0.5 * zigzag.duration
    # Corners between longer segments are kept as they are.
    corner = np.array([(0, 0), (0, 5), (4, 5)], float)
    np.testing.assert_array_equal(straighten_stairs(corner, 1.0), corner)


@settings(max_examples=200, deadline=None)
@given(cases())
def test_straightened_paths_stay_in_free_cells(case):
    """Every point of the straightened shortcut path lies in a free cell (sampled densely), its
    ends are kept and it is no longer than the path it straightens."""
    occ, start, goal = case
    grid = OccupancyGrid(occ, 0.5)
    try:
        ref = astar(grid, start, goal)
    except NoPathError:
        return
    pts = grid.centers(shortcut(grid, ref.cells))
    out = straighten_stairs(pts, 0.5)
    np.testing.assert_array_equal(out[[0, -1]], pts[[0, -1]])
    assert polyline(out) <= polyline(pts) + 1e-9
    f = np.linspace(0.0, 1.0, 41)[:, None, None]
    samples = (out[:-1] + f * np.diff(out, axis=0)).reshape(-1, 2)
    cells = np.array([grid.cell_of(x, y) for x, y in samples], dtype=int).reshape(-1, 2)
    assert not occ[cells[:, 0], cells[:, 1]].any()


@settings(max_examples=60)
@given(
    st.lists(st.tuples(st.integers(-5, 5), st.integers(-5, 5)), min_size=1, max_size=12),
    st.lists(st.integers(0, 3), min_size=12, max_size=12),
)
def test_drop_repeats_keeps_each_point_that_differs_from_the_one_before(points, repeats):
    # Each point repeated 0 to 3 more times, some with a jitter below the tolerance.
    path = [p for p, n in zip(points, repeats, strict=False) for _ in range(1 + n)]
    jittered = np.array(path, dtype=float) + 1e-12 * (np.arange(len(path)) % 2)[:, None]
    expected = [points[0]]
    for p in points[1:]:
        if p != expected[-1]:
            expected.append(p)
    np.testing.assert_allclose(drop_repeats(jittered), expected, atol=1e-11)


@settings(max_examples=150, deadline=None)
@given(cases())
def test_the_compiled_theta_star_makes_the_python_loops_steps(case):
    """With numba, theta_star runs compiled; it must take the same steps as the Python loop:
    the same turning points, cost and expansions, or the same NoPathError."""
    from planners import NoPathError, compiled

    if compiled.theta_search() is None:
        pytest.skip("no numba, or LINMPC_JIT=0")
    occ, start, goal = case
    grid = OccupancyGrid(occ, 0.5)
    try:
        fast = theta_star(grid, start, goal)
    except NoPathError:
        with compiled.disabled(), pytest.raises(NoPathError):
            theta_star(grid, start, goal)
        return
    with compiled.disabled():
        plain = theta_star(grid, start, goal)
    np.testing.assert_array_equal(fast.cells, plain.cells)
    assert fast.cost == plain.cost and fast.expanded == plain.expanded
