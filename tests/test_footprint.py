"""A robot that is not a disc: ``[robot] footprint`` and ``MPCConfig.footprint``, kept as vertices,
the robot held to the footprint's circumscribed disc about its reference point (closed form),
and every bad footprint refused naming the field."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import linmpc
from linmpc.control.footprint import circumscribed_radius, footprint_of
from linmpc.errors import ConfigError, ScenarioError, ScenarioWarning


def test_a_rectangle_is_its_four_corners_and_its_disc_reaches_the_farthest():
    outline = footprint_of({"length": 0.99, "width": 0.67, "offset": 0.2})
    want = [(-0.295, -0.335), (0.695, -0.335), (0.695, 0.335), (-0.295, 0.335)]
    np.testing.assert_allclose(outline, want, atol=1e-15)
    assert circumscribed_radius(outline) == pytest.approx(math.hypot(0.695, 0.335))
    square = footprint_of([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])  # clockwise given
    assert circumscribed_radius(square) == pytest.approx(math.sqrt(0.5))


def test_a_footprint_sets_the_trackers_disc_everywhere():
    config = linmpc.MPCConfig(footprint={"length": 0.99, "width": 0.67}, robot_radius=0.1)
    assert config.robot_radius == pytest.approx(math.hypot(0.495, 0.335))
    planned = linmpc.plan_path(
        (1, 2, 0), (9, 2), arena=(0, 0, 10, 6), footprint={"length": 0.99, "width": 0.67}
    )
    assert planned.scenario.radius == pytest.approx(config.robot_radius)
    tracker = linmpc.make_tracker(planned)
    assert tracker.config.footprint == config.footprint
    run = linmpc.simulate(planned)
    assert run.reached_goal and run.collisions == 0


def test_a_scenario_with_a_radius_and_a_footprint_says_which_counts(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(
        "[arena]\nwidth = 10\nheight = 6\n[start]\nx = 1\ny = 2\n[goal]\nx = 9\ny = 2\n"
        "[robot]\nradius = 0.3\nfootprint = { length = 1.0, width = 0.6 }\n"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sc = linmpc.load_scenario(path)
    assert any(issubclass(w.category, ScenarioWarning) for w in caught)
    assert sc.radius == pytest.approx(math.hypot(0.5, 0.3))


@pytest.mark.parametrize(
    "bad",
    [
        {"length": 1.0},
        {"length": -1.0, "width": 0.5},
        {"length": 1.0, "width": float("nan")},
        {"length": 1.0, "width": 0.5, "height": 2.0},
        [[0.0, 0.0], [1.0, 0.0]],
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.9, 0.1]],  # reflex
        "square",
        3.0,
    ],
)
def test_a_bad_footprint_is_refused_naming_the_field(bad):
    with pytest.raises(ConfigError, match="footprint"):
        linmpc.MPCConfig(footprint=bad)
    with pytest.raises(ScenarioError, match=r"robot\.footprint"):
        linmpc.plan_path((1, 2, 0), (9, 2), arena=(0, 0, 10, 6), footprint=bad)


def test_the_disc_holds_the_footprint_at_every_heading():
    outline = np.array(footprint_of({"length": 0.99, "width": 0.67, "offset": 0.1}))
    r = circumscribed_radius(tuple(map(tuple, outline)))
    for theta in np.linspace(-np.pi, np.pi, 37):
        c, s = np.cos(theta), np.sin(theta)
        corners = outline @ np.array([[c, s], [-s, c]])
        assert np.hypot(*corners.T).max() <= r + 1e-12
