"""Scenarios on ROS maps: the map sets the arena, and its cells are obstacles to planner and MPC."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc.errors import ScenarioError
from linmpc.obstacles import ObstacleSet
from linmpc.pipeline import plan
from linmpc.scenario import load_scenario
from planners import OccupancyGrid, write_ros_map

pytest.importorskip("yaml")
pytest.importorskip("PIL")


@settings(max_examples=80, deadline=None)
@given(
    st.integers(1, 12),
    st.integers(1, 12),
    st.floats(0.0, 0.7),
    st.integers(0, 2**31 - 1),
    st.floats(-5, 5),
    st.floats(-5, 5),
)
def test_boxes_cover_exactly_the_blocked_cells(rows, cols, density, seed, ox, oy):
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    grid = OccupancyGrid(occ, 0.5, (ox, oy))
    boxes = grid.boxes()
    centres = grid.centers(np.argwhere(np.ones_like(occ)))
    inside = np.zeros(len(centres), dtype=bool)
    count = np.zeros(len(centres), dtype=int)
    for x0, y0, x1, y1 in boxes:
        x, y = centres[:, 0], centres[:, 1]
        hit = (x > x0) & (x < x1) & (y > y0) & (y < y1)
        inside |= hit
        count += hit
    np.testing.assert_array_equal(inside.reshape(occ.shape), occ)
    assert count.max(initial=0) <= 1, "boxes overlap"
    # Merging: never more boxes than horizontal runs of blocked cells.
    runs = int(np.sum(np.diff(np.pad(occ, ((0, 0), (1, 0))).astype(int), axis=1) == 1))
    assert len(boxes) <= runs


def write_scenario(tmp_path, body: str, map_text: str = 'map = "maps/room.yaml"'):
    maps = tmp_path / "maps"
    maps.mkdir(exist_ok=True)
    occ = np.zeros((40, 60), dtype=bool)  # 6 x 4 m at 0.1 m
    occ[:, :2] = occ[:, -2:] = occ[:2, :] = occ[-2:, :] = True
    occ[:28, 28:32] = True  # a wall from the bottom with a gap at the top
    write_ros_map(maps / "room.yaml", occ, 0.1, (-3.0, 1.0))
    path = tmp_path / "room.toml"
    path.write_text(f'name = "room"\n[arena]\n{map_text}\n{body}')
    return path


ENDS = "[start]\nx = -2.3\ny = 1.6\n[goal]\nx = 2.3\ny = 1.6\ntolerance = 0.2\n"
ROBOT = "[robot]\nradius = 0.2\nv_max = 1.0\nw_max = 1.5\n"


def test_map_sets_the_arena_and_its_cells_are_known_obstacles(tmp_path):
    sc = load_scenario(write_scenario(tmp_path, ROBOT + ENDS))
    assert sc.bounds == pytest.approx((-3.0, 1.0, 3.0, 5.0))
    assert sc.resolution == pytest.approx(0.1)
    p = plan(sc)
    # The path goes over the wall's top end (it cannot cross the wall).
    assert p.path[:, 1].max() > 1.0 + 2.8
    known = ObstacleSet(p.known)
    assert (known.clearance(p.path, np.zeros(len(p.path))).min(axis=1) > 0).all()


def test_map_scenario_runs_without_collision(tmp_path):
    from linmpc.pipeline import make_tracker
    from linmpc.sim import simulate

    sc = load_scenario(write_scenario(tmp_path, ROBOT + ENDS + "[sim]\nmax_time = 40.0\n"))
    p = plan(sc)
    res = simulate(p, make_tracker(p, horizon=12))
    assert res.reached_goal
    assert res.collisions == 0


@pytest.mark.parametrize(
    ("body", "map_text", "match"),
    [
        (ROBOT + ENDS, 'map = "maps/room.yaml"\nwidth = 5.0', "arena.width cannot be given"),
        (ROBOT + ENDS, 'map = "maps/none.yaml"', "arena.map 'maps/none.yaml'"),
        (ROBOT + ENDS.replace("x = 2.3", "x = 0.0"), 'map = "maps/room.yaml"', "blocked cell"),
        (ROBOT + ENDS.replace("x = -2.3", "x = -4.0"), 'map = "maps/room.yaml"', "outside"),
        (ROBOT + ENDS, "map = 3", "arena.map"),
    ],
)
def test_bad_map_scenarios_name_the_field(tmp_path, body, map_text, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(write_scenario(tmp_path, body, map_text))


def test_arena_unknown_is_read_and_checked(tmp_path):
    sc = load_scenario(
        write_scenario(tmp_path, ROBOT + ENDS, 'map = "maps/room.yaml"\nunknown = "blocked"')
    )
    assert sc.map_grid is not None
    with pytest.raises(
        ScenarioError, match=r"arena\.unknown must be one of threshold, blocked, free"
    ):
        load_scenario(
            write_scenario(tmp_path, ROBOT + ENDS, 'map = "maps/room.yaml"\nunknown = "no"')
        )
    with pytest.raises(ScenarioError, match=r"arena\.unknown applies to a map"):
        load_scenario(write_scenario(tmp_path, ROBOT + ENDS, 'width = 6.0\nunknown = "free"'))
