"""The inflation costmap, cell costs in A*, and the scenario's [planner] table."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import ndimage

from linmpc.errors import ScenarioError
from linmpc.scenarios.files import parse_scenario
from linmpc.scenarios.planning import plan
from planners import OccupancyGrid, astar, inflation_costs, shortcut


def test_inflation_costs_closed_form_around_one_cell():
    occ = np.zeros((21, 21), dtype=bool)
    occ[10, 10] = True
    grid = OccupancyGrid(occ, 0.2)
    costs = inflation_costs(grid, weight=5.0, decay=3.0, inscribed=0.3, cutoff=1.5)
    for (r, c), value in np.ndenumerate(costs):
        if (r, c) == (10, 10):
            continue
        d = 0.2 * math.hypot(r - 10, c - 10)
        expected = 1.0 + 5.0 * math.exp(-3.0 * max(d - 0.3, 0.0)) if d < 1.5 else 1.0
        assert value == pytest.approx(expected)
    assert inflation_costs(grid, weight=0.0).min() == inflation_costs(grid, weight=0.0).max() == 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"weight": -1.0}, "weight"), ({"decay": 0.0}, "decay"), ({"inscribed": -1.0}, "inscribed")],
)
def test_inflation_costs_refuses_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        inflation_costs(OccupancyGrid(np.eye(3, dtype=bool), 1.0), **kwargs)


def test_costs_keep_the_path_off_the_walls():
    # A wide hall with a wall segment to pass: the shortest path hugs its end.
    occ = np.zeros((40, 60), dtype=bool)
    occ[:25, 30] = True
    grid = OccupancyGrid(occ, 0.1)
    plain = astar(grid, (2, 5), (2, 55))
    costs = inflation_costs(grid, weight=8.0, decay=4.0)
    kept = astar(grid, (2, 5), (2, 55), costs=costs)
    dist = ndimage.distance_transform_edt(~occ) * 0.1

    def clearance(path):
        r, c = path.cells[:, 0], path.cells[:, 1]
        near_wall = c > 20
        return dist[r[near_wall], c[near_wall]].min()

    assert clearance(kept) > clearance(plain) + 0.1
    assert plain.length < kept.length < 1.3 * plain.length


SCENARIO = {
    "arena": {"width": 12.0, "height": 8.0, "resolution": 0.1},
    "robot": {"radius": 0.3},
    "start": {"x": 1.0, "y": 1.0},
    "goal": {"x": 11.0, "y": 1.0},
    "rectangles": [{"x0": 5.8, "y0": 0.0, "x1": 6.2, "y1": 5.0}],
}


def clearance_of(p) -> float:
    from linmpc.obstacles import ObstacleSet

    return float(ObstacleSet(p.known).clearance(p.path, np.zeros(len(p.path))).min())


def test_planner_table_changes_the_path():
    base = plan(parse_scenario(SCENARIO))
    theta = plan(parse_scenario({**SCENARIO, "planner": {"path": "theta"}}))
    grid = plan(parse_scenario({**SCENARIO, "planner": {"path": "grid"}}))
    costly = plan(parse_scenario({**SCENARIO, "planner": {"costmap_weight": 6.0}}))
    assert theta.path_length <= grid.path_length + 1e-9
    assert base.path_length <= grid.path_length + 1e-9
    assert len(grid.path) > len(base.path)
    assert clearance_of(costly) > clearance_of(base)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"path": "rrt"}, "planner.path must be one of"),
        ({"costmap_weight": -1.0}, "planner.costmap_weight"),
        ({"costmap_decay": 0.0}, "planner.costmap_decay"),
        ({"smooth": True}, "unknown key planner.smooth"),
    ],
)
def test_bad_planner_table(table, match):
    with pytest.raises(ScenarioError, match=match):
        parse_scenario({**SCENARIO, "planner": table})


def test_shortcut_with_costs_never_costs_more_than_the_path():
    occ = np.zeros((40, 60), dtype=bool)
    occ[:25, 30] = True
    occ[30:, 15] = True
    grid = OccupancyGrid(occ, 0.1)
    costs = inflation_costs(grid, weight=8.0, decay=4.0)
    path = astar(grid, (2, 5), (38, 55), costs=costs)

    def polyline_cost(cells):
        total = 0.0
        for a, b in itertools.pairwise(cells):
            t = np.linspace(0.0, 1.0, 200)
            rc = np.rint(a + t[:, None] * (b - a)).astype(int)
            total += np.hypot(*(b - a)) * costs[rc[:, 0], rc[:, 1]].mean()
        return total

    plain = shortcut(grid, path.cells)
    costed = shortcut(grid, path.cells, costs)
    assert len(costed) < len(path.cells)
    assert polyline_cost(costed) <= path.cost * 1.02
    assert polyline_cost(costed) < polyline_cost(plain)
