"""A* against an independent reference: scipy's csgraph Dijkstra on the same move graph."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planners import NoPathError, OccupancyGrid, astar, path_length
from planners.astar import ENGINES

SQRT2 = math.sqrt(2.0)


def move_graph(
    occ: np.ndarray, diagonal: bool, corner_cutting: bool, costs: np.ndarray | None = None
) -> csr_matrix:
    """The grid's move graph, built cell by cell from the contract's rule (not from astar).

    With ``costs`` a step costs its length times the mean cost of its two cells.
    """
    rows, cols = occ.shape
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            if occ[r, c]:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if (dr, dc) == (0, 0) or (not diagonal and dr and dc):
                        continue
                    rr, cc = r + dr, c + dc
                    if not (0 <= rr < rows and 0 <= cc < cols) or occ[rr, cc]:
                        continue
                    if dr and dc and not corner_cutting and (occ[r + dr, c] or occ[r, c + dc]):
                        continue
                    src.append(r * cols + c)
                    dst.append(rr * cols + cc)
                    step = SQRT2 if dr and dc else 1.0
                    if costs is not None:
                        step *= 0.5 * (costs[r, c] + costs[rr, cc])
                    w.append(step)
    return csr_matrix((w, (src, dst)), shape=(rows * cols, rows * cols))


@st.composite
def grids(draw: st.DrawFn) -> tuple[np.ndarray, tuple[int, int], tuple[int, int]]:
    rows = draw(st.integers(2, 14))
    cols = draw(st.integers(2, 14))
    density = draw(st.floats(0.0, 0.45))
    seed = draw(st.integers(0, 2**31 - 1))
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    free = np.argwhere(~occ)
    if len(free) == 0:
        occ[0, 0] = False
        free = np.argwhere(~occ)
    i = draw(st.integers(0, len(free) - 1))
    j = draw(st.integers(0, len(free) - 1))
    return occ, tuple(free[i]), tuple(free[j])


def check_path(occ: np.ndarray, cells: np.ndarray, corner_cutting: bool, diagonal: bool) -> None:
    assert not occ[cells[:, 0], cells[:, 1]].any(), "a path cell is blocked"
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all(), "consecutive cells are not 8-adjacent"
    if not diagonal:
        assert (np.abs(steps).sum(axis=1) == 1).all(), "a diagonal step on a 4-connected grid"
    if not corner_cutting:
        for (r, c), (dr, dc) in zip(cells[:-1], steps, strict=True):
            if dr and dc:
                assert not occ[r + dr, c] and not occ[r, c + dc], "a step cuts a corner"


@settings(max_examples=250)
@given(
    grids(),
    st.sampled_from(["octile", "euclidean", "zero"]),
    st.booleans(),
    st.sampled_from(ENGINES),
)
def test_length_matches_dijkstra(case, heuristic, corner_cutting, engine):
    occ, start, goal = case
    res = 0.5
    grid = OccupancyGrid(occ, res)
    graph = move_graph(occ, True, corner_cutting)
    cols = occ.shape[1]
    expected = dijkstra(graph, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]]
    if not np.isfinite(expected):
        with pytest.raises(NoPathError):
            astar(
                grid, start, goal, heuristic=heuristic, corner_cutting=corner_cutting, engine=engine
            )
        return
    path = astar(
        grid, start, goal, heuristic=heuristic, corner_cutting=corner_cutting, engine=engine
    )
    assert path.length == pytest.approx(expected * res, abs=1e-9)
    assert tuple(path.cells[0]) == start and tuple(path.cells[-1]) == goal
    assert path.length == pytest.approx(path_length(path.cells, res))
    check_path(occ, path.cells, corner_cutting, True)
    assert path.expanded >= 1


@settings(max_examples=80)
@given(grids(), st.sampled_from(ENGINES))
def test_manhattan_is_four_connected_and_optimal(case, engine):
    occ, start, goal = case
    grid = OccupancyGrid(occ, 1.0)
    cols = occ.shape[1]
    expected = dijkstra(move_graph(occ, False, False), indices=start[0] * cols + start[1])[
        goal[0] * cols + goal[1]
    ]
    if not np.isfinite(expected):
        with pytest.raises(NoPathError):
            astar(grid, start, goal, heuristic="manhattan", engine=engine)
        return
    path = astar(grid, start, goal, heuristic="manhattan", engine=engine)
    assert path.length == pytest.approx(expected)
    check_path(occ, path.cells, False, False)


@settings(max_examples=80)
@given(grids(), st.floats(1.0, 3.0))
def test_weighted_astar_is_bounded(case, weight):
    occ, start, goal = case
    grid = OccupancyGrid(occ, 1.0)
    try:
        best = astar(grid, start, goal).length
    except NoPathError:
        return
    path = astar(grid, start, goal, weight=weight)
    assert best - 1e-9 <= path.length <= weight * best + 1e-9
    check_path(occ, path.cells, False, True)


def test_heuristics_expand_fewer_nodes_than_dijkstra_in_open_space():
    grid = OccupancyGrid(np.zeros((60, 60), dtype=bool), 1.0)
    dij = astar(grid, (0, 0), (59, 59), heuristic="zero", engine="frontier")
    octile = astar(grid, (0, 0), (59, 59), heuristic="octile", engine="frontier")
    assert octile.length == pytest.approx(dij.length) == pytest.approx(59 * SQRT2)
    assert octile.expanded < dij.expanded / 5


@pytest.mark.parametrize(
    ("start", "goal", "match"),
    [
        ((5, 0), (0, 0), "start .* outside"),
        ((0, 0), (0, 9), "goal .* outside"),
        ((1, 1), (0, 0), "start .* blocked"),
        ((0, 0), (-1, 0), "goal .* outside"),
    ],
)
def test_bad_cells_raise_value_error(start, goal, match):
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True
    with pytest.raises(ValueError, match=match):
        astar(OccupancyGrid(occ, 1.0), start, goal)


def test_bad_arguments():
    grid = OccupancyGrid(np.zeros((3, 3), dtype=bool), 1.0)
    with pytest.raises(ValueError, match="heuristic"):
        astar(grid, (0, 0), (2, 2), heuristic="chebyshev")
    with pytest.raises(ValueError, match="weight"):
        astar(grid, (0, 0), (2, 2), weight=0.5)
    with pytest.raises(ValueError, match="weight"):
        astar(grid, (0, 0), (2, 2), weight=float("nan"))


def test_wall_without_gap_raises_no_path():
    occ = np.zeros((5, 5), dtype=bool)
    occ[:, 2] = True
    with pytest.raises(NoPathError):
        astar(OccupancyGrid(occ, 1.0), (0, 0), (4, 4))


def test_diagonal_gap_is_closed_without_corner_cutting():
    occ = np.array([[0, 1], [1, 0]], dtype=bool)
    grid = OccupancyGrid(occ, 1.0)
    with pytest.raises(NoPathError):
        astar(grid, (0, 0), (1, 1))
    assert astar(grid, (0, 0), (1, 1), corner_cutting=True).length == pytest.approx(SQRT2)


@settings(max_examples=60)
@given(grids(), st.floats(1.0, 9.0), st.sampled_from(ENGINES))
def test_cell_costs_match_weighted_dijkstra(case, top, engine):
    occ, start, goal = case
    seed = int(occ.sum() * 7919 + occ.shape[0])
    costs = 1.0 + (top - 1.0) * np.random.default_rng(seed).random(occ.shape)
    cols = occ.shape[1]
    expected = dijkstra(move_graph(occ, True, False, costs), indices=start[0] * cols + start[1])[
        goal[0] * cols + goal[1]
    ]
    grid = OccupancyGrid(occ, 1.0)
    if not np.isfinite(expected):
        with pytest.raises(NoPathError):
            astar(grid, start, goal, costs=costs, engine=engine)
        return
    path = astar(grid, start, goal, costs=costs, engine=engine)
    assert path.cost == pytest.approx(expected, abs=1e-9)
    check_path(occ, path.cells, False, True)
    # The path itself costs what the search says it does.
    steps = np.diff(path.cells, axis=0)
    lengths = np.where(np.abs(steps).sum(axis=1) == 2, SQRT2, 1.0)
    c = costs[path.cells[:, 0], path.cells[:, 1]]
    assert float(np.sum(lengths * 0.5 * (c[:-1] + c[1:]))) == pytest.approx(path.cost)


def test_bad_costs_are_refused():
    grid = OccupancyGrid(np.zeros((3, 3), dtype=bool), 1.0)
    with pytest.raises(ValueError, match="shape"):
        astar(grid, (0, 0), (2, 2), costs=np.ones((2, 3)))
    low = np.ones((3, 3))
    low[1, 1] = 0.5
    with pytest.raises(ValueError, match=r"cell \(1, 1\)"):
        astar(grid, (0, 0), (2, 2), costs=low)
    with pytest.raises(ValueError, match="engine"):
        astar(grid, (0, 0), (2, 2), engine="gpu")
    with pytest.raises(ValueError, match="weight"):
        astar(grid, (0, 0), (2, 2), engine="compiled", weight=2.0)


@pytest.fixture
def without_numba(monkeypatch):
    """The engines as they are without numba: no compiled heap search."""
    monkeypatch.setattr(importlib.import_module("planners.compiled"), "heap_search", lambda: None)


def test_auto_takes_the_compiled_heap_search_on_large_grids_where_numba_is(monkeypatch):
    compiled = importlib.import_module("planners.compiled")
    if compiled.heap_search() is None:
        pytest.skip("no numba, or LINMPC_JIT=0")
    calls = []
    search = compiled.search
    monkeypatch.setattr(compiled, "search", lambda *a: calls.append(a) or search(*a))
    grid = OccupancyGrid(np.zeros((30, 40), dtype=bool), 1.0)
    path = astar(grid, (0, 0), (29, 39))
    assert not calls  # a small grid: not worth loading numba for
    monkeypatch.setattr(importlib.import_module("planners.astar"), "HEAP_MIN_CELLS", 1000)
    path = astar(grid, (0, 0), (29, 39))
    assert calls and path.cost == pytest.approx(10 + 29 * np.sqrt(2))


@pytest.mark.parametrize("seed", range(3))
def test_auto_hands_over_in_a_maze_and_stays_optimal(seed, monkeypatch, without_numba):
    """A maze makes the frontier thin, so "auto" hands over to the compiled search mid-way."""
    module = importlib.import_module("planners.astar")  # the package re-exports astar()
    from planners.generate import connected_queries, maze

    handed_over = []
    compiled = module._compiled_search

    def spy(*args, **kwargs):
        handed_over.append(True)
        return compiled(*args, **kwargs)

    monkeypatch.setattr(module, "_compiled_search", spy)

    rng = np.random.default_rng(seed)
    occ = maze((121, 121), 2, rng)
    grid = OccupancyGrid(occ, 1.0)
    graph = move_graph(occ, True, False)
    cols = occ.shape[1]
    for start, goal in connected_queries(occ, 4, rng, min_separation=60):
        expected = dijkstra(graph, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]]
        for engine in ENGINES:
            path = astar(grid, start, goal, engine=engine)
            assert path.length == pytest.approx(expected, abs=1e-9), engine
            check_path(occ, path.cells, False, True)
    # Once per query for "compiled", and at least once more from "auto".
    assert len(handed_over) > 4


@pytest.mark.parametrize("kind", ["random", "maze", "discs"])
@pytest.mark.parametrize("crlf", [False, True])
def test_movingai_benchmark_files_against_dijkstra(tmp_path, kind, crlf):
    """Maps and .scen files written by the generator, read back, every query checked."""
    from planners import read_scen, write_movingai, write_scen
    from planners.generate import connected_queries, disc_arena, maze, random_cells

    rng = np.random.default_rng(7)
    occ = {
        "random": lambda: random_cells((48, 64), 0.3, rng),
        "maze": lambda: maze((49, 65), 3, rng),
        "discs": lambda: disc_arena((48, 64), 12, (2.0, 6.0), rng),
    }[kind]()
    write_movingai(tmp_path / "g.map", occ, crlf=crlf)
    write_scen(tmp_path / "g.scen", "g.map", occ, connected_queries(occ, 12, rng))
    grid = OccupancyGrid.from_movingai(tmp_path / "g.map")
    np.testing.assert_array_equal(grid.occupied, occ)
    graph = move_graph(occ, True, False)
    cols = occ.shape[1]
    entries = read_scen(tmp_path / "g.scen")
    assert len(entries) == 12
    for entry in entries:
        (sr, sc), (gr, gc) = entry.start_cell, entry.goal_cell
        expected = dijkstra(graph, indices=sr * cols + sc)[gr * cols + gc]
        path = astar(grid, entry.start_cell, entry.goal_cell)
        assert path.length == pytest.approx(expected, abs=1e-9)
        assert entry.optimal_length == pytest.approx(expected, abs=1e-6)
        check_path(occ, path.cells, False, True)


def test_auto_stays_on_the_frontier_search_above_the_graph_size_cap(monkeypatch, without_numba):
    module = importlib.import_module("planners.astar")
    from planners.generate import maze

    occ = maze((121, 121), 2, np.random.default_rng(0))
    grid = OccupancyGrid(occ, 1.0)
    monkeypatch.setattr(module, "COMPILED_MAX_CELLS", occ.size - 1)

    def refuse(*args, **kwargs):
        raise AssertionError("the compiled search ran above the cap")

    monkeypatch.setattr(module, "_compiled_search", refuse)
    free = np.argwhere(~occ)
    path = astar(grid, tuple(free[0]), tuple(free[-1]))
    cols = occ.shape[1]
    expected = dijkstra(move_graph(occ, True, False), indices=free[0][0] * cols + free[0][1])
    assert path.length == pytest.approx(expected[free[-1][0] * cols + free[-1][1]])
