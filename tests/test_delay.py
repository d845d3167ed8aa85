"""A drive that applies its commands late (``input_delay``): the commands in flight and the state
they take the robot to, against the unicycle's closed form; the tracker that predicts across
the delay, on a plant delayed as much, against the same tracker with no delay at all; the
settings' bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

import linmpc
from linmpc.control.delay import Commands
from linmpc.errors import ConfigError, ScenarioError
from linmpc.sim.loop import closed_loop


def test_the_commands_in_flight_drive_the_robot_as_the_closed_form_says():
    drive = Commands(linmpc.Unicycle(), 0.15)
    drive.send(0.0, np.array([1.0, 0.0]))  # in effect from 0.15 s
    drive.send(0.1, np.array([1.0, 0.5]))  # from 0.25 s
    assert drive.in_effect(0.1).tolist() == [0.0, 0.0]  # at rest before the first
    assert drive.in_effect(0.2).tolist() == [1.0, 0.0]
    end = drive.ahead(np.zeros(3), 0.1, 0.35)
    # 0.1-0.15 s at rest; 0.15-0.25 s straight, 0.1 m; 0.25-0.35 s on an arc of radius 2 m
    arc = 0.05
    want = [0.1 + 2.0 * math.sin(arc), 2.0 * (1 - math.cos(arc)), arc]
    np.testing.assert_allclose(end, want, atol=1e-12)


def test_commands_made_unable_to_take_effect_again_are_dropped():
    drive = Commands(linmpc.Unicycle(), 0.1)
    for k in range(100):
        drive.send(0.1 * k, np.array([0.1 * k, 0.0]))
    assert len(drive._sent) <= 3
    assert drive.in_effect(9.9 + 0.1).tolist() == pytest.approx([9.9, 0.0])


@pytest.mark.parametrize("delay", [0.1, 0.3])
def test_a_tracker_that_knows_the_delay_tracks_as_if_there_were_none(delay: float):
    """On the exact plant a delay of whole periods is predicted exactly: the compensated run
    tracks within 2 % of the undelayed one, where the raw tracker is worse."""
    planned = linmpc.plan(linmpc.load_scenario("uturn"))
    none = linmpc.simulate(planned).result()
    raw = closed_loop(planned, linmpc.make_tracker(planned), input_delay=delay).result()
    tracker = linmpc.make_tracker(planned, input_delay=delay)
    known = closed_loop(planned, tracker, input_delay=delay).result()
    assert known["reached_goal"] and known["collisions"] == 0
    assert known["tracking_rmse_m"] <= 1.02 * none["tracking_rmse_m"]
    assert raw["tracking_rmse_m"] > 1.5 * none["tracking_rmse_m"]


def test_a_scenario_s_input_delay_delays_its_drive_and_its_tracker_predicts_across_it(tmp_path):
    path = tmp_path / "d.toml"
    base = "[arena]\nwidth = 10\nheight = 6\n[start]\nx = 1\ny = 1\n[goal]\nx = 9\ny = 5\n"
    path.write_text(base + "[robot]\ninput_delay = 0.2\n")
    sc = linmpc.load_scenario(path)
    planned = linmpc.plan(sc)
    assert sc.input_delay == 0.2 and linmpc.make_tracker(planned).config.input_delay == 0.2
    assert linmpc.simulate(planned).reached_goal
    path.write_text(base + "[robot]\ninput_delay = 2.0\n")
    with pytest.raises(ScenarioError, match=r"robot\.input_delay must be at most 1"):
        linmpc.load_scenario(path)


@pytest.mark.parametrize("bad", [-0.1, math.inf, math.nan, 1.5, "0.1", True])
def test_an_input_delay_that_is_no_time_in_range_is_refused(bad):
    with pytest.raises(ConfigError, match="input_delay"):
        linmpc.MPCConfig(input_delay=bad)
