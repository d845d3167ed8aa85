"""Maps in the style of map_saver's output (speckle, unknown grey, 16-bit, a small building on a
large canvas, negative origins): read back exactly, planned and tracked; and a long stuck run
on a many-box map inside an address-space limit."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate
from planners import OccupancyGrid, write_ros_map
from planners.generate import connected_queries, slam_map

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

pytest.importorskip("yaml")
pytest.importorskip("PIL")


@pytest.mark.parametrize("bits", [8, 16])
def test_a_map_saver_style_map_reads_back_exactly(tmp_path, bits):
    occ, unknown = slam_map((300, 400), np.random.default_rng(bits), mapped=0.3, room=60, door=16)
    assert unknown.mean() > 0.6 and occ.any()  # a small building on a canvas of unknown
    yaml_path = write_ros_map(
        tmp_path / "m.yaml", occ, 0.05, (-31.5, -7.25), unknown=unknown, bits=bits
    )
    grid = OccupancyGrid.from_ros_yaml(yaml_path)
    assert grid.origin == (-31.5, -7.25) and grid.shape == (300, 400)
    # map_saver's grey 205 sits between ROS 1's thresholds: blocked under "threshold".
    np.testing.assert_array_equal(grid.occupied, occ | unknown)
    np.testing.assert_array_equal(grid.unknown, unknown & ~occ)
    np.testing.assert_array_equal(
        OccupancyGrid.from_ros_yaml(yaml_path, unknown="free").occupied, occ
    )


def _scenario(tmp_path, size, res, max_time, extra=""):
    occ, unknown = slam_map((size, size), np.random.default_rng(5))
    write_ros_map(tmp_path / "m.yaml", occ, res, (-20.0, -35.0), unknown=unknown)
    grid = OccupancyGrid.from_ros_yaml(tmp_path / "m.yaml")
    span = np.sqrt(np.count_nonzero(~grid.inflate(0.3, border=True).occupied))
    ((s, g),) = connected_queries(
        grid.inflate(0.3, border=True).occupied, 1, np.random.default_rng(0), 0.4 * span
    )
    (sx, sy), (gx, gy) = grid.centers([s, g])
    path = tmp_path / "m.toml"
    path.write_text(
        f'name = "m"\n[arena]\nmap = "m.yaml"\n[robot]\nradius = 0.2\nv_max = 1.0\n'
        f"[start]\nx = {sx}\ny = {sy}\n[goal]\nx = {gx}\ny = {gy}\n"
        f"[sim]\nmax_time = {max_time}\n{extra}"
    )
    return path


def test_a_generated_building_is_planned_and_tracked_without_collision(tmp_path):
    planned = plan(load_scenario(_scenario(tmp_path, 500, 0.05, 120.0)))
    assert len(planned.scenario.map_boxes) > 200
    sim = simulate(planned, make_tracker(planned, horizon=15))
    assert sim.reached_goal
    assert sim.collisions == 0 and sim.min_clearance_m >= 0


STUCK = textwrap.dedent(
    """
    import resource, sys
    from linmpc.scenarios.planning import plan
    from linmpc.scenarios.factory import make_tracker
    from linmpc.scenarios.files import load_scenario
    from linmpc.sim.run import simulate

    planned = plan(load_scenario(sys.argv[1]))
    limit = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    sim = simulate(planned, make_tracker(planned))
    print(sim.termination, len(sim.records), len(planned.scenario.map_boxes), sim.collisions)
    """
)


def test_a_long_stuck_run_on_a_many_box_map_fits_an_address_space_limit(tmp_path):
    resource = pytest.importorskip("resource")
    assert resource  # the limit is set in the child
    # A disc over the goal and no replanning: the robot waits until max_time, 3000 steps of
    # 10 collision sub-samples each against every box of the map.
    extra = '[[surprises]]\non_path = 1.0\nradius = 1.0\n[navigation]\nreplan = "off"\n'
    path = _scenario(tmp_path, 1000, 0.1, 300.0, extra)
    out = subprocess.run(
        [sys.executable, "-c", STUCK, str(path), str(2 * 1024**3)],
        capture_output=True,
        text=True,
        timeout=600,
        env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PATH": ""},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    termination, steps, boxes, collisions = out.stdout.split()
    assert termination == "timeout" and int(steps) == 3000
    # All the sub-sample x box pairs at once would need several GB: over the limit.
    assert int(boxes) * int(steps) * 10 * 8 * 6 > 2 * 1024**3
    assert int(collisions) == 0
