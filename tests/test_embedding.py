"""What embedding the tracker in another loop needs: obstacles handed as arrays (or None)."""

from __future__ import annotations

import numpy as np
import pytest

import linmpc
from linmpc import Box, Circle, ConfigError, LTVTracker, ObstacleSet, Reference, exact_step

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

REF = Reference.from_path([[0, 0], [10, 0], [10, 8]], dt=0.1, start_heading=0.0)


def controls(obstacles_at, steps: int = 120) -> np.ndarray:
    """The inputs of a closed loop on the exact unicycle, with ``obstacles_at(t)`` each step."""
    tracker = LTVTracker(REF, horizon=20, arena=(-2, -2, 14, 12))
    state, out = np.zeros(3), []
    for k in range(steps):
        t = 0.1 * k
        u, _ = tracker.step(state, t, obstacles_at(t))
        out.append(u)
        state = exact_step(state, u, 0.1)
    return np.array(out)


def test_static_discs_as_an_array_give_the_controls_of_the_objects():
    rows = np.array([[5.0, 0.1, 0.8], [10.2, 4.0, 0.6]])
    objects = [Circle(*row) for row in rows]
    np.testing.assert_array_equal(controls(lambda t: rows), controls(lambda t: objects))
    still = np.hstack([rows, np.zeros((2, 2))])  # (n, 5) with no velocity: the same discs
    np.testing.assert_array_equal(controls(lambda t: still), controls(lambda t: objects))


def test_moving_discs_as_an_array_are_placed_at_the_steps_time():
    def objects(t: float) -> list[Circle]:
        return [Circle(3.0 + 0.3 * t, -2.0 + 0.25 * t, 0.5, (0.3, 0.25), t0=t)]

    def rows(t: float) -> np.ndarray:  # positions at t, as a sensor gives them
        return np.array([[3.0 + 0.3 * t, -2.0 + 0.25 * t, 0.5, 0.3, 0.25]])

    np.testing.assert_array_equal(controls(rows), controls(objects))


def test_boxes_as_grid_rows_give_the_controls_of_box_objects():
    rows = np.array([[4.5, 0.4, 5.5, 1.5], [9.0, 3.0, 9.6, 4.0]])
    objects = [Box(*row) for row in rows]
    np.testing.assert_array_equal(controls(lambda t: rows), controls(lambda t: objects))


def test_none_is_no_obstacle():
    np.testing.assert_array_equal(controls(lambda t: None, 40), controls(lambda t: (), 40))


def test_the_same_array_again_is_the_same_set():
    tracker = LTVTracker(REF)
    rows = np.array([[5.0, 0.1, 0.8]])
    first = tracker._feed(rows, 0.0)
    assert tracker._feed(rows.copy(), 0.1) is first  # static rows: the caches carry over
    moving = np.array([[5.0, 0.1, 0.8, 1.0, 0.0]])
    assert tracker._feed(moving, 0.1) is not tracker._feed(moving, 0.2)


@pytest.mark.parametrize(
    ("obstacles", "message"),
    [
        (np.zeros((2, 6)), r"got shape \(2, 6\)"),
        (np.array([[1.0, np.nan, 0.5]]), r"obstacles\[0, 1\] must be finite"),
        (np.array([["a", "b", "c"]]), "array of numbers"),
        (7, "got int"),
    ],
)
def test_a_bad_obstacle_array_is_a_clear_error(obstacles, message):
    with pytest.raises(ConfigError, match=message):
        LTVTracker(REF).step(np.zeros(3), 0.0, obstacles)


def test_an_obstacle_set_reads_arrays_by_their_columns():
    s = ObstacleSet.from_array(np.array([[1.0, 2.0, 0.5, 1.0, 0.0]]), t=2.0)
    (disc,) = s.circles
    assert disc.center_at(3.0) == (2.0, 2.0)
    assert ObstacleSet(np.array([[0.0, 0.0, 1.0, 1.0]])).boxes == (Box(0, 0, 1, 1),)
    assert len(ObstacleSet(np.zeros((0, 3)))) == 0


# A planning call without a scenario file -----------------------------------------------------
def test_plan_path_plans_the_scenario_a_file_would_give(tmp_path):
    import linmpc

    text = """
name = "plan_path"
[arena]
width = 10.0
height = 8.0
resolution = 0.1
[robot]
radius = 0.3
v_max = 1.0
[start]
x = 1.0
y = 1.0
theta = 0.0
[goal]
x = 9.0
y = 7.0
tolerance = 0.2
[[obstacles]]
x = 5.0
y = 4.0
radius = 1.0
[[rectangles]]
x0 = 2.0
y0 = 5.0
x1 = 3.0
y1 = 7.0
[mpc]
horizon = 15
energy_weight = 0.2
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    from_file = linmpc.plan(linmpc.load_scenario(path))
    given = linmpc.plan_path(
        (1.0, 1.0, 0.0),
        np.array([9.0, 7.0]),
        [Circle(5.0, 4.0, 1.0), Box(2.0, 5.0, 3.0, 7.0)],
        arena=(0.0, 0.0, 10.0, 8.0),
        resolution=0.1,
        robot_radius=0.3,
        v_max=np.float64(1.0),
        goal_tolerance=0.2,
        horizon=15,
        energy_weight=0.2,
    )
    np.testing.assert_array_equal(given.path, from_file.path)
    assert linmpc.make_tracker(given).config == linmpc.make_tracker(from_file).config
    a, b = linmpc.simulate(given), linmpc.simulate(from_file)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.reached_goal and a.collisions == 0


def test_plan_path_takes_an_offset_box_arrays_and_a_grid():
    import linmpc
    import planners

    far = linmpc.plan_path(
        (11, 11), (19, 17), np.array([[15.0, 14.0, 1.0]]), arena=(10, 10, 20, 18)
    )
    assert far.scenario.bounds == (10.0, 10.0, 20.0, 18.0)
    assert far.known == (Circle(15.0, 14.0, 1.0),)
    boxes = linmpc.plan_path((1, 1), (9, 7), [[4.0, 3.0, 6.0, 5.0]], arena=(0, 0, 10, 8))
    assert boxes.known == (Box(4.0, 3.0, 6.0, 5.0),)
    moving = linmpc.plan_path((1, 1), (9, 7), [Circle(5, 4, 0.5, (0.1, 0.0))], arena=(0, 0, 10, 8))
    assert moving.known == () and moving.surprises[0].velocity == (0.1, 0.0)
    grid = planners.OccupancyGrid.from_shapes(10, 8, 0.1, circles=[(5, 4, 1)])
    on_grid = linmpc.plan_path((1, 1, 0), (9, 7), arena=grid, robot_radius=0.3)
    assert on_grid.scenario.resolution == 0.1 and len(on_grid.known) > 0
    run = linmpc.simulate(on_grid)
    assert run.reached_goal and run.collisions == 0


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"horizn": 20}, "unknown setting 'horizn'; did you mean 'horizon'"),
        ({"radius": 0.3}, "did you mean 'robot_radius'"),
        ({"v_max": -1.0}, r"plan_path: robot\.v_max must be > 0, got -1"),
        ({"horizon": 0}, r"mpc\.horizon must be >= 1"),
        ({"solver": "opsq"}, "did you mean 'osqp'"),
        ({"arena": (0, 0, 10)}, r"arena must be \(xmin, ymin, xmax, ymax\)"),
    ],
)
def test_plan_path_refuses_bad_settings_as_a_file_would(settings, message):
    import linmpc

    kwargs = {"arena": (0, 0, 10, 8), **settings}
    with pytest.raises(linmpc.ScenarioError, match=message):
        linmpc.plan_path((1, 1), (9, 7), **kwargs)


def test_a_tracker_from_a_plan_reaches_at_the_plans_tolerance():
    import linmpc

    planned = linmpc.plan_path((1, 1), (9, 7), arena=(0, 0, 10, 8), goal_tolerance=0.2)
    tracker = linmpc.make_tracker(planned)
    end = tracker.reference.states[-1, :2]
    assert tracker.reached([end[0] - 0.15, end[1], 0.0])
    assert not tracker.reached([end[0] - 0.25, end[1], 0.0])
    assert tracker.reached([end[0] - 0.25, end[1], 0.0], tolerance=0.3)
    assert LTVTracker(REF).config.goal_tolerance == 0.5  # the default, without a plan


# Wheel speeds and a velocity-controlled base -------------------------------------------------
def test_wheel_speeds_against_the_rim_speeds_by_hand():
    import linmpc

    left, right = linmpc.wheel_speeds(1.0, 0.5, track_width=0.4, wheel_radius=0.1)
    assert (left, right) == pytest.approx(((1.0 - 0.1) / 0.1, (1.0 + 0.1) / 0.1))
    v, w = np.array([0.0, 1.0, -0.5]), np.array([1.0, 0.0, 0.3])
    back = linmpc.body_velocity(*linmpc.wheel_speeds(v, w, 0.4, 0.1), 0.4, 0.1)
    np.testing.assert_allclose(back, (v, w), atol=1e-12)
    turning_on_the_spot = linmpc.wheel_speeds(0.0, 1.0, 0.4, 0.1)
    assert turning_on_the_spot[0] == -turning_on_the_spot[1]
    with pytest.raises(ConfigError, match="track_width must be metres > 0"):
        linmpc.wheel_speeds(1.0, 0.0, 0.0, 0.1)


def test_the_velocity_command_is_the_speeds_the_model_reaches():
    from linmpc import DiffDrive, Unicycle

    np.testing.assert_array_equal(
        Unicycle().velocity_command(np.zeros(3), [0.7, -0.2], 0.1), [0.7, -0.2]
    )
    s = np.array([0.0, 0.0, 0.3, 0.5, 0.1])
    np.testing.assert_allclose(DiffDrive().velocity_command(s, [1.0, -0.5], 0.1), [0.6, 0.05])


# Scoring a run made elsewhere -----------------------------------------------------------------
def test_a_logged_run_scores_as_the_same_run_simulated():
    import linmpc

    planned = linmpc.plan(linmpc.load_scenario("corridor_surprise"))
    run = linmpc.simulate(planned)
    log = linmpc.from_log(
        planned,
        run.times,
        run.states,
        run.controls,
        records=run.records,
        samples=run.samples,
        sample_times=np.concatenate(
            [[0.0], (np.arange(len(run.controls))[:, None] * 0.1 + np.arange(1, 11) / 100).ravel()]
        ),
        controller=run.controller,
        solver=run.solver,
        horizon=run.horizon,
    )
    mine, theirs = log.result(), run.result()
    timing = {"step_time_ms", "solve_time_ms", "fill_time_ms", "plan_time_s", "load_time_s"}
    for key in set(mine) - timing:
        assert mine[key] == theirs[key], key


def test_a_logged_run_through_a_disc_counts_its_collisions():
    import linmpc

    planned = linmpc.plan_path((1, 4, 0), (9, 4), [Circle(5, 1, 1.0)], arena=(0, 0, 10, 8))
    t = np.arange(0.0, 8.01, 0.1)
    x = np.column_stack([1.0 + t, np.where((t > 3) & (t < 5), 1.0, 4.0), np.zeros_like(t)])
    u = np.column_stack([np.full(len(t) - 1, 1.0), np.zeros(len(t) - 1)])
    r = linmpc.from_log(planned, t, x, u).result()
    # By hand: the robot's 0.5 m disc at y = 1 overlaps the disc of radius 1 at (5, 1) where
    # |x - 5| < 1.5: the samples at t in (3, 5) with x = 1 + t in (3.5, 6.5).
    inside = ((t > 3) & (t < 5)) & (np.abs(1.0 + t - 5.0) < 1.5)
    assert r["collisions"] == int(inside.sum()) > 0
    assert r["min_clearance_m"] == pytest.approx(-1.5)
    assert not r["reached_goal"] and r["termination"] == "timeout"
    with pytest.raises(ConfigError, match=r"controls must have shape \(80 x 2\)"):
        linmpc.from_log(planned, t, x, u[:-1])


def test_plan_path_takes_a_goal_pose_as_simulators_give_it():
    """A goal (x, y, theta) is planned to (x, y) (it was refused); its heading must still be
    a finite number."""
    import linmpc

    pose = linmpc.plan_path((1, 1, 0), (8, 8, 1.57), [], arena=(0, 0, 10, 10))
    point = linmpc.plan_path((1, 1, 0), (8, 8), [], arena=(0, 0, 10, 10))
    assert pose.scenario.goal == point.scenario.goal == (8.0, 8.0)
    np.testing.assert_array_equal(pose.path, point.path)
    for goal in ((8, 8, float("nan")), (8, 8, "east")):
        with pytest.raises(linmpc.ScenarioError, match="goal's heading must be a finite number"):
            linmpc.plan_path((1, 1, 0), goal, [], arena=(0, 0, 10, 10))


def test_a_step_takes_a_list_of_arrays_of_several_kinds():
    """``step(s, t, [discs, boxes])``, a sensor's discs and a costmap's boxes, as the same
    obstacles given as objects (it was refused)."""
    ref = Reference.from_path([[0, 0], [10, 0]], dt=0.1, start_heading=0.0)
    discs = np.array([[3.0, 0.4, 0.3], [6.0, -0.5, 0.2]])
    boxes = np.array([[4.5, 0.6, 5.0, 1.2]])
    objects = [
        Circle(3.0, 0.4, 0.3),
        Circle(6.0, -0.5, 0.2),
        Circle(8.0, 1.0, 0.3, (0.0, -0.2), 0.0),
        Box(4.5, 0.6, 5.0, 1.2),
    ]
    as_list, as_objects = LTVTracker(ref), LTVTracker(ref)
    s = np.zeros(3)
    for k in range(30):
        moving = np.array([[8.0, 1.0 - 0.2 * 0.1 * k, 0.3, 0.0, -0.2]])  # where it is now
        u, rec = as_list.step(s, 0.1 * k, [discs, boxes, moving])
        v, _ = as_objects.step(s, 0.1 * k, objects)
        np.testing.assert_allclose(u, v, rtol=1e-9, atol=1e-12)  # the disc placed alike
        s = exact_step(s, u, 0.1)
    assert rec.status == "solved"
    with pytest.raises(ConfigError, match="got shape"):
        as_list.step(s, 3.0, [discs, np.zeros((2, 2))])


def test_a_log_with_jittered_times_and_column_states_is_scored_on_the_times_given():
    """A real robot's timestamps jitter by milliseconds (``step`` takes them): the log is
    scored, its tracking errors at the times given; its states may come as (3, 1) columns, as
    ``step`` takes one. Times that do not start at 0, or a period off by more than a quarter,
    are refused."""
    import linmpc

    planned = linmpc.plan_path((1, 4, 0), (9, 4), [], arena=(0, 0, 10, 8))
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 8.01, 0.1)
    jittered = t + np.r_[0.0, rng.uniform(-0.002, 0.002, len(t) - 1)]
    x = np.column_stack([1.0 + jittered, np.full(len(t), 4.0), np.zeros(len(t))])
    u = np.column_stack([np.full(len(t) - 1, 1.0), np.zeros(len(t) - 1)])
    exact = linmpc.from_log(planned, t, x, u).result()
    shaken = linmpc.from_log(planned, jittered, list(x[:, :, None]), u).result()
    assert shaken["energy"] == exact["energy"] and shaken["collisions"] == 0
    # The same positions, read at the times they were logged: the errors differ from the
    # exact clock's by the jitter's share of a 1 m/s reference (2 mm at most).
    assert shaken["tracking_rmse_m"] != exact["tracking_rmse_m"]
    assert abs(shaken["max_tracking_error_m"] - exact["max_tracking_error_m"]) <= 0.0025
    for times, words in ((t + 0.05, "start at 0"), (t * 1.3, "a period of 0.13")):
        with pytest.raises(ConfigError, match=words):
            linmpc.from_log(planned, times, x, u)


# Ctrl-C stops every controller ---------------------------------------------------------------
def test_an_interrupt_during_a_solve_is_raised_when_the_solve_ends():
    import os
    import signal

    from linmpc.control.nonlinear import _interrupt_after

    finished = []
    with pytest.raises(KeyboardInterrupt), _interrupt_after():
        os.kill(os.getpid(), signal.SIGINT)  # what CasADi would swallow
        finished.append(True)
    assert finished == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_stops_an_nmpc_run_with_exit_130(tmp_path):
    pytest.importorskip("casadi")
    import signal
    import subprocess
    import sys
    import time

    slow = tmp_path / "slow.toml"  # 40 m at 0.1 m/s: 400 s of robot time, over 10 s of solves
    slow.write_text(
        "[arena]\nwidth = 50.0\nheight = 10.0\n[start]\nx = 5.0\ny = 5.0\n"
        "[goal]\nx = 45.0\ny = 5.0\n[mpc]\nreference_speed = 0.1\n[sim]\nmax_time = 600.0\n"
    )
    out = tmp_path / "r.json"
    cmd = [sys.executable, "-m", "linmpc.cli", "run", str(slow), "--controller", "nmpc"]
    cmd += ["--no-plots", "--json", str(out)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    time.sleep(5.0)  # imports, the NLP's build, then into the run
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "linmpc: interrupted" in err and not out.exists()


def test_after_a_replan_moving_discs_are_placed_on_the_controllers_clock():
    """The Navigator hands the controller the time since the new reference began; a disc that
    moves must be where it really is at that moment, not where it was that long ago."""
    import linmpc
    from linmpc.control.controller import Wrapper
    from linmpc.scenarios.files import parse_scenario
    from linmpc.sim.navigator import Navigator

    data = {
        "arena": {"width": 20.0, "height": 10.0},
        "start": {"x": 1.0, "y": 5.0},
        "goal": {"x": 19.0, "y": 5.0},
        "surprises": [{"x": 8.0, "y": 5.0, "radius": 0.8, "appear_at": 2.0}],
        "navigation": {"replan": "always"},
    }
    planned = linmpc.plan(parse_scenario(data))
    crossing = Circle(12.0, 0.5, 0.4, (0.0, 0.3))  # the run's clock: at (12, 0.5) at t = 0
    given = []

    class Spy(Wrapper):
        def step(self, state, t, obstacles=()):
            given.append((t, obstacles))
            return self.inner.step(state, t, obstacles)

    nav = Navigator(planned, Spy(linmpc.make_tracker(planned)))
    state = np.array(planned.scenario.start)
    for k in range(80):
        t = 0.1 * k
        seen = [*planned.surprises, crossing] if t >= 2.0 else [crossing]
        u, _ = nav.step(state, t, seen)
        state = exact_step(state, u, 0.1)
        t_ctrl, obs = given[-1]
        (moving,) = [ob for ob in ObstacleSet(obs).circles if ob.velocity != (0.0, 0.0)]
        assert moving.center_at(t_ctrl) == pytest.approx(crossing.center_at(t))
    assert nav.replans >= 1 and given[-1][0] < 8.0 - 1.0  # the controller's clock restarted


def test_a_diffdrive_tracker_drives_a_velocity_controlled_base():
    """The DiffDrive model's accelerations become the speeds to command (velocity_command);
    on a base that holds each commanded (v, w) over the period (the exact unicycle), the
    robot reaches the goal round a disc without touching it."""
    import linmpc

    planned = linmpc.plan_path(
        (1.0, 4.0, 0.0),
        (11.0, 4.0),
        [Circle(6.0, 4.2, 0.8)],
        arena=(0, 0, 12, 8),
        model="diffdrive",
    )
    tracker = linmpc.make_tracker(planned)
    dt = planned.reference.dt
    state = tracker.model.initial_state(planned.scenario.start)
    clearance = np.inf
    for k in range(400):
        u, _ = tracker.step(state, k * dt, planned.known)
        command = tracker.model.velocity_command(state, u, dt)
        state = np.r_[exact_step(state[:3], command, dt), command]  # the base holds its command
        clearance = min(clearance, np.hypot(state[0] - 6.0, state[1] - 4.2) - 0.8 - 0.5)
        if tracker.reached(state) and tracker.at_rest(state, u):
            break
    assert tracker.reached(state) and clearance > 0.0


def test_messages_for_common_mistakes_name_the_fix():
    import linmpc

    with pytest.raises(
        ConfigError, match="unknown tracker option 'horizn'; did you mean 'horizon'"
    ):
        LTVTracker(REF, horizn=20)
    with pytest.raises(
        linmpc.SolverNotFound, match="unknown solver 'opsq'; did you mean 'osqp'"
    ) as err:
        LTVTracker(REF, solver="opsq")
    assert "install" not in str(err.value)
    with pytest.raises(ConfigError, match=r"points\[1\] must be finite, got \[1.0, nan\]"):
        Reference.from_path([[0.0, 0.0], [1.0, np.nan]], dt=0.1)


def test_a_controller_takes_a_plan_and_keeps_its_settings():
    """``LTVTracker(plan)`` and ``NMPC(plan)`` (DESIGN 11b): the plan's reference and the
    settings of its robot, arena, goal tolerance and [mpc] table, as make_tracker gives them;
    overrides on top; an explicit config wins; a bare reference keeps MPCConfig's defaults."""
    planned = linmpc.plan_path(
        (1.0, 1.0, 0.0), (8.0, 4.0), arena=(0, 0, 10, 6), robot_radius=0.3, v_max=1.0, horizon=12
    )
    tracker = LTVTracker(planned)
    made = linmpc.make_tracker(planned)
    assert tracker.config == made.config and tracker.reference is planned.reference
    assert tracker.config.robot_radius == 0.3 and tracker.config.v_max == 1.0
    assert tracker.config.horizon == 12 and tracker.config.arena == (0.0, 0.0, 10.0, 6.0)
    assert LTVTracker(planned, horizon=8).config.horizon == 8
    assert LTVTracker(planned, linmpc.MPCConfig()).config.v_max == 2.0  # given: it wins
    assert LTVTracker(planned.reference).config.v_max == 2.0  # a bare reference: the defaults
    u, record = tracker.step(planned.reference.states[0], 0.0)
    assert record.status == "solved" and abs(u[0]) <= 1.0
    with pytest.raises(ConfigError, match=r"Reference or a Plan.*make_tracker"):
        LTVTracker(planned.path)  # type: ignore[arg-type]


def test_the_nmpc_takes_a_plan_too():
    pytest.importorskip("casadi")
    from linmpc.control.nonlinear import NMPC

    planned = linmpc.plan_path((1.0, 1.0, 0.0), (8.0, 4.0), arena=(0, 0, 10, 6), v_max=1.0)
    assert NMPC(planned).config == linmpc.make_tracker(planned).config
