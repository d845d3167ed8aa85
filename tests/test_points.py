"""Obstacle points as a sensor gives them: :class:`linmpc.Points`, :class:`linmpc.LaserScan` and a
live grid, in a tracker's step, the planner and the scenario file.

The lines among points (:func:`~linmpc.obstacles.points.spread`) are checked by their geometry
(hypothesis): every point a line covers lies beyond it, grown; a clear point is inside every
line; with lines enough, the region holds no grown point. Clearances are checked against scipy's
``cdist``, a scan's hits against ray casting in closed form, and the tracker driving on scans
against the true shapes the scan was cast on.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

import linmpc
from linmpc import LaserScan, Points
from linmpc.errors import ConfigError, ScenarioError
from linmpc.obstacles import ObstacleSet
from linmpc.obstacles.points import FLAT, spread
from planners import OccupancyGrid

coords = st.floats(-5.0, 5.0, allow_nan=False)


@st.composite
def clouds(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    k = draw(st.integers(1, 40))
    xy = np.array(draw(st.lists(st.tuples(coords, coords), min_size=k, max_size=k)))
    r = np.array(draw(st.lists(st.floats(0.0, 0.4), min_size=k, max_size=k)))
    return xy, r


@settings(max_examples=150, deadline=None)
@given(clouds(), st.tuples(coords, coords), st.floats(0.0, 0.6), st.integers(1, 6))
def test_every_line_holds_the_points_it_covers_and_a_clear_point_keeps_them_all(
    cloud: tuple[np.ndarray, np.ndarray], at: tuple[float, float], inflation: float, count: int
):
    xy, r = cloud
    p = np.array([at])
    picks, n, b = spread(xy, r, p, inflation, count)
    lines = picks[0] >= 0
    assert lines[0] and (np.diff(lines.astype(int)) <= 0).all()  # lines first, then none
    clear = np.hypot(*(p[0] - xy).T) - r - inflation
    for j in np.flatnonzero(lines):
        q = xy[picks[0, j]]
        # the line's own point is held, grown (its disc's far side cannot cross the line)
        assert n[0, j] @ q + r[picks[0, j]] + inflation <= b[0, j] + 1e-9
        assert abs(np.hypot(*n[0, j]) - 1.0) < 1e-12
        if clear.min() > FLAT:
            assert n[0, j] @ p[0] >= b[0, j] - 1e-9


@settings(max_examples=100, deadline=None)
@given(clouds(), st.tuples(coords, coords), st.floats(0.0, 0.6))
def test_with_lines_enough_the_region_holds_no_grown_point(
    cloud: tuple[np.ndarray, np.ndarray], at: tuple[float, float], inflation: float
):
    xy, r = cloud
    p = np.array([at])
    picks, n, b = spread(xy, r, p, inflation, len(xy))
    lines = picks[0] >= 0
    samples = np.random.default_rng(0).uniform(-7.0, 7.0, (4000, 2))
    inside = (samples @ n[0, lines].T >= b[0, lines] - 1e-12).all(axis=1)
    grown = cdist(samples[inside], xy) - r[None] - inflation
    assert (grown >= -1e-9).all()


@pytest.mark.parametrize("seed", range(5))
def test_a_wall_of_a_thousand_noisy_hits_is_one_line(seed: int):
    """5 m of wall (what a stage's window holds), 3 mm of noise, the robot anywhere before it:
    one line. (Without the chord's turn: 2 to 4 lines.)"""
    rng = np.random.default_rng(seed)
    wall = np.column_stack([np.linspace(-2.5, 2.5, 1000), 1.0 + rng.normal(0, 0.003, 1000)])
    at = np.array([[rng.uniform(-1, 1), rng.uniform(-0.5, 0.5)]])
    picks, n, b = spread(wall, np.zeros(1000), at, 0.3, 4)
    assert (picks[0] >= 0).sum() == 1
    np.testing.assert_allclose(n[0, 0], [0.0, -1.0], atol=0.03)
    # the line holds the whole wall, grown, and lies within FLAT of its nearest hit
    assert (wall @ n[0, 0] + 0.3 <= b[0, 0] + 1e-12).all()
    assert b[0, 0] - (wall[picks[0, 0]] @ n[0, 0] + 0.3) <= FLAT


def test_a_corridor_is_two_lines_and_a_corner_three():
    x = np.linspace(-5, 5, 200)
    corridor = np.vstack(
        [np.column_stack([x, np.full(200, -1.0)]), np.column_stack([x, x * 0 + 1])]
    )
    picks, _, _ = spread(corridor, np.zeros(400), np.array([[0.0, 0.2]]), 0.3, 6)
    assert (picks[0] >= 0).sum() == 2
    corner = np.vstack([corridor, np.column_stack([np.full(50, 2.0), np.linspace(-1, 1, 50)])])
    picks, _, _ = spread(corner, np.zeros(450), np.array([[1.0, 0.2]]), 0.3, 6)
    assert (picks[0] >= 0).sum() == 3


@settings(max_examples=50, deadline=None)
@given(clouds(), st.lists(st.tuples(coords, coords), min_size=1, max_size=6))
def test_clearances_of_a_cloud_are_its_distances_less_its_radii(
    cloud: tuple[np.ndarray, np.ndarray], at: list[tuple[float, float]]
):
    xy = cloud[0]
    p = np.array(at)
    obs = ObstacleSet([Points(xy[: len(xy) // 2]), Points(xy[len(xy) // 2 :], radius=0.25)])
    radii = np.r_[np.zeros(len(xy) // 2), np.full(len(xy) - len(xy) // 2, 0.25)]
    want = cdist(p, xy) - radii[None]
    np.testing.assert_allclose(obs.clearance(p, np.zeros(len(p))), want, atol=1e-9)
    np.testing.assert_allclose(
        obs.least_clearance(p, np.zeros(len(p))), want.min(axis=1), atol=1e-12
    )
    q, normal, d = Points(xy).nearest(p, np.zeros(len(p)))
    np.testing.assert_allclose(d, cdist(p, xy).min(axis=1), atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(p - q).T), d, atol=1e-12)  # q is that nearest point
    away = d > 1e-6
    np.testing.assert_allclose((normal * d[:, None])[away], (p - q)[away], atol=1e-9)


def _cast(pose: tuple[float, float, float], angles: np.ndarray) -> np.ndarray:
    """Ranges of beams from ``pose`` to the circle of radius 1 at (3, 0), in closed form."""
    x, y, theta = pose
    a = theta + angles
    d = np.column_stack([np.cos(a), np.sin(a)])
    f = np.array([x - 3.0, y])
    b, c = d @ f, f @ f - 1.0
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, -b - np.sqrt(disc), np.inf)


def test_a_scan_s_hits_lie_where_its_beams_meet_the_world():
    angles = np.linspace(-0.5, 0.5, 101)
    pose = (0.2, 0.1, 0.05)
    ranges = _cast(pose, angles)
    hits = LaserScan(ranges, angles[0], angles[1] - angles[0], range_max=10.0, pose=pose).points()
    assert len(hits) == np.isfinite(ranges).sum() > 20
    np.testing.assert_allclose(np.hypot(hits.xy[:, 0] - 3.0, hits.xy[:, 1]), 1.0, atol=1e-9)


def test_a_scan_drops_what_is_no_hit_and_a_sensor_mounted_on_the_robot_is_placed():
    ranges = [1.0, np.nan, np.inf, 0.05, 4.0, 2.0]
    scan = LaserScan(ranges, 0.0, 0.5, range_min=0.1, range_max=4.0, pose=(1.0, 2.0, 0.0))
    hits = scan.points().xy
    np.testing.assert_allclose(hits, [[2.0, 2.0], [1.0 + 2 * math.cos(2.5), 2 + 2 * math.sin(2.5)]])
    x, y, theta = LaserScan.mounted([1.0, 1.0, math.pi / 2], (0.3, 0.1, 0.2))
    np.testing.assert_allclose((x, y, theta), (0.9, 1.3, math.pi / 2 + 0.2), atol=1e-12)


@pytest.mark.parametrize(
    ("make", "names"),
    [
        (lambda: Points([[0.0, 1.0], [np.nan, 2.0]]), "points[1, 0]"),
        (lambda: Points([1.0, 2.0, 3.0]), "(n, 2)"),
        (lambda: Points([[0.0, 0.0]], radius=-1), "radius"),
        (lambda: LaserScan([1.0], 0.0, 0.1, pose=(0.0, 0.0)), "pose"),
        (lambda: LaserScan([1.0], 0.0, 0.1, range_min=2.0, range_max=1.0, pose=(0, 0, 0)), "range"),
        (lambda: LaserScan(["a"], 0.0, 0.1, pose=(0, 0, 0)), "ranges"),
    ],
)
def test_bad_points_and_scans_are_refused_naming_the_field(make, names):
    with pytest.raises(ConfigError, match=re.escape(names)):
        make()


def test_a_grid_s_occupied_cells_are_discs_that_cover_them():
    occ = np.zeros((10, 20), bool)
    occ[2:5, 7] = True
    grid = OccupancyGrid(occ, resolution=0.1, origin=(1.0, -1.0))
    cloud = Points.from_grid(grid)
    assert len(cloud) == 3
    np.testing.assert_allclose(cloud.xy[:, 0], 1.75)
    # every corner of every occupied cell is within a point's radius
    corners = np.array([[1.7, -0.8], [1.8, -0.8], [1.7, -0.5], [1.8, -0.5]])
    assert (cdist(corners, cloud.xy).min(axis=1) <= cloud.radius + 1e-12).all()
    # and the planner's raster of the cloud covers the grid's own cells
    assert (cloud.cells(grid) | ~occ).all()


def _corridor_scan(state: np.ndarray, beams: int) -> LaserScan:
    """A scan from the robot of a corridor (walls y = +-1.5) with a pillar (0.3 m at (15, 0.9)),
    cast in closed form."""
    a = state[2] + np.linspace(-np.pi, np.pi, beams, endpoint=False)
    d = np.column_stack([np.cos(a), np.sin(a)])
    r = np.full(beams, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for wall in (-1.5, 1.5):
            t = (wall - state[1]) / d[:, 1]
            r = np.where((t > 0) & (t < r), t, r)
        f = state[:2] - [15.0, 0.9]
        b, c = d @ f, f @ f - 0.09
        t = -b - np.sqrt(b * b - c)
        r = np.where((b * b > c) & (t > 0) & (t < r), t, r)
    return LaserScan(r, -np.pi, 2 * np.pi / beams, range_max=8.0, pose=tuple(state[:3]))


@pytest.mark.parametrize("compiled", [False, True])
def test_a_tracker_on_scans_alone_passes_a_pillar_and_keeps_off_the_walls(compiled: bool):
    if compiled:
        pytest.importorskip("numba")
    ref = linmpc.Reference.from_path([[0.0, -0.3], [22.0, 0.6]], dt=0.1, start_heading=0.0)
    tracker = linmpc.LTVTracker(ref, arena=(-1, -2, 31, 2), compiled=compiled)
    truth = ObstacleSet([linmpc.Circle(15.0, 0.9, 0.3), linmpc.Box(-1, 1.5, 31, 2)])
    truth = ObstacleSet([*truth, linmpc.Box(-1, -2, 31, -1.5)])
    s, least = np.array([0.0, -0.3, 0.0]), np.inf
    for k in range(300):
        u, _ = tracker.step(s, 0.1 * k, _corridor_scan(s, 360))
        assert np.isfinite(u).all()
        s = linmpc.exact_step(s, u, 0.1)
        least = min(
            least, truth.least_clearance(s[None, :2], [0.0])[0] - tracker.config.robot_radius
        )
        if tracker.reached(s):
            break
    assert tracker.reached(s), s  # the reference runs through the pillar: it went round
    assert least >= 0.0


def test_plan_path_and_a_scenario_file_take_points_and_scans(tmp_path: Path):
    wall = np.column_stack([np.full(80, 5.0), np.linspace(0, 3.5, 80)])
    planned = linmpc.plan_path((1, 2, 0), (9, 2), obstacles=[Points(wall)], arena=(0, 0, 10, 6))
    path = planned.reference.states[:, :2]
    assert (cdist(path, wall).min(axis=1) >= planned.scenario.radius).all()
    assert path[:, 1].max() > 3.5 + planned.scenario.radius  # over the wall's end
    np.savetxt(tmp_path / "wall.csv", wall, delimiter=",", header="x, y")
    np.savetxt(tmp_path / "ranges.txt", np.full(36, 0.6))
    (tmp_path / "s.toml").write_text(
        "[arena]\nwidth = 10\nheight = 6\n[start]\nx = 1\ny = 2\n[goal]\nx = 9\ny = 2\n"
        '[[points]]\nfile = "wall.csv"\n'
        '[[scans]]\nfile = "ranges.txt"\nangle_min = 0.0\nangle_increment = 0.1745\n'
        "pose = [7.5, 5.0, 0.0]\n"
    )
    sc = linmpc.load_scenario(tmp_path / "s.toml")
    assert [len(p) for p in sc.points] == [80, 36]
    run = linmpc.simulate(linmpc.plan(sc))
    assert run.reached_goal and run.collisions == 0


@pytest.mark.parametrize(
    ("entry", "names"),
    [
        ('[[points]]\nxy = [[1, 1]]\nfile = "x.csv"\n', "give xy or file"),
        ('[[points]]\nfile = "nowhere.csv"\n', "points[0].file 'nowhere.csv'"),
        ("[[scans]]\nranges = [1.0]\nangle_min = 0.0\nangle_increment = 0.1\n", "scans[0].pose"),
        (
            '[[scans]]\nranges = ["a"]\nangle_min = 0\nangle_increment = 0.1\npose = [0, 0, 0]\n',
            "scans[0].ranges",
        ),
        ("[[points]]\nxy = [[1, 2, 3]]\n", "points[0]"),
    ],
)
def test_a_scenario_s_bad_points_are_refused_naming_the_table(tmp_path: Path, entry, names):
    (tmp_path / "s.toml").write_text(
        "[arena]\nwidth = 10\nheight = 6\n[start]\nx = 1\ny = 2\n[goal]\nx = 9\ny = 2\n" + entry
    )
    with pytest.raises(ScenarioError, match=re.escape(names)):
        linmpc.load_scenario(tmp_path / "s.toml")


def test_a_step_takes_a_live_grid_and_a_mixed_list():
    occ = np.zeros((40, 60), bool)
    occ[0:25, 30:32] = True
    grid = OccupancyGrid(occ, resolution=0.1, origin=(0.0, 0.0))
    ref = linmpc.Reference.from_path([[1.0, 1.0], [5.0, 1.0]], dt=0.1, start_heading=0.0)
    tracker = linmpc.LTVTracker(ref, arena=(0, 0, 6, 4))
    cells = ObstacleSet([grid])
    s = np.array([1.0, 1.0, 0.0])
    for k in range(120):
        u, _ = tracker.step(s, 0.1 * k, [grid, np.array([[2.0, 3.5, 0.2]])])
        s = linmpc.exact_step(s, u, 0.1)
        assert cells.least_clearance(s[None, :2], [0.0])[0] >= tracker.config.robot_radius - 1e-6
    assert s[0] < 3.0 - tracker.config.robot_radius  # the wall is across its way: it waits


def test_a_logged_run_with_moving_discs_per_step_and_jitter_is_scored_as_it_was():
    """A loop of one's own, its clock jittering by 2 ms, a disc crossing the robot's way given as
    an (n, 5) row at every step: the Recorder's log scores the contact the loop's own check
    finds, step by step, and the same log without the disc has none."""
    planned = linmpc.plan_path((0, 0, 0), (8, 0), arena=(-1, -3, 9, 3))
    tracker = linmpc.make_tracker(planned)
    recorder, rng = linmpc.Recorder(), np.random.default_rng(3)
    state, t, touching = np.array([0.0, 0.0, 0.0]), 0.0, 0
    for k in range(60):
        disc = np.array([[4.0, -2.0 + 0.5 * t, 0.4, 0.0, 0.5]])  # crosses at 4 m, 8 s in
        u, record = tracker.step(state, t, None)  # the tracker is blind to it
        recorder.add(t, state, u, disc, record)
        state = linmpc.exact_step(state, u, 0.1)
        t = round(0.1 * (k + 1) + rng.uniform(-0.002, 0.002), 6)
        centre = disc[0, :2] + disc[0, 3:] * (t - recorder.times[-1])
        touching += np.hypot(*(state[:2] - centre)) < 0.4 + planned.scenario.radius
    recorder.end(t, state)
    log = recorder.log()
    assert len(log["obstacles"]) == len(log["controls"]) == 60
    run = recorder.score(planned)
    assert touching > 0 and run.collisions >= touching  # substeps: at least the states'
    blind = linmpc.from_log(planned, log["times"], log["states"], log["controls"])
    assert blind.collisions == 0
    with pytest.raises(ConfigError, match="one entry per logged state"):
        linmpc.from_log(planned, log["times"], log["states"], log["controls"], obstacles=[None] * 7)


def test_a_hostile_scan_or_cloud_gets_a_clear_error_and_an_empty_one_holds_nothing():
    ref = linmpc.Reference.from_path([[0.0, 0.0], [5.0, 0.0]], dt=0.1)
    tracker = linmpc.LTVTracker(ref)
    with pytest.raises(ConfigError, match=r"scan beam 0: range 1e\+300 m"):
        tracker.step([0, 0, 0], 0.0, LaserScan([1e300, 1.0], 0.0, 0.1, pose=(0, 0, 0)))
    for huge in (LaserScan(np.ones(20000), 0.0, 1e-4, pose=(0, 0, 0)), Points(np.ones((20000, 2)))):
        with pytest.raises(ConfigError, match="more than 10000 given to one step"):
            tracker.step([0, 0, 0], 0.1, huge)
    blind = LaserScan(np.full(100, np.inf), 0.0, 0.01, pose=(0, 0, 0))
    assert len(ObstacleSet([blind])) == 0 and len(ObstacleSet([Points(np.zeros((0, 2)))])) == 0
    u, _ = tracker.step([0, 0, 0], 0.2, blind)
    assert np.isfinite(u).all()
