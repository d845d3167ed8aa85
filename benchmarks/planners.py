"""Grid planners side by side: our A* (compiled with numba, and without) against pyastar2d,
networkx, pathfinding and scikit-image's MCP.

The same queries on three maps (a 512 x 512 map of random blocked cells, a 512 x 512 maze and a
1000 x 1000 arena of discs) go through every planner. Every returned path is re-scored under our
rule (8-connected, sqrt(2) diagonals, no corner cutting) and compared with the length from
scipy.sparse.csgraph's Dijkstra. Then the any-angle planners are compared with 8-connected paths.
Writes ``docs/benchmarks/planners.md``.

    python benchmarks/planners.py [--queries 5] [--seed 0]

Needs the ``bench`` extras plus pyastar2d, networkx, pathfinding and scikit-image.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common
from numpy.typing import NDArray
from scipy.sparse import csgraph, csr_matrix

from planners import OccupancyGrid, astar, compiled, path_length, shortcut, theta_star
from planners.astar import Rule, move_graph
from planners.generate import connected_queries, disc_arena, maze, random_cells

Cell = tuple[int, int]
Cells = NDArray[np.int64]
SQRT2 = math.sqrt(2.0)


def move_edges(
    occ: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Every allowed move of the grid as (from, to, length) over flat cell indices.

    Written here from the rule, not taken from ``planners.astar``, so that the optimality check
    does not grade our planner with its own move graph.
    """
    rows, cols = occ.shape
    free = ~occ
    idx = np.arange(occ.size).reshape(occ.shape)
    src, dst, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if dr and dc:  # both cells the diagonal passes beside must be free
            a &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        src.append(idx[r0:r1, c0:c1][a])
        dst.append(idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][a])
        wts.append(np.full(int(a.sum()), SQRT2 if dr and dc else 1.0))
    return np.concatenate(src), np.concatenate(dst), np.concatenate(wts)


def valid_path(occ: NDArray[np.bool_], cells: Cells) -> bool:
    """Whether consecutive cells are allowed moves under our rule."""
    if len(cells) == 0 or occ[cells[:, 0], cells[:, 1]].any():
        return False
    d = np.diff(cells, axis=0)
    if (np.abs(d) > 1).any() or (np.abs(d).sum(axis=1) == 0).any():
        return False
    diag = (d[:, 0] != 0) & (d[:, 1] != 0)
    a = cells[:-1][diag]
    dd = d[diag]
    return not (occ[a[:, 0] + dd[:, 0], a[:, 1]].any() or occ[a[:, 0], a[:, 1] + dd[:, 1]].any())


def octile(a: Cell, b: Cell) -> float:
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return dr + dc + (SQRT2 - 2.0) * min(dr, dc)


class Planner:
    """A planner under test: ``prepare(occ)`` once per map, then ``query(start, goal)``."""

    name = ""

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        self.occ = occ

    def query(self, start: Cell, goal: Cell) -> Cells:
        raise NotImplementedError


class Ours(Planner):
    name = "linmpc planners.astar"

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        # The move graph of engine="compiled" is built on first use and cached with the grid;
        # build it here, as the peers build theirs, so that no query pays for it.
        self.grid = OccupancyGrid(occ, 1.0)
        move_graph(self.grid, Rule(diagonal=True, corner_cutting=False))

    def query(self, start: Cell, goal: Cell) -> Cells:
        return astar(self.grid, start, goal, engine="heap").cells


class OursNumpy(Ours):
    name = "linmpc planners.astar, no numba"

    def query(self, start: Cell, goal: Cell) -> Cells:
        with compiled.disabled():  # the frontier search, handing over to csgraph's Dijkstra
            return astar(self.grid, start, goal).cells


class PyAStar2D(Planner):
    name = "pyastar2d (C++)"

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        import pyastar2d

        self.astar = pyastar2d.astar_path
        self.weights = np.where(occ, np.inf, 1.0).astype(np.float32)

    def query(self, start: Cell, goal: Cell) -> Cells:
        path = self.astar(self.weights, start, goal, allow_diagonal=True)
        return np.zeros((0, 2), dtype=np.int64) if path is None else path.astype(np.int64)


class NetworkX(Planner):
    name = "networkx.astar_path"

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        import networkx as nx

        self.nx = nx
        src, dst, wts = move_edges(occ)
        cols = occ.shape[1]
        self.cols = cols
        self.graph = nx.Graph()
        self.graph.add_weighted_edges_from(
            zip(src.tolist(), dst.tolist(), wts.tolist(), strict=True)
        )

    def query(self, start: Cell, goal: Cell) -> Cells:
        cols = self.cols

        def h(u: int, v: int) -> float:
            return octile(divmod(u, cols), divmod(v, cols))

        nodes = self.nx.astar_path(
            self.graph, start[0] * cols + start[1], goal[0] * cols + goal[1], heuristic=h
        )
        return np.array([divmod(n, cols) for n in nodes], dtype=np.int64)


class PathFinding(Planner):
    name = "pathfinding AStarFinder"

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        from pathfinding.core.diagonal_movement import DiagonalMovement
        from pathfinding.core.grid import Grid
        from pathfinding.finder.a_star import AStarFinder

        self.grid = Grid(matrix=(~occ).astype(int).tolist())
        self.finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)

    def query(self, start: Cell, goal: Cell) -> Cells:
        self.grid.cleanup()
        path, _ = self.finder.find_path(
            self.grid.node(start[1], start[0]), self.grid.node(goal[1], goal[0]), self.grid
        )
        return np.array([(n.y, n.x) for n in path], dtype=np.int64).reshape(-1, 2)


class MCP(Planner):
    name = "skimage MCP_Geometric"

    def prepare(self, occ: NDArray[np.bool_]) -> None:
        from skimage.graph import MCP_Geometric

        self.mcp = MCP_Geometric(np.where(occ, np.inf, 1.0))

    def query(self, start: Cell, goal: Cell) -> Cells:
        self.mcp.find_costs([start], [goal])
        return np.array(self.mcp.traceback(goal), dtype=np.int64)


PLANNERS: list[Callable[[], Planner]] = [Ours, OursNumpy, PyAStar2D, NetworkX, PathFinding, MCP]


def maps(seed: int) -> dict[str, NDArray[np.bool_]]:
    rng = np.random.default_rng(seed)
    return {
        "random 512x512 (25% blocked)": random_cells((512, 512), 0.25, rng),
        "maze 512x512 (corridors 4 wide)": maze((512, 512), 4, rng),
        "discs 1000x1000 (300 discs)": disc_arena((1000, 1000), 300, (5.0, 30.0), rng),
    }


def reference_lengths(occ: NDArray[np.bool_], queries: list[tuple[Cell, Cell]]) -> list[float]:
    src, dst, wts = move_edges(occ)
    graph = csr_matrix((wts, (src, dst)), shape=(occ.size, occ.size))
    cols = occ.shape[1]
    out = []
    for start, goal in queries:
        dist = csgraph.dijkstra(graph, directed=False, indices=start[0] * cols + start[1])
        out.append(float(dist[goal[0] * cols + goal[1]]))
    return out


def speed_table(queries_per_map: int, seed: int) -> str:
    rows: list[list[Any]] = []
    rng = np.random.default_rng(seed + 1)
    for map_name, occ in maps(seed).items():
        queries = connected_queries(occ, queries_per_map, rng, min_separation=occ.shape[0] / 3)
        best = reference_lengths(occ, queries)
        times: dict[str, list[float]] = {}
        scores: dict[str, list[tuple[bool, float]]] = {}
        prepared = []
        for make in PLANNERS:
            planner = make()
            t0 = time.perf_counter()
            planner.prepare(occ)
            print(f"{map_name}: {planner.name} set-up {time.perf_counter() - t0:.2f} s")
            prepared.append(planner)
            times[planner.name], scores[planner.name] = [], []
        # Round robin: every planner answers a query before the next query, so that the load
        # on this shared machine drifts alike for all of them.
        for (start, goal), ref in zip(queries, best, strict=True):
            for planner in prepared:
                t0 = time.perf_counter()
                cells = planner.query(start, goal)
                times[planner.name].append(time.perf_counter() - t0)
                ok = valid_path(occ, cells)
                length = path_length(cells, 1.0)
                scores[planner.name].append((ok and abs(length - ref) < 1e-6, length / ref - 1.0))
        ours = statistics.median(times[Ours.name])
        for name, ts in times.items():
            med = statistics.median(ts)
            optimal = sum(o for o, _ in scores[name])
            rows.append(
                [
                    map_name,
                    name,
                    med * 1e3,
                    med / ours,
                    f"{optimal}/{len(ts)}",
                    100.0 * statistics.mean(e for _, e in scores[name]),
                ]
            )
    return markdown_table(
        [
            "map",
            "planner",
            "median ms / query",
            "time / ours",
            "optimal",
            "mean length vs optimum (%)",
        ],
        rows,
    )


def anyangle_table(queries_per_map: int, seed: int) -> str:
    rows: list[list[Any]] = []
    rng = np.random.default_rng(seed + 2)
    for map_name, occ in maps(seed).items():
        grid = OccupancyGrid(occ, 1.0)
        queries = connected_queries(occ, queries_per_map, rng, min_separation=occ.shape[0] / 3)
        gains: dict[str, list[float]] = {"shortcut(A*)": [], "Theta*": []}
        times: dict[str, list[float]] = {"A*": [], "shortcut(A*)": [], "Theta*": []}
        for start, goal in queries:
            t0 = time.perf_counter()
            path = astar(grid, start, goal, engine="heap")  # compiled, as Theta* is
            t1 = time.perf_counter()
            short = shortcut(grid, path.cells)
            t2 = time.perf_counter()
            theta = theta_star(grid, start, goal)
            t3 = time.perf_counter()
            times["A*"].append(t1 - t0)
            times["shortcut(A*)"].append(t2 - t0)
            times["Theta*"].append(t3 - t2)
            gains["shortcut(A*)"].append(1.0 - polyline_length(short) / path.length)
            gains["Theta*"].append(1.0 - theta.length / path.length)
        for name in ("shortcut(A*)", "Theta*"):
            rows.append(
                [
                    map_name,
                    name,
                    100.0 * statistics.median(gains[name]),
                    statistics.median(times[name]) * 1e3,
                    statistics.median(times[name]) / statistics.median(times["A*"]),
                ]
            )
    return markdown_table(
        ["map", "planner", "median length saved vs 8-connected A* (%)", "median ms", "time / A*"],
        rows,
    )


def polyline_length(cells: Cells) -> float:
    return float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="docs/benchmarks/planners.md")
    args = parser.parse_args()
    speed = speed_table(args.queries, args.seed)
    print(speed)
    angles = anyangle_table(args.queries, args.seed)
    print(angles)
    text = f"""# Grid planners

Written by `python benchmarks/planners.py --queries {args.queries} --seed {args.seed}`.
{machine_note(("numpy", "scipy", "numba", "pyastar2d", "networkx", "pathfinding", "scikit-image"))}

## Speed and optimality

The same {args.queries} queries per map (start and goal drawn in the largest free region, at least a
third of the map apart) go through every planner. The time is per query; each peer's once-per-map
set-up is not counted: building the networkx graph, the pathfinding grid, scikit-image's MCP object,
pyastar2d's weight array, and our cached move graph (used, without numba, when `astar` hands a thin-
frontier search, such as a maze, over to scipy's compiled Dijkstra). "linmpc planners.astar" is the
compiled engine of the `fast` extra (`engine="heap"`, which "auto" takes from a million cells on):
A* with a binary heap compiled with numba (`planners.compiled`); "no numba" is the default engine
without it (the numpy frontier search and scipy's Dijkstra). "optimal" counts paths that are valid
under our rule (8-connected, sqrt(2) diagonals, no corner cutting) and exactly as long as
scipy.sparse.csgraph's Dijkstra on the same move graph. MCP cuts corners, so its paths are shorter
than the optimum and invalid under the rule.

{speed}

pyastar2d (a C++ A* on a weight array) is the speed anchor, not an exact one: its paths cut
corners (a diagonal step past a blocked cell, which our rule forbids) and are longer than the
optimum (a few per cent here), so it closes the goal after far fewer expansions than an exact
A* may. Our compiled heap search is exact and expands every
node an exact A* must; its time per expansion is what is left to win.

## Any-angle paths

Length saved against the 8-connected A* path, on the same kind of queries. `shortcut(A*)` string
pulls the A* path with exact line of sight; Theta* searches any-angle directly. Times include the
A* search for `shortcut(A*)`.

{angles}
"""
    write_page(args.out, text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
