"""Obstacles: nearest points, normals and clearance against brute force."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import Box, Circle, ConfigError, ObstacleSet
from linmpc.compiled import kernels
from linmpc.constraints.cuts import nearest_cuts, stage_cuts
from linmpc.obstacles import Polygon
from linmpc.obstacles.box import smallest

coord = st.floats(-10, 10)


def _box_boundary(b: Box, n: int = 4000) -> np.ndarray:
    t = np.linspace(0, 1, n)
    return np.vstack(
        [
            np.column_stack([b.x0 + t * (b.x1 - b.x0), np.full(n, b.y0)]),
            np.column_stack([b.x0 + t * (b.x1 - b.x0), np.full(n, b.y1)]),
            np.column_stack([np.full(n, b.x0), b.y0 + t * (b.y1 - b.y0)]),
            np.column_stack([np.full(n, b.x1), b.y0 + t * (b.y1 - b.y0)]),
        ]
    )


@settings(max_examples=80)
@given(
    coord,
    coord,
    coord,
    coord,
    st.floats(0.1, 3),
    st.floats(-1, 1),
    st.floats(-1, 1),
    st.floats(0, 5),
)
def test_circle_clearance_and_cut(px, py, cx, cy, r, vx, vy, t):
    c = Circle(cx, cy, r, (vx, vy))
    q, n, d = ObstacleSet([c]).nearest([[px, py]], [t])
    centre = np.array(c.center_at(t))
    dist = np.hypot(px - centre[0], py - centre[1])
    assert d[0, 0] == pytest.approx(dist - r, abs=1e-9)
    assert np.linalg.norm(n[0, 0]) == pytest.approx(1.0)
    assert np.linalg.norm(q[0, 0] - centre) == pytest.approx(r)
    # The tangent half-plane through q contains the whole disc on its other side.
    ang = np.linspace(0, 2 * np.pi, 721)
    disc = centre + r * np.column_stack([np.cos(ang), np.sin(ang)])
    assert (disc @ n[0, 0] <= q[0, 0] @ n[0, 0] + 1e-9).all()


@settings(max_examples=80)
@given(coord, coord, coord, coord, coord, coord)
def test_box_clearance_matches_boundary_sampling(px, py, x0, y0, x1, y1):
    if abs(x1 - x0) < 0.05 or abs(y1 - y0) < 0.05:
        return
    (x0, x1), (y0, y1) = sorted((x0, x1)), sorted((y0, y1))
    b = Box(x0, y0, x1, y1)
    q, n, d = ObstacleSet([b]).nearest([[px, py]], [0.0])
    bd = np.linalg.norm(_box_boundary(b) - [px, py], axis=1).min()
    inside = b.x0 < px < b.x1 and b.y0 < py < b.y1
    assert d[0, 0] == pytest.approx(-bd if inside else bd, abs=5e-3)
    # The cut keeps every corner of the box on the obstacle side.
    corners = np.array([[b.x0, b.y0], [b.x1, b.y0], [b.x0, b.y1], [b.x1, b.y1]])
    assert (corners @ n[0, 0] <= q[0, 0] @ n[0, 0] + 1e-9).all()


def test_fallback_normal_at_centre():
    _, n, d = ObstacleSet([Circle(1, 1, 0.5)]).nearest([[1, 1]], [0.0], [[0.0, 1.0]])
    np.testing.assert_allclose(n[0, 0], [0, 1])
    assert d[0, 0] == pytest.approx(-0.5)


def test_array_input_and_errors():
    obs = ObstacleSet(np.array([[0, 0, 1], [5, 5, 2]]))
    assert len(obs) == 2
    with pytest.raises(ConfigError, match="radius"):
        Circle(0, 0, -1)
    with pytest.raises(ConfigError, match="finite"):
        Circle(0, float("nan"), 1)
    with pytest.raises(ConfigError, match="obstacles"):
        ObstacleSet(["nope"])


@settings(max_examples=150)
@given(
    st.lists(st.tuples(coord, coord, st.floats(0.2, 3)), min_size=1, max_size=4),
    st.lists(st.tuples(coord, coord, st.floats(-4, 4)), min_size=1, max_size=6),
    st.tuples(coord, coord),
    st.floats(0.0, 1.0),
)
def test_cuts_are_tangent_and_keep_the_robot_feasible(discs, stages, position, inflation):
    obs = ObstacleSet([Circle(x, y, r) for x, y, r in discs])
    pts = np.array([s[:2] for s in stages])
    heads = np.array([s[2] for s in stages])
    normal, offset, _ = stage_cuts(
        obs, pts, heads, np.zeros(len(pts)), position, inflation, (-12, -12, 12, 12)
    )
    ang = np.linspace(0, 2 * np.pi, 361)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    for j, (x, y, r) in enumerate(discs):
        grown = np.array([x, y]) + (r + inflation) * ring
        for k in range(len(pts)):
            n, b = normal[k, j], offset[k, j]
            assert np.linalg.norm(n) == pytest.approx(1.0)
            # Tangent: the grown disc touches the line and lies entirely on the far side.
            assert (grown @ n).max() == pytest.approx(b, abs=1e-3 * (r + inflation) + 1e-9)
            # Never excludes both the robot and its nominal point (when outside the grown disc).
            if np.hypot(position[0] - x, position[1] - y) >= r + inflation:
                nominal_ok = (
                    np.hypot(*(pts[k] - [x, y])) >= r + inflation and pts[k] @ n >= b - 1e-9
                )
                assert np.dot(n, position) >= b - 1e-9 or nominal_ok


def _side_of(normal, offset, point):
    """Whether ``point`` satisfies the cut n' p >= b."""
    return bool(float(np.dot(normal, point)) >= offset - 1e-9)


def test_discs_too_close_to_pass_between_share_one_side():
    # Two discs either side of a straight nominal along y = 0, their gap (0.2 m) narrower than the
    # robot (0.53 m grown radius): passing between them is impossible.
    obs = ObstacleSet([Circle(5.0, 0.7, 0.6), Circle(5.0, -0.7, 0.6)])
    pts = np.column_stack([np.linspace(1, 9, 17), np.zeros(17)])
    normal, offset, _ = stage_cuts(obs, pts, np.zeros(17), np.zeros(17), [0.5, 0.0], 0.53)
    k = 8  # the stage between the discs
    # Every point on one side, beyond both discs, meets both cuts; so does no point between them.
    above, below = np.array([5.0, 2.5]), np.array([5.0, -2.5])
    ok_above = all(_side_of(normal[k, j], offset[k, j], above) for j in range(2))
    ok_below = all(_side_of(normal[k, j], offset[k, j], below) for j in range(2))
    assert ok_above != ok_below
    # The plain rule, one disc at a time, would pass each on its own side: no point meets both.
    for j in range(2):
        alone = ObstacleSet([obs.circles[j]])
        n1, b1, _ = stage_cuts(alone, pts, np.zeros(17), np.zeros(17), [0.5, 0.0], 0.53)
        assert not _side_of(n1[k, 0], b1[k, 0], above if j == 0 else below)


def test_the_side_to_pass_a_disc_head_on_counts_a_moving_disc_where_it_will_be():
    # The nominal runs through a static disc's centre, so the side is the one with more room.
    # A moving disc beside it is on the left at t = 0 and on the right by the time the robot
    # gets there: the cuts must be those of a still disc where the moving one will be then.
    ahead = Circle(5.0, 0.0, 0.5)
    pts = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])
    times = 4.0 + 0.1 * (np.arange(11) - 5)  # the stage at the disc, x = 5, at t = 4
    args = (pts, np.zeros(11), times, [0.0, 0.0], 0.3)
    moving = ObstacleSet([ahead, Circle(5.0, 2.0, 0.3, velocity=(0.0, -1.0))])  # (5, -2) at 4
    normal, offset, _ = stage_cuts(moving, *args)
    still = ObstacleSet([ahead, Circle(5.0, -2.0, 0.3)])
    normal_still, offset_still, _ = stage_cuts(still, *args)
    np.testing.assert_allclose(normal[:, 0], normal_still[:, 0])
    np.testing.assert_allclose(offset[:, 0], offset_still[:, 0])
    # ... and not those of the disc where it was at t = 0.
    was = ObstacleSet([ahead, Circle(5.0, 2.0, 0.3)])
    assert not np.allclose(stage_cuts(was, *args)[0][:, 0], normal[:, 0])


def test_the_side_to_pass_a_disc_head_on_counts_obstacles_out_of_the_horizons_reach():
    # The nominal runs through the disc's centre; a box just beside the disc, on the side the
    # tie would otherwise pick, is out of the horizon's reach, so `near` leaves it out. The
    # side must still be the one away from the box: the cuts of the subset are the whole set's.
    disc, box = Circle(5.0, 0.0, 0.5), Box(4.5, 1.2, 5.5, 1.5)
    pts = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])
    args = (pts, np.zeros(11), np.zeros(11), [0.0, 0.0], 0.3)
    whole = ObstacleSet([disc, box])
    sub = whole.near(pts, np.zeros(11), 1.0)
    assert sub.obstacles == (disc,)
    np.testing.assert_allclose(stage_cuts(sub, *args)[0][:, 0], stage_cuts(whole, *args)[0][:, 0])
    # The side is the one away from the box, whichever side the box is on: the cuts up to
    # the disc push the robot to y < 0 with the box above, to y > 0 with it below.
    for b in (box, Box(4.5, -1.5, 5.5, -1.2)):
        normal = stage_cuts(ObstacleSet([disc, b]).near(pts, np.zeros(11), 1.0), *args)[0][:6, 0]
        assert (np.sign(normal[:, 1]) == -np.sign(b.y0)).all(), (b, normal)


def test_a_moving_disc_is_cut_in_its_own_frame_and_never_asks_to_be_outrun():
    """A disc overtaking from behind at 3.5 m/s on the robot's line (the robot's top speed is
    2 m/s): the cuts are the edge of its velocity obstacle, tangent to it where it is at each
    stage's time, grown by the prediction; the robot's place relative to the disc now lies on
    every edge. Driving on at top speed or standing still breaks them; stepping aside at 1 m/s
    on the chosen side keeps them all."""
    disc = Circle(-4.0, 0.0, 0.8, velocity=(3.5, 0.0))
    times = 0.1 * np.arange(1, 21)
    pts = np.column_stack([times, np.zeros(20)])  # the nominal: on at 1 m/s
    grow = np.minimum(0.1 * times, 0.3)
    args = (pts, np.zeros(20), times, [0.0, 0.0], 0.28)
    normal, offset, clear = stage_cuts(ObstacleSet([disc]), *args, now=0.0, grow=grow)
    centres = np.array([disc.center_at(t) for t in times])
    np.testing.assert_allclose(clear[:, 0], np.linalg.norm(pts - centres, axis=1) - 0.8)
    grown = 0.8 + 0.28 + grow
    np.testing.assert_allclose(offset[:, 0], np.sum(normal[:, 0] * centres, axis=1) + grown)
    # The robot where it is now, carried along with the disc, is on each stage's edge.
    along = np.array([0.0, 0.0]) + np.outer(times, disc.velocity)
    np.testing.assert_allclose(np.sum(normal[:, 0] * along, axis=1), offset[:, 0], atol=1e-12)

    def worst(path):
        return float((np.sum(normal[:, 0] * path, axis=1) - offset[:, 0]).min())

    assert worst(np.column_stack([2.0 * times, 0 * times])) < -0.5  # outrunning it: no
    assert worst(0 * pts) < -0.5  # standing still: no
    aside = np.sign(normal[0, 0, 1])  # the normals point to the side it is passed on
    assert worst(np.column_stack([times, aside * 1.0 * times])) > 0.0
    assert worst(np.column_stack([times, -aside * 1.0 * times])) < -0.5


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 200), st.floats(0.05, 2.0))
def test_least_clearance_is_the_brute_force_minimum(seed, boxes, step):
    """The local blocks and the widening search give exactly the minimum over every obstacle,
    for a random walk (close points) among boxes and moving discs that appear late."""
    rng = np.random.default_rng(seed)
    corners = rng.uniform(0, 40, (boxes, 2))
    obs = [Box(x, y, x + rng.uniform(0.1, 4), y + rng.uniform(0.1, 4)) for x, y in corners]
    obs += [Circle(x, y, 0.5, (1.0, -0.5), t0=float(rng.uniform(0, 5))) for x, y in corners[:3]]
    s = ObstacleSet(obs)
    walk = np.cumsum(rng.normal(0, step, (700, 2)), axis=0) + 20
    t = np.linspace(0, 20, len(walk))
    since = np.array([getattr(o, "t0", 0.0) for o in s.obstacles])
    every = np.where(t[:, None] + 1e-9 >= since[None, :], s.clearance(walk, t), np.inf)
    np.testing.assert_array_equal(s.least_clearance(walk, t, since), every.min(axis=1))
    np.testing.assert_array_equal(s.least_clearance(walk, t), s.clearance(walk, t).min(axis=1))


@pytest.mark.parametrize("compiled", [True, False], ids=["kernel", "numpy"])
@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1), st.integers(1, 80), st.integers(1, 6), st.booleans(), st.booleans()
)
def test_nearest_cuts_are_those_of_the_nearest_obstacles(
    compiled, seed, boxes, slots, mixed, inside
):
    """``nearest_cuts`` returns, per point, the cuts of its M obstacles of least clearance: the
    rows of the full cuts (the reference) of those columns, inside a box too, named by their
    columns in the set that ``near`` was called on. (Boxes alone, with no point inside one, take
    a path of their own: the compiled kernel, or its numpy twin.)"""
    kernels.load()
    if compiled and not kernels.enabled():
        pytest.skip("the kernels are off (no numba, or LINMPC_JIT=0)")
    with contextlib.nullcontext() if compiled else kernels.disabled():
        _check_nearest_cuts(seed, boxes, slots, mixed, inside)


def _check_nearest_cuts(seed: int, boxes: int, slots: int, mixed: bool, inside: bool) -> None:
    rng = np.random.default_rng(seed)
    corners = rng.uniform(0, 10, (boxes, 2))
    obs: list = [Box(x, y, x + rng.uniform(0.1, 2), y + rng.uniform(0.1, 2)) for x, y in corners]
    if mixed:
        obs += [Circle(*rng.uniform(0, 10, 2), 0.4), Polygon([(1, 1), (2, 1), (1.5, 2)])]
    whole = ObstacleSet(obs)
    pts = rng.uniform(-1, 11, (12, 2))
    if inside:
        pts[0] = corners[0] + 0.05  # inside the first box
    else:
        pts = pts[whole.clearance(pts, np.zeros(12)).min(axis=1) > 1e-9]
        pts = np.vstack([pts, np.full((12 - len(pts), 2), -1.0)])  # (-1, -1): outside them all
    s = whole.near(pts, np.zeros(12), 1.0)
    args = (pts, np.zeros(12), np.zeros(12), [5.0, 5.0], 0.3)
    normal, offset, clear = stage_cuts(whole, *args)
    n_k, b_k, c_k, source = nearest_cuts(s, *args, slots=slots)
    k = min(slots, len(s))
    assert n_k.shape == (12, k, 2) and b_k.shape == c_k.shape == source.shape == (12, k)
    for i in range(12):
        assert len(set(source[i])) == k
        # The k nearest of the whole set, unless the window of near() left some out.
        nearest = np.sort(clear[i])[:k]
        within = nearest[nearest <= 1.0]
        assert np.sort(c_k[i])[: within.size] == pytest.approx(within)
        np.testing.assert_allclose(clear[i, source[i]], c_k[i])
        np.testing.assert_allclose(offset[i, source[i]], b_k[i])
        np.testing.assert_allclose(normal[i, source[i]], n_k[i])
    with pytest.raises(ConfigError, match="slots"):
        nearest_cuts(s, *args, slots=0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 120), st.integers(1, 6), st.booleans())
def test_smallest_picks_the_k_least_of_every_row(seed, n, k, ties):
    """``smallest`` (argpartition up to 32 columns, k argmins beyond) picks, in every row,
    k distinct columns holding the row's k least values, ties included."""
    k = min(k, n - 1)
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 5, (20, n)).astype(float) if ties else rng.uniform(0, 9, (20, n))
    pick = smallest(values, k)
    assert pick.shape == (20, k)
    for row, cols in zip(values, pick, strict=True):
        assert len(set(cols.tolist())) == k
        np.testing.assert_array_equal(np.sort(row[cols]), np.sort(row)[:k])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([8, 200]), st.floats(0.2, 2.0))
def test_near_keeps_every_obstacle_in_reach(seed, n, distance):
    """``near`` keeps every obstacle within ``distance`` of the points (brute-force clearance),
    for a small set (tested exactly) and a large one (tested per rounded window); a small set's
    subset holds nothing whose bounding box misses the points' box grown by ``distance``."""
    rng = np.random.default_rng(seed)
    corners = rng.uniform(0, 20, (n, 2))
    obs: list = [Box(x, y, x + rng.uniform(0.1, 1), y + rng.uniform(0.1, 1)) for x, y in corners]
    obs += [Circle(*rng.uniform(0, 20, 2), rng.uniform(0.1, 1)) for _ in range(3)]
    whole = ObstacleSet(obs)
    for _ in range(5):  # several windows, so cached subsets are read back too
        pts = rng.uniform(0, 20, 2) + rng.uniform(-2, 2, (6, 2))
        kept = set(whole.near(pts, np.zeros(6), distance).obstacles)
        clear = whole.clearance(pts, np.zeros(6)).min(axis=0)
        assert {whole.obstacles[j] for j in np.flatnonzero(clear <= distance)} <= kept
        if n == 8:
            lo, hi = pts.min(axis=0) - distance, pts.max(axis=0) + distance
            for ob in kept:
                x0, y0, x1, y1 = ob.bounds()
                assert x1 >= lo[0] and x0 <= hi[0] and y1 >= lo[1] and y0 <= hi[1]


def test_near_shares_one_subset_between_windows_of_the_same_obstacles():
    """A large static set keeps one subset per set of obstacles, not one per window: a
    controller moving through a room reuses the subset (and what it caches) from step to step."""
    rooms = [Box(10.0 * i, 0.0, 10.0 * i + 0.5, 0.5) for i in range(100)]
    whole = ObstacleSet(rooms)
    a = whole.near([[1.0, 1.0]], [0.0], 1.0)
    b = whole.near([[1.6, 1.0]], [0.0], 1.0)  # another window, the same single box in it
    assert a is b and a.obstacles == (rooms[0],)
    assert whole.near([[11.0, 1.0]], [0.0], 1.0).obstacles == (rooms[1],)


def test_near_serves_the_last_window_while_it_holds_the_one_asked_for(monkeypatch):
    """A large static set gives back its last subset, testing no box, for points whose grown
    box lies inside the last rounded window (a robot's horizon moving a few centimetres), and
    that subset still holds every obstacle in reach; points beyond it get a new window."""
    rng = np.random.default_rng(3)
    corners = rng.uniform(0, 20, (200, 2))
    whole = ObstacleSet([Box(x, y, x + 0.3, y + 0.3) for x, y in corners])
    first = whole.near([[10.2, 10.2], [10.8, 10.6]], [0.0, 0.0], 1.0)  # rounded: 9..12 m

    def no_test(*args: object) -> None:
        raise AssertionError("a box was tested")

    monkeypatch.setattr(ObstacleSet, "within", no_test)
    # Grown by 0.5 m: 9.5..10.9, inside 9..12, though rounded out on its own it is 9..11.
    pts = np.array([[10.0, 10.0], [10.4, 10.4]])
    assert whole.near(pts, [0.0, 0.0], 0.5) is first
    clear = whole.clearance(pts, np.zeros(2)).min(axis=0)
    assert {whole.obstacles[j] for j in np.flatnonzero(clear <= 0.5)} <= set(first.obstacles)
    monkeypatch.undo()
    moved = whole.near([[13.5, 10.5]], [0.0], 1.0)
    assert moved is not first
    assert whole.near([[10.5, 10.5]], [0.0], 1.0) is first  # the earlier window, remembered


def test_sets_built_alike_are_numbered_alike():
    obs = [Box(0, 0, 1, 1), Box(2, 2, 3, 3), Circle(3, 0, 0.5), Polygon([(5, 0), (6, 0), (5, 1)])]
    s = ObstacleSet(obs)
    assert s.numbered_like(s) and s.numbered_like(ObstacleSet(list(obs)))
    assert not s.numbered_like(ObstacleSet([obs[1], obs[0], *obs[2:]]))  # the boxes swapped
    assert not s.numbered_like(ObstacleSet([*obs, Box(8, 8, 9, 9)]))
    assert not s.numbered_like(ObstacleSet([Box(0, 0, 1, 2), *obs[1:]]))


@pytest.mark.parametrize("compiled", [True, False])
def test_per_point_arrays_of_the_wrong_length_are_refused_and_one_time_serves_all(compiled):
    """A moving disc's nearest points and cuts read one time (and one heading) per point: one
    for all is every point's, any other length a ConfigError naming the argument, compiled
    (whose loops must never read past an array's end) and in numpy alike."""
    kernels.load()
    disc = Circle(1.0, 1.0, 0.5, (1.0, 0.0), 0.2)
    s = ObstacleSet([disc, Box(4, 4, 5, 5)])
    pts = [[0.0, 0.0], [3.0, 3.0], [5.0, 1.0]]
    with contextlib.nullcontext() if compiled else kernels.disabled():
        for got, want in zip(disc.nearest(pts, 0.7), disc.nearest(pts, [0.7] * 3), strict=True):
            np.testing.assert_array_equal(got, want)
        cuts = stage_cuts(s, pts, 0.3, 0.7, [0.0, 0.0], 0.3)
        for got, want in zip(
            cuts, stage_cuts(s, pts, [0.3] * 3, [0.7] * 3, [0, 0], 0.3), strict=True
        ):
            np.testing.assert_array_equal(got, want)
        bad = [
            (lambda: disc.nearest(pts, [0.0, 1.0]), "times"),
            (lambda: s.nearest(pts, [0.0, 1.0, 2.0, 3.0]), "times"),
            (lambda: stage_cuts(s, pts, [0.0, 0.0], [0.0] * 3, [0, 0], 0.3), "headings"),
            (lambda: stage_cuts(s, pts, [0.0] * 3, [0.0] * 3, [0, 0, 1], 0.3), "position"),
            (lambda: s.nearest("abc", [0.0]), "points"),
        ]
        for call, name in bad:
            with pytest.raises(ConfigError, match=name):
                call()
