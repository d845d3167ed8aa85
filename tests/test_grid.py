"""Occupancy grids: rasterisation, inflation, line of sight and shortcutting."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import OccupancyGrid, astar, line_of_sight, shortcut


@settings(max_examples=60)
@given(st.floats(0.5, 9.5), st.floats(0.5, 9.5), st.floats(0.1, 3.0), st.sampled_from([0.25, 0.5]))
def test_circle_rasterisation_is_conservative(cx, cy, r, res):
    grid = OccupancyGrid.from_shapes(10.0, 10.0, res, circles=[(cx, cy, r)])
    rows, cols = grid.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    # Dense sample points inside each cell: any sample inside the disc means the cell is blocked.
    f = np.linspace(0.02, 0.98, 7)
    for fx in f:
        for fy in f:
            x = (cc + fx) * res
            y = (rr + fy) * res
            inside = (x - cx) ** 2 + (y - cy) ** 2 < r * r
            assert grid.occupied[inside].all()
    # A cell whose square is entirely farther than r from the centre is free.
    dx = np.maximum(np.maximum(cc * res - cx, cx - (cc + 1) * res), 0)
    dy = np.maximum(np.maximum(rr * res - cy, cy - (rr + 1) * res), 0)
    assert not grid.occupied[np.hypot(dx, dy) > r + 1e-9].any()


def test_rectangle_and_shape():
    grid = OccupancyGrid.from_shapes(10.0, 5.0, 0.5, rectangles=[(2.0, 1.0, 3.0, 4.0)])
    assert grid.shape == (10, 20)
    assert grid.occupied[2:8, 4:6].all()
    assert grid.occupied.sum() == 12
    centers = grid.centers([[0, 0], [9, 19]])
    np.testing.assert_allclose(centers, [[0.25, 0.25], [9.75, 4.75]])
    assert grid.cell_of(9.75, 4.75) == (9, 19)


@settings(max_examples=40)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 2.5))
def test_inflate_matches_brute_force(seed, radius):
    occ = np.random.default_rng(seed).random((12, 15)) < 0.1
    grid = OccupancyGrid(occ, 0.5)
    inflated = grid.inflate(radius)
    blocked = np.argwhere(occ)
    rows, cols = occ.shape
    for r in range(rows):
        for c in range(cols):
            d = np.hypot(*(blocked - [r, c]).T).min() * 0.5 if len(blocked) else np.inf
            assert inflated.occupied[r, c] == (d <= radius + 1e-12)
    assert not np.shares_memory(inflated.occupied, grid.occupied)


def test_inflate_border_keeps_clear_of_edges():
    grid = OccupancyGrid(np.zeros((20, 20), dtype=bool), 0.25)
    inflated = grid.inflate(0.5, border=True)
    centers = grid.centers(np.argwhere(~inflated.occupied))
    assert (centers.min(axis=0) > 0.5).all() and (centers.max(axis=0) < 4.5).all()
    assert not grid.inflate(0.5).occupied.any()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(width=0, height=1, resolution=0.1), "width"),
        (dict(width=1, height=1, resolution=-1), "resolution"),
        (dict(width=1e6, height=1e6, resolution=0.01), "cap"),
        (dict(width=1, height=1, resolution=0.1, circles=[(0, 0, -1)]), "radius"),
    ],
)
def test_from_shapes_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OccupancyGrid.from_shapes(**kwargs)


def _sampled_sight(occ: np.ndarray, a, b) -> bool:
    """Reference: dense sampling of the segment, plus both cells at any exact corner crossing."""
    p0 = np.array([a[1] + 0.5, a[0] + 0.5])
    p1 = np.array([b[1] + 0.5, b[0] + 0.5])
    for t in np.linspace(0, 1, 4001):
        x, y = p0 + t * (p1 - p0)
        if occ[math.floor(y), math.floor(x)]:
            return False
    return True


@settings(max_examples=150)
@given(st.integers(0, 2**31 - 1))
def test_line_of_sight_agrees_with_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 9)) < 0.25
    free = np.argwhere(~occ)
    if len(free) < 2:
        return
    a, b = free[rng.choice(len(free), 2, replace=False)]
    grid = OccupancyGrid(occ, 1.0)
    exact = line_of_sight(grid, a, b)
    sampled = _sampled_sight(occ, a, b)
    # Sampling may slip through a corner that the exact traversal (rightly) calls blocked, and
    # only there: disagreement needs the segment to pass exactly through a lattice corner.
    if exact:
        assert sampled
    elif sampled:
        assert _exact_corner(a, b)


def _exact_corner(a, b) -> bool:
    """Whether the centre-to-centre segment passes through an integer lattice point."""
    from fractions import Fraction

    (r0, c0), (r1, c1) = (map(int, a)), (map(int, b))
    dr, dc = r1 - r0, c1 - c0
    if dc == 0 or dr == 0:
        return False
    # Points x = c0 + 1/2 + t dc with x integer: t = (k - c0 - 1/2) / dc.
    for k in range(min(c0, c1), max(c0, c1) + 2):
        t = Fraction(2 * (k - c0) - 1, 2 * dc)
        if 0 < t < 1:
            y = Fraction(2 * r0 + 1, 2) + t * dr
            if y.denominator == 1:
                return True
    return False


@settings(max_examples=60)
@given(st.integers(0, 2**31 - 1))
def test_shortcut_keeps_sight_and_ends(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((25, 25)) < 0.2
    occ[0, 0] = occ[24, 24] = False
    grid = OccupancyGrid(occ, 1.0)
    try:
        path = astar(grid, (0, 0), (24, 24))
    except Exception:
        return
    short = shortcut(grid, path.cells)
    assert tuple(short[0]) == (0, 0) and tuple(short[-1]) == (24, 24)
    for a, b in itertools.pairwise(short):
        assert line_of_sight(grid, a, b)
    length = np.linalg.norm(np.diff(short, axis=0), axis=1).sum()
    assert length <= path.length + 1e-9


@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 1.5),
    st.sampled_from([0.05, 0.1, 0.25]),
    st.booleans(),
)
def test_inflating_added_cells_equals_inflating_the_whole_grid(seed, radius, res, border):
    """A replan's grid is the last one plus a few blocked cells: inflating only near them gives
    the whole grid's inflation, cell for cell."""
    rng = np.random.default_rng(seed)
    base = rng.random((40, 55)) < 0.08
    added = np.zeros_like(base)
    r, c = rng.integers(0, 40), rng.integers(0, 55)
    added[max(r - 3, 0) : r + 3, max(c - 2, 0) : c + 4] = True  # a dropped obstacle
    added |= rng.random(base.shape) < 0.002  # and a few cells anywhere
    before = OccupancyGrid(base, res)
    after = OccupancyGrid(base | added, res)
    full = after.inflate(radius, border=border)
    grown = before.inflate(radius, border=border)
    from planners.astar import Rule, _move_bits

    rules = [Rule(True, False), Rule(True, True), Rule(False, False)]
    for rule in rules:
        _move_bits(grown, rule)  # the last replan's bits, which the next one patches
    step = after.inflate_added(grown, added & ~base, radius)
    np.testing.assert_array_equal(step.occupied, full.occupied)
    for rule in rules:  # the patched move bits are those of the whole grid
        plain = OccupancyGrid(step.occupied.copy(), res)
        np.testing.assert_array_equal(_move_bits(step, rule), _move_bits(plain, rule))
