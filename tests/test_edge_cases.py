"""Numerical edge cases: each must give finite inputs within the limits and sensible motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from linmpc import Box, Circle, LTVTracker, ObstacleSet, Reference, exact_step
from linmpc.constraints.cuts import stage_cuts
from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import parse_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

V_MAX, W_MAX = 1.0, 1.2


def drive(tracker, ref, start, steps, obstacles_at=lambda k: ()):
    s = np.array(start, dtype=float)
    log = []
    for k in range(steps):
        u, rec = tracker.step(s, k * ref.dt, obstacles_at(k))
        assert np.isfinite(u).all()
        assert abs(u[0]) <= V_MAX + 1e-12 and abs(u[1]) <= W_MAX + 1e-12
        log.append((s.copy(), u.copy(), rec))
        s = exact_step(s, u, ref.dt)
    return s, log


def tracker_for(ref, **kw):
    return LTVTracker(ref, horizon=15, v_max=V_MAX, w_max=W_MAX, robot_radius=0.3, **kw)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_heading_across_plus_minus_pi(side):
    # Westward, heading pi; the robot reports the same heading as -pi (plus a little noise on
    # the other side of the cut). It must not spin round to "fix" a 2 pi error.
    ref = Reference.from_path([[10.0, 0.0], [0.0, 0.0]], 0.1, speed=0.8, start_heading=math.pi)
    start = (10.0, 0.0, side * (math.pi - 1e-3))
    s, log = drive(tracker_for(ref), ref, start, int(ref.duration / 0.1) + 30)
    assert np.hypot(*(s[:2] - [0.0, 0.0])) < 0.15
    turned = sum(abs(u[1]) for _, u, _ in log) * 0.1
    assert turned < 0.5, f"the robot turned {turned:.2f} rad in all"


def test_reference_at_rest_at_the_goal_settles_and_re_approaches():
    ref = Reference.from_path([[0.0, 0.0], [5.0, 0.0]], 0.1, speed=0.8, start_heading=0.0)
    steps = int(ref.duration / 0.1) + 80
    # On track: it stops at the goal and stays there, with zero input at rest.
    s, log = drive(tracker_for(ref), ref, (0.0, 0.0, 0.0), steps)
    assert np.hypot(*(s[:2] - [5.0, 0.0])) < 0.05
    assert np.abs(log[-1][1]).max() < 1e-3
    # Pushed sideways at the very end, facing along the path: the reference is at rest, and a
    # controller linearised around standing still cannot move sideways. The re-approach does.
    late = ref.duration + 0.5
    pushed = (5.0, 0.6, 0.0)
    for reapproach, reaches in ((0.1, True), (math.inf, False)):
        tracker = tracker_for(ref, goal_reapproach=reapproach)
        s = np.array(pushed)
        for k in range(200):
            u, _ = tracker.step(s, late + 0.1 * k, ())
            assert np.isfinite(u).all() and abs(u[0]) <= V_MAX + 1e-12
            s = exact_step(s, u, 0.1)
        assert (np.hypot(*(s[:2] - [5.0, 0.0])) < 0.15) == reaches, (reapproach, s)


def test_linearisation_point_exactly_at_an_obstacle_centre():
    ref = Reference.from_path([[0.0, 0.0], [8.0, 0.0]], 0.1, speed=0.8, start_heading=0.0)
    # Every sample of the reference near x = 4 passes through this disc's centre exactly.
    centre = ref.states[np.argmin(np.abs(ref.states[:, 0] - 4.0)), :2]
    disc = Circle(float(centre[0]), float(centre[1]), 0.5)
    normal, offset, _clearance = stage_cuts(
        ObstacleSet([disc]), [centre], [0.0], [0.0], [0.0, 0.0], 0.33
    )
    assert np.isfinite(normal).all() and np.isfinite(offset).all()
    assert np.linalg.norm(normal[0, 0]) == pytest.approx(1.0)
    for linearize in ("reference", "previous"):
        s, log = drive(
            tracker_for(ref, linearize=linearize),
            ref,
            (0.0, 0.0, 0.0),
            int(ref.duration / 0.1) + 40,
            lambda k: [disc],
        )
        gaps = [np.hypot(*(st[:2] - centre)) for st, _, _ in log]
        assert min(gaps) > 0.5 + 0.3 - 0.02, linearize  # it went round, not through
        assert s[0] > 7.0


def test_obstacle_overlapping_the_start():
    # The tracker, embedded, is told the robot is already inside a disc: it must stay finite
    # and within limits, and get out.
    ref = Reference.from_path([[0.0, 0.0], [6.0, 0.0]], 0.1, speed=0.8, start_heading=0.0)
    disc = Circle(0.2, 0.1, 0.6)
    s, _log = drive(tracker_for(ref), ref, (0.0, 0.0, 0.0), 120, lambda k: [disc])
    clear = ObstacleSet([disc]).clearance([s[:2]], [0.0])[0, 0]
    assert clear > 0.3
    # A scenario file that starts inside a known obstacle is refused, naming it.
    from linmpc.errors import ScenarioError

    data = {
        "arena": {"width": 10.0, "height": 10.0},
        "start": {"x": 2.0, "y": 2.0},
        "goal": {"x": 8.0, "y": 8.0},
        "obstacles": [{"x": 2.3, "y": 2.0, "radius": 0.5}],
    }
    with pytest.raises(ScenarioError, match=r"start .* inside obstacles\[0\]"):
        parse_scenario(data)


def test_surprise_inside_the_robot_footprint():
    data = {
        "arena": {"width": 12.0, "height": 8.0, "resolution": 0.2},
        "robot": {"radius": 0.3, "v_max": V_MAX, "w_max": W_MAX},
        "start": {"x": 1.0, "y": 4.0, "theta": 0.0},
        "goal": {"x": 11.0, "y": 4.0, "tolerance": 0.3},
        # Appears at t = 3 s right where the robot is then (on_path 0.2 of 10 m, 0.8 m/s).
        "surprises": [{"x": 3.1, "y": 4.0, "radius": 0.4, "appear_at": 3.0}],
        "mpc": {"horizon": 15, "reference_speed": 0.8},
        "sim": {"max_time": 40.0},
    }
    p = plan(parse_scenario(data))
    run = simulate(p, make_tracker(p))
    u = run.controls
    assert np.isfinite(u).all() and np.abs(u[:, 0]).max() <= V_MAX + 1e-12
    assert np.abs(u[:, 1]).max() <= W_MAX + 1e-12
    assert run.collisions > 0  # it was inside the surprise when it appeared: counted, not hidden
    assert run.reached_goal  # and it got out and went on


def test_obstacles_appearing_and_vanishing_between_steps():
    ref = Reference.from_path([[0.0, 0.0], [10.0, 0.0]], 0.1, speed=0.8, start_heading=0.0)
    disc, box = Circle(5.0, 0.1, 0.5), Box(7.0, -1.5, 7.6, -0.4)
    rng = np.random.default_rng(3)
    patterns = [(), (disc,), (box,), (disc, box), [], ObstacleSet([disc])]

    def flicker(k):
        return patterns[int(rng.integers(len(patterns)))]

    s, log = drive(tracker_for(ref), ref, (0.0, 0.0, 0.0), int(ref.duration / 0.1) + 40, flicker)
    # A hard stage-1 cut that comes and goes from one step to the next can take OSQP past its
    # iteration cap once in a while (1 of 166 steps here); the fallback serves such a step.
    failed = [rec for _, _, rec in log if rec.status not in ("solved", "inaccurate")]
    assert len(failed) <= 0.01 * len(log)
    assert all(rec.fallback is not None for rec in failed)
    assert s[0] > 9.0


def test_collision_check_counts_each_obstacle_from_when_it_appears():
    """The collision check's columns follow the obstacle set's order (discs, then boxes).

    The robot drives through the spot of a surprise that appears only after it has passed, and
    past a box wall: no collision may be counted, and the known clearance is the wall's.
    """
    data = {
        "arena": {"width": 12.0, "height": 4.0, "resolution": 0.1},
        "robot": {"radius": 0.3, "v_max": V_MAX, "w_max": W_MAX},
        "start": {"x": 1.0, "y": 1.0, "theta": 0.0},
        "goal": {"x": 11.0, "y": 1.0, "tolerance": 0.3},
        "rectangles": [{"x0": 0.0, "y0": 1.8, "x1": 12.0, "y1": 2.2}],
        "surprises": [{"x": 5.0, "y": 1.0, "radius": 0.3, "appear_at": 100.0}],
        "mpc": {"horizon": 12, "reference_speed": 0.8},
        "sim": {"max_time": 40.0},
    }
    p = plan(parse_scenario(data))
    run = simulate(p, make_tracker(p))
    assert run.reached_goal
    assert run.collisions == 0
    # The wall is 0.8 m above the path: about 0.5 m of clearance, counted as known.
    pts = run.samples[:, :2]
    wall = ObstacleSet(p.known).clearance(pts, np.zeros(len(pts))).min() - 0.3
    assert run.min_known_clearance_m == pytest.approx(wall)
    assert 0.3 < run.min_known_clearance_m < 0.6
