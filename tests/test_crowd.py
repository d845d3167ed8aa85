"""People who react (``linmpc.sim.crowd.SocialCrowd``, the social force model through
pysocialforce): they give way to a robot they see and walk into one they do not, the tracker
among them is never at fault, and importing the model leaves the caller's logging and folder as
they were."""

from __future__ import annotations

import importlib.util
import logging
import os

import numpy as np
import pytest

import linmpc
from linmpc.errors import ConfigError
from linmpc.sim.crowd import SocialCrowd

# Not importorskip: importing pysocialforce bare sets the root logger to DEBUG and opens
# file.log in the working folder; SocialCrowd imports it quietly.
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("pysocialforce") is None, reason="pysocialforce is not installed"
)


def _closest(sees: bool) -> float:
    """A person walking at a robot that stands still at the origin: how near they come."""
    crowd = SocialCrowd([[-5.0, 0.1]], [[5.0, 0.1]], sees_robot=sees)
    least = np.inf
    for _ in range(100):
        rows = crowd.step([0.0, 0.0])
        least = min(least, float(np.hypot(*rows[0, :2])))
    return least


def test_people_give_way_to_a_robot_they_see_and_walk_into_one_they_do_not():
    blind, seeing = _closest(False), _closest(True)
    assert blind < 0.15  # straight through where the robot stands
    assert seeing > blind + 0.2  # (the model's repulsion is soft: 0.37 m from a standing agent)


def test_the_tracker_among_a_reactive_crowd_is_never_at_fault(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    level = logging.getLogger().level
    rng = np.random.default_rng(0)
    xs, side = rng.uniform(3, 10, 8), rng.choice([-1, 1], 8)
    starts = np.column_stack([xs, side * rng.uniform(3, 6, 8)])
    goals = np.column_stack([xs + rng.uniform(-1, 1, 8), -side * 5.0])
    for sees in (True, False):
        crowd = SocialCrowd(starts, goals, sees_robot=sees)
        planned = linmpc.plan_path((0, 0, 0), (13, 0), arena=(-1, -7, 14, 7))
        tracker, recorder = linmpc.make_tracker(planned), linmpc.Recorder()
        state, rows = np.zeros(3), crowd.rows()
        for k in range(300):
            u, record = tracker.step(state, 0.1 * k, rows)
            recorder.add(0.1 * k, state, u, rows, record)
            after = linmpc.exact_step(state, u, 0.1)
            rows = crowd.step(after, (after[:2] - state[:2]) / 0.1)
            state = after
            if tracker.reached(state) and tracker.at_rest(state, u):
                break
        recorder.end(0.1 * (k + 1), state)
        result = recorder.score(planned).result()
        assert result["reached_goal"] and result["collisions_at_fault"] == 0, (sees, result)
    assert logging.getLogger().level == level and not os.listdir(tmp_path)  # no file.log


@pytest.mark.parametrize(
    ("starts", "goals", "options", "names"),
    [
        ([[0, 0]], [[1, 1], [2, 2]], {}, "one shape"),
        ([[0, np.nan]], [[1, 1]], {}, "finite"),
        ([[0, 0]], [[1, 1]], {"speed": 0}, "speed"),
        ([[0, 0]], [[1, 1]], {"dt": -0.1}, "dt"),
    ],
)
def test_a_crowd_that_is_no_crowd_is_refused(starts, goals, options, names):
    with pytest.raises(ConfigError, match=names):
        SocialCrowd(starts, goals, **options)
