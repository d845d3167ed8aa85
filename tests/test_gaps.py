"""planners.narrowest_gap: the bottleneck of the widest way, checked against scipy's csgraph."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from planners import OccupancyGrid, narrowest_gap


def _joined(mask: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether a and b are 4-connected within ``mask``: components of scipy's csgraph."""
    idx = np.arange(mask.size).reshape(mask.shape)
    right = mask[:, :-1] & mask[:, 1:]
    up = mask[:-1, :] & mask[1:, :]
    src = np.concatenate([idx[:, :-1][right], idx[:-1, :][up]])
    dst = np.concatenate([idx[:, 1:][right], idx[1:, :][up]])
    graph = coo_matrix((np.ones(src.size), (src, dst)), shape=(mask.size, mask.size))
    _, comp = connected_components(graph, directed=False)
    return bool(mask[a] and mask[b] and comp[idx[a]] == comp[idx[b]])


@settings(max_examples=60, deadline=None)
@given(st.integers(4, 18), st.integers(4, 18), st.floats(0.0, 0.45), st.integers(0, 2**31 - 1))
def test_the_gap_is_the_bottleneck_of_the_widest_way(rows, cols, density, seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < density
    free = np.argwhere(~occ)
    if len(free) < 2:
        return
    a, b = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
    grid = OccupancyGrid(occ, 0.25)
    gap = narrowest_gap(grid, a, b)
    if gap is None:
        assert not _joined(~occ, a, b)
        return
    dist = ndimage.distance_transform_edt(np.pad(~occ, 1, constant_values=False))[1:-1, 1:-1]
    level = dist[gap.cell]
    # The bottleneck: a way exists through cells at least this far from every blocked one, and
    # none through cells farther.
    assert _joined(dist >= level - 1e-9, a, b)
    assert not _joined(dist > level + 1e-9, a, b)
    # Its width: the shortest run of free cells through it, by row, column or diagonal.
    runs = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        line = [
            (gap.cell[0] + k * dr, gap.cell[1] + k * dc)
            for k in range(-max(rows, cols), max(rows, cols) + 1)
        ]
        inside = [bool(0 <= r < rows and 0 <= c < cols and not occ[r, c]) for r, c in line]
        mid = max(rows, cols)
        lo = mid
        while lo > 0 and inside[lo - 1]:
            lo -= 1
        hi = mid
        while hi < len(line) - 1 and inside[hi + 1]:
            hi += 1
        runs.append((hi - lo + 1) * np.hypot(dr, dc))
    assert gap.width == pytest.approx(0.25 * min(runs))


def test_a_corridor_is_as_wide_as_its_free_cells():
    occ = np.zeros((41, 41), dtype=bool)
    occ[:, 19:22] = True
    occ[18:23, 19:22] = False  # a doorway 5 cells high in a 3-cell wall
    gap = narrowest_gap(OccupancyGrid(occ, 0.1), (20, 8), (20, 32))
    assert gap is not None
    assert gap.width == pytest.approx(0.5)
    assert gap.cell[0] == 20 and 19 <= gap.cell[1] <= 21


def test_an_enclosed_goal_has_no_gap_and_a_blocked_end_is_refused():
    occ = np.zeros((10, 10), dtype=bool)
    occ[3:7, 3] = occ[3:7, 6] = occ[3, 3:7] = occ[6, 3:7] = True
    grid = OccupancyGrid(occ, 1.0)
    assert narrowest_gap(grid, (0, 0), (4, 4)) is None
    with pytest.raises(ValueError, match="goal"):
        narrowest_gap(grid, (0, 0), (3, 3))
