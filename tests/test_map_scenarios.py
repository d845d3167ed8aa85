"""Scenarios on ROS maps: the map sets the arena, and its cells are obstacles to planner and MPC."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc.errors import PlanningError, ScenarioError, ScenarioWarning
from linmpc.obstacles import ObstacleSet
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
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
    from linmpc.scenarios.factory import make_tracker
    from linmpc.sim.run import simulate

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
        (
            ROBOT + ENDS.replace("x = 2.3", "x = 0.0"),
            'map = "maps/room.yaml"',
            r"goal \(0, 1.6\) is on an occupied cell; the nearest point where the robot's 0.2 m "
            r"disc fits is 0.45 m away, at \(0.45, 1.65\)",
        ),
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


def _grey_map(tmp_path, pixels, name="grey"):
    """A map_saver-style trinary map from 0 / 205 / 254 greys (top image row first), 0.1 m."""
    from PIL import Image

    maps = tmp_path / "maps"
    maps.mkdir(exist_ok=True)
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(maps / f"{name}.pgm")
    (maps / f"{name}.yaml").write_text(
        f"image: {name}.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return f'map = "maps/{name}.yaml"'


def test_a_start_on_an_unknown_cell_says_so_and_where_the_robot_fits(tmp_path):
    pixels = np.full((40, 60), 254)
    pixels[:, :20] = 205  # the left third unmapped
    text = _grey_map(tmp_path, pixels)
    body = ROBOT + "[start]\nx = 1.0\ny = 2.0\n[goal]\nx = 5.0\ny = 2.0\n"
    with pytest.raises(ScenarioError) as err:
        load_scenario(write_scenario(tmp_path, body, text))
    msg = str(err.value)
    assert "start (1, 2) is on an unknown cell of arena.map" in msg
    # The disc fits where a cell centre is more than 0.2 m plus half a cell diagonal from the
    # last unknown cell's centre (1.95): the first is 2.25.
    assert "fits is 1.25 m away, at (2.25, " in msg
    # Read as free, the same cell is fine.
    assert load_scenario(write_scenario(tmp_path, body, text + '\nunknown = "free"')).map_grid


def test_unreachable_names_the_gap_the_robot_is_too_wide_for(tmp_path):
    pixels = np.full((60, 60), 254)
    pixels[:, 28:32] = 0
    pixels[20:26, 28:32] = 254  # a 0.6 m door in a wall across the room
    text = _grey_map(tmp_path, pixels)
    ends = "[start]\nx = 1.5\ny = 3.0\n[goal]\nx = 4.5\ny = 3.0\n"
    body = "[robot]\nradius = 0.35\n" + ends
    with pytest.raises(PlanningError) as err:
        plan(load_scenario(write_scenario(tmp_path, body, text)))
    msg = str(err.value)
    assert "passes a gap about 0.60 m wide at (" in msg  # the door's 6 free cells
    x, y = (float(v) for v in msg.split("wide at (")[1].split(")")[0].split(", "))
    assert 2.8 <= x <= 3.2 and 3.4 <= y <= 4.0  # in the door (image rows 20-25)
    assert "narrower than the 0.74 m the robot needs" in msg  # 2 x 0.35 + 0.04 (0.1 m cells)
    assert plan(load_scenario(write_scenario(tmp_path, "[robot]\nradius = 0.2\n" + ends, text)))


def test_unreachable_says_when_the_goal_is_enclosed_and_when_unknown_cells_enclose_it(tmp_path):
    pixels = np.full((60, 60), 254)
    pixels[:, 28:32] = 0
    ends = "[start]\nx = 1.5\ny = 3.0\n[goal]\nx = 4.5\ny = 3.0\n"
    body = "[robot]\nradius = 0.2\n" + ends
    with pytest.raises(PlanningError, match="the goal is enclosed: no free cells join it"):
        plan(load_scenario(write_scenario(tmp_path, body, _grey_map(tmp_path, pixels))))
    pixels[20:30, 28:32] = 205  # an unmapped stretch of the wall
    text = _grey_map(tmp_path, pixels, "patchy")
    with pytest.raises(PlanningError, match=r'arena\.unknown = "free" would open it'):
        plan(load_scenario(write_scenario(tmp_path, body, text)))


def test_a_map_without_a_robot_warns_with_the_radius_it_assumes(tmp_path):
    with pytest.warns(ScenarioWarning, match=r"without \[robot\] radius: the paper's 0.5 m robot"):
        load_scenario(write_scenario(tmp_path, ENDS.replace("y = 1.6", "y = 2.6")))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scenario(write_scenario(tmp_path, ROBOT + ENDS))


def test_the_cli_prints_the_warning_on_one_line(tmp_path, capsys):
    from linmpc.cli import main

    # The paper's 0.5 m robot is too wide for the room's 1 m gap: warned, then told why.
    path = write_scenario(tmp_path, ENDS.replace("y = 1.6", "y = 2.6"))
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("linmpc: warning: ")
    assert "0.5 m robot is assumed" in err[0]
    assert "passes a gap about 1.00 m wide" in err[1]  # 10 free cells: 1 m
    assert "narrower than the 1.04 m the robot needs" in err[1]
