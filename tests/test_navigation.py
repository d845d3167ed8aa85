"""The Navigator: sensing within a range, replanning round sealed gaps, giving up when nothing
is left, and passing everything through when it is off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from linmpc import Circle, LTVTracker, Reference, ScenarioError, exact_step
from linmpc.control.controller import Wrapper
from linmpc.scenarios.factory import make_tracker, mpc_config
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.scenarios.settings import NavigationSettings
from linmpc.sim.metrics import calmness, result, summary
from linmpc.sim.navigator import Navigator
from linmpc.sim.run import simulate

# A wall across the arena at x = 14..15 with a near gap (y 3.5..6.5) and a far one (14.5..17.5).
WALLS = """
name = "{name}"
[arena]
width = 30.0
height = 20.0
[start]
x = 2.0
y = 5.0
[goal]
x = 28.0
y = 5.0
[[rectangles]]
x0 = 14.0
y0 = 0.0
x1 = 15.0
y1 = 3.5
[[rectangles]]
x0 = 14.0
y0 = 6.5
x1 = 15.0
y1 = 14.5
[[rectangles]]
x0 = 14.0
y0 = 17.5
x1 = 15.0
y1 = 20.0
{extra}
[sim]
max_time = 90.0
"""
NEAR = "[[surprises]]\nx = 14.5\ny = 5.0\nradius = 1.4\nappear_at = {t}\n"
FAR = "[[surprises]]\nx = 14.5\ny = 16.0\nradius = 1.4\nappear_at = {t}\n"


def scenario(tmp_path, extra, name="walls"):
    path = tmp_path / f"{name}.toml"
    path.write_text(WALLS.format(name=name, extra=extra))
    return load_scenario(path)


def navigation(**kw):
    def toml(v):
        return repr(v) if isinstance(v, str) else str(v).lower() if isinstance(v, bool) else v

    return "[navigation]\n" + "\n".join(f"{k} = {toml(v)}" for k, v in kw.items())


def run(sc, **overrides):
    p = plan(sc)
    return p, simulate(p, make_tracker(p, **overrides))


def test_a_sealed_gap_parks_the_robot_without_replanning_and_not_with_it(tmp_path):
    _, parked = run(scenario(tmp_path, NEAR.format(t=0.0)))
    assert not parked.reached_goal and parked.termination == "timeout" and parked.replans == 0
    assert parked.states[-1, 0] < 14.0  # still in front of the wall
    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked"))
    _p, sim = run(sc)
    assert sim.reached_goal and sim.termination == "reached" and sim.collisions == 0
    assert sim.replans >= 1
    assert np.abs(sim.states[:, 1] - 16.0).min() < 1.0  # it went through the far gap
    r = result(sim)
    assert r["termination"] == "reached" and r["replans"] == sim.replans
    assert r["tracking_rmse_m"] < 0.5  # measured against the new reference, not the old


def test_a_gap_sealed_when_the_robot_is_close_is_replanned_from_where_it_is(tmp_path):
    sc = scenario(tmp_path, NEAR.format(t=8.0) + navigation(replan="blocked"))
    _p, sim = run(sc)
    assert sim.reached_goal and sim.collisions == 0 and sim.replans >= 1
    t_replan = sim.references[1][0]
    assert t_replan >= 8.0 - 1e-9
    # The new reference starts where the robot was, along its heading and at its speed, and
    # turns onto the new path on an arc: no jump in what it asks for.
    k = round(t_replan / 0.1)
    ref = sim.references[1][1]
    assert np.hypot(*(ref.states[0, :2] - sim.states[k, :2])) < 1e-6
    assert abs(ref.states[0, 2] - sim.states[k, 2]) < 1e-9
    assert ref.inputs[0, 0] == pytest.approx(sim.controls[k - 1, 0], abs=0.1)
    assert np.abs(np.diff(ref.inputs[:30, 0])).max() < 0.3
    assert (ref.inputs[:30, 0] > 0.3).all()  # no stop to turn on the spot


def test_a_gap_sealed_at_the_arena_edge(tmp_path):
    # The lowest wall segment ends short of the arena's edge: the near gap is at y 0..1.5.
    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked"))
    walls = list(sc.rectangles)
    walls[0] = dataclasses.replace(walls[0], y0=1.5, y1=3.5)
    edge_surprise = dataclasses.replace(sc.surprises[0], y=0.7, radius=1.0)
    sc = dataclasses.replace(sc, rectangles=tuple(walls), surprises=(*sc.surprises, edge_surprise))
    _p, sim = run(sc)
    assert sim.reached_goal and sim.collisions == 0 and sim.replans >= 1
    assert np.abs(sim.states[:, 1] - 16.0).min() < 1.0


def test_no_way_round_ends_unreachable_soon_after_the_block(tmp_path):
    extra = NEAR.format(t=5.0) + FAR.format(t=5.0) + navigation(replan="blocked")
    _, sim = run(scenario(tmp_path, extra))
    assert sim.termination == "unreachable" and not sim.reached_goal
    assert 5.0 <= sim.times[-1] <= 5.0 + 10.0
    assert result(sim)["termination"] == "unreachable"


def test_a_surprise_that_vanishes_again_is_forgotten_and_the_short_way_taken(tmp_path):
    sc = scenario(tmp_path, navigation(replan="always", sensor_range=8.0))
    p = plan(sc)
    nav = Navigator(p, make_tracker(p))
    plug = Circle(14.5, 5.0, 1.4)
    state, t = np.array([2.0, 5.0, 0.0]), 0.0
    for _ in range(600):
        seen = [*p.known, *([plug] if t < 9.0 else [])]
        u, _ = nav.step(state, t, seen)
        state = nav.model.plant_step(state, u, 0.1)
        t += 0.1
        if np.hypot(state[0] - 28.0, state[1] - 5.0) < 0.5:
            break
    assert np.hypot(state[0] - 28.0, state[1] - 5.0) < 0.5
    assert nav.replans >= 2  # once round it, once back when it had gone
    last = nav.paths[-1][1]
    assert np.abs(np.interp(14.5, last[:, 0], last[:, 1]) - 5.0) < 1.0  # the near gap again


def test_replanning_under_a_moving_obstacle(tmp_path):
    mover = "[[surprises]]\nx = 8.0\ny = 12.0\nradius = 0.6\nvelocity = [0.0, -0.8]\n"
    extra = NEAR.format(t=0.0) + mover + navigation(replan="blocked")
    _, sim = run(scenario(tmp_path, extra))
    assert sim.reached_goal and sim.collisions == 0 and sim.replans >= 1


def test_the_sensor_range_filters_what_the_controller_sees(tmp_path):
    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(sensor_range=3.0))
    p = plan(sc)
    seen_sets = []

    class Spy(Wrapper):
        def step(self, state, t, obstacles=()):
            seen_sets.append((np.array(state[:2]), obstacles))
            return self.inner.step(state, t, obstacles)

    simulate(p, Spy(make_tracker(p)), max_time=20.0)
    assert any(len(obs) == 0 for _, obs in seen_sets)  # far from everything at the start
    assert any(len(obs) > 0 for _, obs in seen_sets)
    for pos, obs in seen_sets:
        if len(obs):
            assert obs.clearance(pos[None], [0.0]).max() <= 3.0 + 1e-9


def test_with_navigation_off_the_navigator_passes_everything_through():
    p = plan(load_scenario("corridor_surprise"))
    direct, wrapped = make_tracker(p), make_tracker(p)
    nav = Navigator(p, wrapped, NavigationSettings())
    state = np.array(p.scenario.start)
    for k in range(100):
        obstacles = [*p.known, *p.surprises]
        u1, r1 = direct.step(state, 0.1 * k, obstacles)
        u2, r2 = nav.step(state, 0.1 * k, obstacles)
        np.testing.assert_array_equal(u1, u2)
        np.testing.assert_array_equal(r1.states, r2.states)
        state = direct.model.plant_step(state, u1, 0.1)


def test_the_nmpc_replans_round_a_sealed_gap(tmp_path):
    pytest.importorskip("casadi")
    from linmpc.control.nonlinear import NMPC

    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked"))
    p = plan(sc)
    sim = simulate(p, NMPC(p.reference, mpc_config(sc, horizon=15), boxes=True))
    assert sim.replans >= 1 and sim.collisions == 0
    assert np.abs(sim.states[:, 1] - 16.0).min() < 1.5  # it headed for the far gap


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ('replan = "sometimes"', r"navigation\.replan must be one of"),
        ("sensor_range = 0.0", r"navigation\.sensor_range must be > 0"),
        ("stall_time = -1.0", r"navigation\.stall_time must be > 0"),
        ("sensor_range = nan", r"navigation\.sensor_range must be finite"),
        ("range = 3.0", "unknown key navigation.range"),
    ],
)
def test_a_bad_navigation_table_is_a_clear_error(tmp_path, table, match):
    with pytest.raises(ScenarioError, match=match) as caught:
        scenario(tmp_path, "[navigation]\n" + table)
    message = str(caught.value)  # the file and the table's prefix once each
    assert message.count("navigation.") == 1 and message.count(".toml") == 1, message


def test_an_infinite_sensor_range_is_accepted(tmp_path):
    sc = scenario(tmp_path, '[navigation]\nsensor_range = inf\nreplan = "always"')
    assert sc.navigation.sensor_range == np.inf and sc.navigation.replan == "always"


def test_a_spliced_reference_starts_at_the_given_speed():
    ref = Reference.from_path([[0, 0], [10, 0]], 0.1, start_speed=0.8, start_heading=0.0)
    assert ref.inputs[0, 0] == pytest.approx(0.8 + 0.5 * 0.1 * 0.5, abs=0.03)
    rest = Reference.from_path([[0, 0], [10, 0]], 0.1)
    assert rest.inputs[0, 0] < 0.15 < 0.75 < ref.inputs[0, 0]
    tr = LTVTracker(rest)
    tr.follow(ref)
    assert tr.reference is ref


@pytest.mark.parametrize("name", ["crossing", "crossing_pair", "along_path"])
def test_moving_discs_are_passed_calmly_and_as_well_as_the_nmpc(name):
    pytest.importorskip("casadi")
    from linmpc.control.nonlinear import NMPC

    p = plan(load_scenario(name))
    ltv = simulate(p, make_tracker(p))
    nmpc = simulate(p, NMPC(p.reference, mpc_config(p.scenario)))
    backwards, flips = calmness(ltv)
    assert ltv.reached_goal and ltv.collisions == 0
    assert backwards == 0 and flips <= 2
    a, b = result(ltv), result(nmpc)
    assert (a["reversals"], a["w_sign_changes_max"]) == (backwards, flips)
    # The LTV's cuts are the edges of each disc's velocity obstacle, which the NMPC's distance
    # rows are not: it passes wider (crossing_pair: 3.8 against 2.4 cm RMSE, 2026-12-25).
    assert a["tracking_rmse_m"] <= 2.0 * b["tracking_rmse_m"], (a["tracking_rmse_m"], b)
    assert a["energy"] <= 1.1 * b["energy"]


def test_calmness_counts_reversing_and_turn_rate_flips_by_hand():
    from types import SimpleNamespace

    w = np.array([0.3, -0.3] * 5 + [0.0, 0.01, 0.2] + [0.2] * 20)  # 9 flips in the first second
    v = np.r_[np.full(10, 0.5), np.full(3, -0.2), np.full(20, 0.5)]
    run = SimpleNamespace(
        velocities=np.column_stack([v, w]),
        plan=SimpleNamespace(reference=SimpleNamespace(dt=0.1)),
    )
    assert calmness(run) == (3, 9)  # |w| of 0.0 and 0.01 is no turn, and counts no flip


def test_the_summary_warns_of_a_run_that_chatters(tmp_path):
    _, parked = run(scenario(tmp_path, NEAR.format(t=0.0)))
    calm = result(parked)
    assert calm["w_sign_changes_max"] < 3 and "chatters" not in summary(calm)
    shaky = dict(calm, w_sign_changes_max=9, reversals=12)
    assert "WARNING: the run chatters: 9 sign changes of w within one second" in summary(shaky)
    assert "12 steps backwards" in summary(shaky)


def test_a_run_says_what_its_replans_cost_and_the_periods_they_missed(tmp_path, monkeypatch):
    """replan_time_ms and missed_periods: a replan made to take 0.25 s (2.5 periods) is in
    both, and in the summary; the same run without replanning has neither."""
    import time

    import linmpc.sim.navigator

    _, parked = run(scenario(tmp_path, NEAR.format(t=0.0)))
    quiet = result(parked)
    assert quiet["replan_time_ms"] is None and "replan time" not in summary(quiet)
    # Periods missed, if the machine is loaded, are the steps' own: counted as for the replans.
    own = parked.loop_times_s[parked.loop_times_s > 0.1]
    assert quiet["missed_periods"] == int(sum(np.ceil(own / 0.1) - 1))
    real = linmpc.sim.navigator.make_plan

    def slow(*args, **kwargs):
        time.sleep(0.25)
        return real(*args, **kwargs)

    monkeypatch.setattr(linmpc.sim.navigator, "make_plan", slow)
    _p, sim = run(scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked")))
    r = result(sim)
    assert sim.replans >= 1 and len(sim.replan_times_s) == sim.replans
    assert 250.0 <= r["replan_time_ms"]["median"] <= r["replan_time_ms"]["max"]
    assert r["missed_periods"] >= 2 * sim.replans  # each replan's step ran past 0.1 and 0.2 s
    late = np.flatnonzero(sim.loop_times_s > 0.1)
    assert len(late) >= sim.replans
    assert r["missed_periods"] == int(sum(np.ceil(sim.loop_times_s[late] / 0.1) - 1))
    # The replans' steps ran late by the replan, not the QP: the loop's time beyond the step's.
    beyond = sim.loop_times_s - np.array([rec.step_time_s for rec in sim.records])
    assert int(np.sum(beyond >= 0.24)) >= sim.replans
    assert "control periods missed" in summary(r)


def _slowed(monkeypatch, seconds):
    """make_plan, as the Navigator calls it, made ``seconds`` slower."""
    import time

    import linmpc.sim.navigator

    real = linmpc.sim.navigator.make_plan

    def slow(*args, **kwargs):
        time.sleep(seconds)
        return real(*args, **kwargs)

    monkeypatch.setattr(linmpc.sim.navigator, "make_plan", slow)


def test_a_replan_beside_the_loop_misses_no_period_and_is_deterministic(tmp_path, monkeypatch):
    """In a simulation a replan beside the loop is adopted replan_delay after it starts,
    whatever it took: the same run with a 0.05 s and a 0.3 s planner, no period missed, and
    the replan's time reported."""
    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked", beside=True))
    runs = []
    for seconds in (0.05, 0.3):
        _slowed(monkeypatch, seconds)
        runs.append(run(sc)[1])
    fast, slow = runs
    assert np.array_equal(fast.states, slow.states) and np.array_equal(fast.controls, slow.controls)
    r = result(slow)
    assert slow.reached_goal and slow.collisions == 0 and slow.replans >= 1
    assert r["replan_time_ms"]["median"] >= 300.0
    # No 0.3 s replan inside a step: the loop's time is the step's, and what it missed is its own.
    beyond = slow.loop_times_s - np.array([rec.step_time_s for rec in slow.records])
    assert beyond.max() < 0.2
    (t_seen, _), (t_new, _) = slow.references[:2]
    assert t_new == pytest.approx(t_seen + sc.navigation.replan_delay)  # adopted on time
    inline = run(scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked")))[1]
    assert result(inline)["missed_periods"] >= 3  # the same 0.3 s inside the step


def test_a_real_loop_keeps_stepping_while_the_thread_plans(tmp_path, monkeypatch):
    """Outside a simulation the replan runs in a thread: the loop goes on stepping (the old
    path, the new wall a cut) while the planner is held, and the new path is taken at the
    first step after it is ready. The planner waits for the loop's tenth step, so a loop that
    waited for the planner would never get there."""
    import threading

    import linmpc.sim.navigator

    sc = scenario(tmp_path, NEAR.format(t=0.0) + navigation(replan="blocked", beside=True))
    p = plan(sc)
    nav = Navigator(p, make_tracker(p))
    release, real = threading.Event(), linmpc.sim.navigator.make_plan

    def held(*args, **kwargs):
        assert release.wait(30.0), "the loop stopped while the planner was held"
        return real(*args, **kwargs)

    monkeypatch.setattr(linmpc.sim.navigator, "make_plan", held)
    from linmpc.sim.loop import visible_obstacles

    s = np.array(p.scenario.start, dtype=float)
    obstacles = linmpc.ObstacleSet(visible_obstacles(p, 0.0))
    while_held = 0
    for k in range(400):
        u, _ = nav.step(s, 0.1 * k, obstacles)
        s = exact_step(s, u, 0.1)
        if nav.replans:
            break
        if nav._pending is not None:
            while_held += 1
            if while_held == 10:
                release.set()
        if release.is_set():
            nav._pending.future.result(timeout=30.0)  # ready: the next step takes it
    assert while_held >= 10 and nav.replans == 1
    assert nav.references[-1][0] >= 1.0 - 1e-9  # adopted after the ten steps it did not wait for


@pytest.mark.parametrize(
    ("table", "match"),
    [("beside = 1", "beside must be true or false"), ("replan_delay = -0.5", "replan_delay")],
)
def test_the_beside_settings_are_checked(tmp_path, table, match):
    with pytest.raises(ScenarioError, match=match):
        scenario(tmp_path, "[navigation]\n" + table)


def test_a_replan_inflates_only_what_is_new_and_plans_the_full_replans_path(monkeypatch):
    """The pipeline inflates a replan's grid from the last one (the map plus the obstacles
    seen since): the same inflated grid and path as a replan that inflates the whole map."""
    import linmpc.scenarios.planning as pipeline
    from linmpc.scenarios.files import load_scenario
    from planners.grid import OccupancyGrid

    sc = load_scenario("warehouse")
    first = plan(sc)  # the map, inflated in full and remembered
    mid = first.path[len(first.path) // 2]
    pose = first.reference.state_at(first.reference.duration / 3)
    here = dataclasses.replace(
        sc.with_known([Circle(float(mid[0]), float(mid[1]), 0.4)]),
        start=(float(pose[0]), float(pose[1]), float(pose[2])),
    )
    calls = []
    inflate_added = OccupancyGrid.inflate_added
    monkeypatch.setattr(
        OccupancyGrid, "inflate_added", lambda *a: calls.append(1) or inflate_added(*a)
    )
    step = plan(here, start_speed=0.5)
    assert calls  # the incremental way was taken
    pipeline._LAST_INFLATION.clear()
    full = plan(here, start_speed=0.5)
    assert len(calls) == 1  # and not for the full one
    np.testing.assert_array_equal(step.grid.occupied, full.grid.occupied)
    np.testing.assert_array_equal(step.path, full.path)
