"""The robot models end to end: from the scenario file through the tracker, the NMPC, the
simulation and the result JSON."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from linmpc import ConfigError, DiffDrive, LTVTracker, Reference, ScenarioError, Unicycle
from linmpc.cli import main
from linmpc.control.controller import Wrapper
from linmpc.scenarios.factory import make_tracker, mpc_config
from linmpc.scenarios.files import load_scenario, shipped_scenarios
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

SCENARIO = """
name = "dd"
[arena]
width = 20.0
height = 12.0
[robot]
{robot}
[start]
x = 2.0
y = 2.0
[goal]
x = 17.0
y = 9.0
[[obstacles]]
x = 9.0
y = 5.0
radius = 1.5
[sim]
max_time = 60.0
"""
DIFFDRIVE = 'model = "diffdrive"\nwheel_base = 0.6\nwheel_speed_max = 1.5\naccel_max = 0.8'


def scenario_file(tmp_path, robot):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(robot=robot))
    return path


def test_robot_model_and_its_parameters_come_from_the_scenario_file(tmp_path):
    sc = load_scenario(scenario_file(tmp_path, DIFFDRIVE))
    assert sc.model == DiffDrive(wheel_base=0.6, wheel_speed_max=1.5, accel_max=0.8)
    assert mpc_config(sc).model == sc.model
    assert load_scenario(scenario_file(tmp_path, "")).model == Unicycle()


@pytest.mark.parametrize(
    ("robot", "match"),
    [
        ('model = "tank"', r"robot.model 'tank' is unknown; allowed: diffdrive, unicycle"),
        ("model = 3", "robot.model must be a non-empty string"),
        ("wheel_base = 0.5", r"robot.wheel_base is not a parameter of model 'unicycle'"),
        ('model = "diffdrive"\naccel_max = -1.0', "robot.accel_max"),
        ('model = "diffdrive"\nwheel_base = "wide"', "robot.wheel_base"),
    ],
)
def test_a_bad_robot_table_is_a_clear_error(tmp_path, robot, match, capsys):
    path = scenario_file(tmp_path, robot)
    with pytest.raises(ScenarioError, match=match):
        load_scenario(path)
    assert main(["run", str(path), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "allowed" in err if "tank" in robot else err.startswith("linmpc: error:")


def test_cli_runs_the_diffdrive_robot_and_reports_its_speeds(tmp_path, capsys):
    out = tmp_path / "r.json"
    path = scenario_file(tmp_path, DIFFDRIVE)
    assert main(["run", str(path), "--json", str(out), "--no-plots"]) == 0
    capsys.readouterr()
    r = json.loads(out.read_text())
    assert r["reached_goal"] and r["collisions"] == 0 and r["limit_violation"] == 0.0
    assert len(r["final_state"]) == 3
    assert np.hypot(r["final_state"][0] - 17.0, r["final_state"][1] - 9.0) <= 0.5
    assert 0.5 < r["max_abs_v"] <= 2.0 and r["energy"] > 0


def test_diffdrive_plans_and_applies_inputs_within_the_wheel_and_acceleration_limits():
    model = DiffDrive(wheel_speed_max=1.2, accel_max=0.7, angular_accel_max=1.0)
    p = plan(dataclasses.replace(load_scenario("paper"), model=model))
    sim = simulate(p, make_tracker(p))
    assert sim.reached_goal and sim.collisions == 0
    peak = np.abs(sim.controls).max(axis=0)
    assert (peak <= [0.7 + 1e-12, 1.0 + 1e-12]).all() and (peak > [0.6, 0.9]).all()  # used
    assert np.abs(model.wheel_speeds(sim.states)).max() <= 1.2 + 1e-9
    solved = [rec for rec in sim.records if rec.status == "solved"]
    assert len(solved) > 0.8 * len(sim.records)
    for rec in solved:  # the hard rows hold in every solved plan, to the solver's tolerance
        assert np.abs(model.wheel_speeds(rec.states)).max() <= 1.2 + 5e-3
        assert (np.abs(rec.inputs) <= [0.7 + 5e-3, 1.0 + 5e-3]).all()


def test_diffdrive_runs_the_whole_suite_without_a_collision():
    for name in shipped_scenarios():
        p = plan(dataclasses.replace(load_scenario(name), model=DiffDrive()))
        sim = simulate(p, make_tracker(p))
        assert sim.reached_goal and sim.collisions == 0, name


def test_unicycle_rate_limits_hold_in_the_plan_and_in_what_is_applied():
    model = Unicycle(accel_max=0.5, angular_accel_max=0.8)
    ref = Reference.from_path([[0, 0], [4, 0], [4, 4]], 0.1, speed=1.0)
    tr = LTVTracker(ref, model=model)
    s, u_prev = np.zeros(3), np.zeros(2)
    for k in range(120):
        u, rec = tr.step(s, 0.1 * k)
        assert (np.abs(u - u_prev) <= [0.05 + 1e-12, 0.08 + 1e-12]).all()
        steps = np.diff(np.vstack([u_prev, rec.inputs]), axis=0)
        assert (np.abs(steps) <= [0.05 + 2e-3, 0.08 + 2e-3]).all()
        s, u_prev = model.plant_step(s, u, 0.1), u
    free = LTVTracker(ref)
    s, u_prev, jumps = np.zeros(3), np.zeros(2), []
    for k in range(120):
        u, _ = free.step(s, 0.1 * k)
        jumps.append(np.abs(u - u_prev).max())
        s, u_prev = Unicycle().plant_step(s, u, 0.1), u
    assert max(jumps) > 0.1  # without the limits the inputs do jump: the test can fail


def test_a_state_of_the_wrong_size_is_refused():
    ref = Reference.from_path([[0, 0], [4, 0]], 0.1)
    tr = LTVTracker(ref, model=DiffDrive())
    with pytest.raises(ConfigError, match=r"5 finite numbers \(x, y, theta, v, w\)"):
        tr.step([0.0, 0.0, 0.0], 0.0)


def test_nmpc_tracks_with_the_diffdrive_model_within_its_limits():
    pytest.importorskip("casadi")
    from linmpc.control.nonlinear import NMPC

    model = DiffDrive(wheel_speed_max=1.5)
    p = plan(dataclasses.replace(load_scenario("uturn"), model=model))
    sim = simulate(p, NMPC(p.reference, mpc_config(p.scenario)))
    assert sim.reached_goal and sim.collisions == 0 and sim.controller == "nmpc"
    assert np.abs(model.wheel_speeds(sim.states)).max() <= 1.5 + 1e-6


def test_follow_swaps_the_reference_and_the_sim_reports_a_controllers_stop():
    p = plan(load_scenario("uturn"))
    tr = make_tracker(p)
    tr.step(p.reference.states[0], 0.0)
    back = Reference.from_path(p.path[::-1], p.reference.dt)
    tr.follow(back)
    assert tr.reference is back
    with pytest.raises(ConfigError, match="differs from the controller's dt"):
        tr.follow(Reference.from_path(p.path, 0.05))

    class Quits(Wrapper):
        """A controller that gives up after ten steps, and says it planned once."""

        replans = 1
        termination = None

        def __init__(self, inner):
            super().__init__(inner)
            self.steps = 0

        def step(self, state, t, obstacles=()):
            self.steps += 1
            if self.steps == 10:
                self.termination = "stalled"
            return self.inner.step(state, t, obstacles)

    sim = simulate(p, Quits(make_tracker(p)))
    assert sim.termination == "stalled" and len(sim.records) == 10 and sim.replans == 1
    from linmpc.sim.metrics import result

    r = result(sim)
    assert r["termination"] == "stalled" and r["replans"] == 1 and not r["reached_goal"]


def test_reference_settings_come_from_the_mpc_table(tmp_path):
    path = scenario_file(tmp_path, "")
    text = path.read_text() + "[mpc]\nreference_accel = 0.2\nreference_speed = 0.7\n"
    path.write_text(text)
    p = plan(load_scenario(path))
    v = p.reference.inputs[:, 0]
    assert v.max() == pytest.approx(0.7, abs=1e-6)
    path.write_text(text.replace("reference_accel = 0.2", "reference_accel = 2.0"))
    brisk = plan(load_scenario(path)).reference
    # Starting and stopping at 0.2 m/s^2 takes 2 x 0.7 / 0.2 s instead of 2 x 0.7 / 2 s, less
    # the distance covered meanwhile at cruise speed: (7 - 0.7) / 2 s more in all.
    assert p.reference.duration - brisk.duration == pytest.approx((7.0 - 0.7) / 2, abs=0.3)
    path.write_text(text.replace("reference_accel = 0.2", "reference_accel = 0.0"))
    with pytest.raises(ScenarioError, match=r"mpc\.reference_accel must be > 0"):
        load_scenario(path)


def test_dt_is_held_by_the_reference():
    ref = Reference.from_path([[0, 0], [3, 0]], 0.05)
    tr = LTVTracker(ref)  # no dt given: the reference's
    assert tr.config.dt == 0.05 and tr.layout.dt == 0.05
    with pytest.raises(ConfigError, match="differs from the controller's dt"):
        LTVTracker(ref, dt=0.1)
    with pytest.raises(ConfigError, match="dt must be > 0"):
        LTVTracker(ref, dt=-0.1)
