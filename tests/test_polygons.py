"""Convex polygons: validation, geometry against brute force and against the box, rasterisation,
the tracker's cuts, the NMPC and the scenario file."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from linmpc import Box, ConfigError, ObstacleSet, ScenarioError
from linmpc.cli import main
from linmpc.constraints.cuts import stage_cuts
from linmpc.obstacles import Polygon
from linmpc.scenarios.factory import make_tracker, mpc_config
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate
from planners import OccupancyGrid

DIAMOND = Polygon(((14.0, 4.0), (16.5, 6.5), (14.0, 9.0), (11.5, 6.5)))

points = st.lists(
    st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=3, max_size=12, unique=True
)


def hull(pts):
    """A convex polygon from random points (scipy's hull: an independent construction)."""
    pts = np.asarray(pts, dtype=float)
    try:
        h = ConvexHull(pts)
    except Exception:
        return None
    v = pts[h.vertices]
    if h.volume < 1e-3 or np.min(np.hypot(*(np.roll(v, -1, 0) - v).T)) < 1e-3:
        return None
    return v


def brute_clearance(poly, p):
    v = poly.vertices
    e = np.roll(v, -1, 0) - v
    s = np.linspace(0.0, 1.0, 2001)
    boundary = np.concatenate([v[i] + s[:, None] * e[i] for i in range(len(v))])
    dist = np.hypot(*(p[:, None, :] - boundary[None]).transpose(2, 0, 1)).min(axis=1)
    r = p[:, None, :] - v[None]
    inside = np.all(e[None, :, 0] * r[..., 1] - e[None, :, 1] * r[..., 0] > 0, axis=1)
    return np.where(inside, -dist, dist)


@settings(max_examples=60, deadline=None)
@given(points, st.booleans())
def test_nearest_point_and_clearance_match_brute_force(pts, clockwise):
    v = hull(pts)
    if v is None:
        return
    poly = Polygon(tuple(map(tuple, v[::-1] if clockwise else v)))
    q = np.random.default_rng(0).uniform(-7, 7, (100, 2))
    surface, normal, clear = poly.nearest(q, np.zeros(100))
    step = np.abs(np.roll(v, -1, 0) - v).max() / 2000
    np.testing.assert_allclose(clear, brute_clearance(poly, q), atol=step + 1e-9)
    np.testing.assert_allclose(surface + clear[:, None] * normal, q, atol=1e-9)
    # The cut's line supports the polygon: every vertex lies on the obstacle's side of it.
    n, b = poly.cut(q, np.zeros(100), 0.3)
    outside = clear > 0
    assert (n[outside] @ v.T <= (b[outside] - 0.3)[:, None] + 1e-9).all()


def test_a_rectangle_is_the_same_obstacle_as_a_box():
    box = Box(1.0, -1.0, 4.0, 0.5)
    poly = Polygon(((1.0, -1.0), (4.0, -1.0), (4.0, 0.5), (1.0, 0.5)))
    p = np.random.default_rng(1).uniform(-2, 6, (500, 2))
    for a, b in zip(box.nearest(p, np.zeros(500)), poly.nearest(p, np.zeros(500)), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    s = ObstacleSet([box, poly])
    normal, offset, _ = stage_cuts(s, p[:5], np.zeros(5), np.zeros(5), p[0], 0.5)
    np.testing.assert_allclose(normal[:, 0], normal[:, 1], atol=1e-12)
    np.testing.assert_allclose(offset[:, 0], offset[:, 1], atol=1e-12)
    grid = OccupancyGrid.from_shapes(6, 4, 0.1, origin=(0.0, -2.0))
    np.testing.assert_array_equal(box.cells(grid), poly.cells(grid))


@pytest.mark.parametrize(
    ("pts", "match"),
    [
        (((0, 0), (1, 0)), "3 or more"),
        (((0, 0), (1, 0), (2, 0)), "zero area"),
        (((0, 0), (2, 0), (1, 0.5), (2, 2), (0, 2)), "not convex"),
        (((0, 0), (3, 3), (3, 0), (0, 2)), "not convex"),  # a bow tie
        (((0, 0), (2, 0), (2, 0), (1, 1)), "repeated vertex"),
        (((0, 0), (1, float("nan")), (0, 1)), "finite"),
        (("a", "b", "c"), "numbers"),
    ],
)
def test_bad_polygons_are_refused(pts, match):
    with pytest.raises(ConfigError, match=match):
        Polygon(pts)


def test_a_pentagram_winds_twice_and_is_refused():
    a = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    with pytest.raises(ConfigError, match="winds round"):
        Polygon(tuple(zip(np.cos(a), np.sin(a), strict=True)))


def test_orientation_and_collinear_vertices_are_normalised():
    square = Polygon(((0, 0), (0, 1), (0.5, 1), (1, 1), (1, 0)))  # clockwise, a midpoint
    assert square.points == ((1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0))


def test_rasterisation_blocks_exactly_the_cells_the_polygon_overlaps():
    poly = Polygon(tuple((x + 0.1, y + 0.07) for x, y in DIAMOND.points))  # off the lattice
    res = 0.25
    grid = OccupancyGrid.from_shapes(20, 12, res)
    cells = poly.cells(grid)
    # An independent test: sample each cell square densely; a cell with a sample inside must be
    # blocked, and a blocked cell must come within half a diagonal of the polygon.
    f = (np.arange(21) + 0.5) / 21
    rows, cols = np.nonzero(np.ones(cells.shape, dtype=bool))
    sx = (cols[:, None, None] + f[None, :, None]) * res
    sy = (rows[:, None, None] + f[None, None, :]) * res
    samples = np.column_stack(
        [np.broadcast_to(sx, (len(rows), 21, 21)).ravel(), sy.repeat(21, 1).ravel()]
    )
    inside = (poly.nearest(samples, np.zeros(len(samples)))[2] < 0).reshape(len(rows), -1).any(1)
    assert cells[rows[inside], cols[inside]].all()
    centre = np.column_stack([(cols + 0.5) * res, (rows + 0.5) * res])
    clear = poly.nearest(centre, np.zeros(len(centre)))[2]
    assert (clear[cells[rows, cols]] <= res * np.sqrt(0.5) + 1e-9).all()
    assert cells.sum() > (clear <= 0).sum()  # conservative: more than the centres inside


SCENARIO = """
name = "poly"
[arena]
width = 20.0
height = 12.0
[start]
x = 2.0
y = 6.5
[goal]
x = 18.0
y = 6.0
[[polygons]]
points = [[8.0, 3.0], [11.0, 6.5], [8.0, 10.0], [6.0, 6.5]]
[[polygons]]
points = {points}
[sim]
max_time = 60.0
"""


def test_polygons_from_the_scenario_file_are_planned_around_and_tracked(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(points="[[13.0, 0.0], [14.0, 0.0], [15.0, 8.0]]"))
    sc = load_scenario(path)
    assert len(sc.polygons) == 2 and sc.polygons[0] in sc.known_obstacles
    p = plan(sc)
    assert p.inflated.occupied[int(6.5 / sc.resolution), int(8.0 / sc.resolution)]
    sim = simulate(p, make_tracker(p))
    assert sim.reached_goal and sim.collisions == 0
    assert sim.min_known_clearance_m > 0
    # The robot went round the first polygon: it left the straight line y = 6.5 by more than
    # the polygon's half height plus its radius somewhere.
    assert np.abs(sim.states[:, 1] - 6.5).max() > 3.5 + 0.5


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ("[[13.0, 0.0], [14.0, 0.0]]", r"polygons\[1\]\.points: a polygon needs 3"),
        ("[[13.0, 0.0], [14.0, 0.0], [15.0, 0.0]]", r"polygons\[1\]\.points: .*zero area"),
        ("[[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]]", "not convex"),
        ('"square"', r"polygons\[1\]\.points must be a list of \[x, y\] numbers"),
        ("[[1, 2, 3], [0, 0], [1, 1]]", "must be a list of"),
    ],
)
def test_a_bad_polygon_in_a_scenario_names_the_field(tmp_path, points, match, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(points=points))
    with pytest.raises(ScenarioError, match=match):
        load_scenario(path)
    assert main(["run", str(path), "--no-plots"]) == 2
    assert capsys.readouterr().err.startswith("linmpc: error:")


def test_the_nmpc_keeps_clear_of_polygons():
    pytest.importorskip("casadi")
    from linmpc.control.nonlinear import NMPC

    p = plan(load_scenario("polygons"))
    nmpc = NMPC(p.reference, mpc_config(p.scenario, horizon=15))
    sim = simulate(p, nmpc, max_time=12.0)
    assert sim.collisions == 0 and sim.min_clearance_m > 0
    # It passed close to the polygons: their constraints were active, not idle.
    near = ObstacleSet(p.scenario.polygons).clearance(
        sim.samples[:, :2], np.zeros(len(sim.samples))
    )
    assert near.min() - p.scenario.radius < 0.3


@settings(max_examples=40, deadline=None)
@given(points, st.floats(0.0, 1.0))
def test_nmpc_polygon_distance_is_conservative(pts, inflation):
    ca = pytest.importorskip("casadi")
    v = hull(pts)
    if v is None:
        return
    poly = Polygon(tuple(map(tuple, v)))
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    params = ca.DM(np.resize(poly.nlp_params(), poly.nlp_size + 14))  # padded, as in a slot
    f = ca.Function("d", [x, y], [Polygon.casadi_distance(ca, x, y, params, inflation)])
    q = np.random.default_rng(2).uniform(-8, 8, (200, 2))
    smooth = np.array([float(f(*pt)) for pt in q])
    true = poly.nearest(q, np.zeros(200))[2] - inflation
    assert (smooth <= true + 1e-6).all()  # >= 0 only where the true clearance is
    k = poly.nlp_size // 7 + 2
    assert (smooth >= true - np.log(k) / 50.0 - 1e-6).all()  # and not much more cautious
