"""Among people: ``collisions_at_fault``, of the colliding samples those at which the robot moved
towards the obstacle it touched, on runs made by hand (``linmpc.from_log``) whose answer is known
(driving into a wall is the robot's fault, standing still or driving away while something runs
into it is not); and the generated crowds of ``linmpc.scenarios.generate.random_crowd``."""

from __future__ import annotations

import numpy as np
import pytest

import linmpc
from linmpc import Box, Circle

ARENA = (0.0, 0.0, 20.0, 10.0)
DT = 0.1


def _log(xs: np.ndarray, obstacles: list[object]) -> dict[str, object]:
    """A straight run along y = 5 through the positions ``xs``, one a control period, scored
    against ``obstacles`` (which the plan does not know)."""
    planned = linmpc.plan_path((2.0, 5.0, 0.0), (18.0, 5.0), arena=ARENA, robot_radius=0.5)
    t = DT * np.arange(len(xs))
    states = np.column_stack([xs, np.full(len(xs), 5.0), np.zeros(len(xs))])
    controls = np.column_stack([np.diff(xs) / DT, np.zeros(len(xs) - 1)])
    return linmpc.from_log(planned, t, states, controls, obstacles=obstacles).result()


def test_driving_into_a_wall_is_the_robot_s_fault():
    xs = np.linspace(2.0, 8.0, 61)  # 1 m/s, into a box whose face is at x = 7
    res = _log(xs, [Box(7.0, 3.0, 9.0, 7.0)])
    assert res["collisions"] > 0 and res["collisions_at_fault"] == res["collisions"]


def test_standing_while_a_disc_walks_into_the_robot_is_not():
    xs = np.full(40, 8.0)  # at rest, a disc comes from x = 12 at 1 m/s
    res = _log(xs, [Circle(12.0, 5.0, 0.5, (-1.0, 0.0), 0.0)])
    assert res["collisions"] > 0 and res["collisions_at_fault"] == 0


def test_driving_away_from_something_faster_is_not():
    xs = 6.0 + 0.5 * DT * np.arange(40)  # 0.5 m/s ahead of a disc at 2 m/s from behind
    res = _log(xs, [Circle(3.0, 5.0, 0.5, (2.0, 0.0), 0.0)])
    assert res["collisions"] > 0 and res["collisions_at_fault"] == 0


@pytest.mark.parametrize("speed", [0.04, 0.3])
def test_creeping_towards_it_counts_above_the_rest_speed(speed):
    """A robot that moves towards the obstacle it overlaps at less than the rest speed (0.05
    m/s) is at rest; faster, it is at fault."""
    xs = 6.7 + speed * DT * np.arange(20)  # already overlapping a box whose face is at 7.0
    res = _log(xs, [Box(7.0, 3.0, 9.0, 7.0)])
    assert res["collisions"] == 20
    assert res["collisions_at_fault"] == (0 if speed < 0.05 else 19)  # the first: no motion yet


def test_a_generated_crowd_is_reproducible_valid_and_has_every_kind():
    """``random_crowd``: the same seed gives the same crowd; every crowd parses, keeps clear of
    the robot's start, and over many seeds has people crossing, coming at the robot, coming
    from behind faster than its top speed allows it to outrun, and standing."""
    from linmpc.scenarios.files import parse_scenario
    from linmpc.scenarios.generate import random_crowd

    a = random_crowd(np.random.default_rng(5))
    assert a == random_crowd(np.random.default_rng(5)) and a != random_crowd(
        np.random.default_rng(6)
    )
    kinds = set()
    for seed in range(30):
        data = random_crowd(np.random.default_rng(seed))
        sc = parse_scenario(data, source=f"crowd {seed}")
        assert 4 <= len(sc.surprises) <= 16
        start = np.array(sc.start[:2])
        for s in data["surprises"]:
            c, v = np.array([s["x"], s["y"]]), np.array(s["velocity"])
            assert np.hypot(*(c - start)) - s["radius"] >= sc.radius + 1.0
            if not v.any():
                kinds.add("standing")
            elif c[0] < start[0] and v[0] > sc.v_max:
                kinds.add("behind, faster than the robot")
            elif abs(v[0]) > abs(v[1]) and v[0] < 0:
                kinds.add("head on")
            elif abs(v[1]) > abs(v[0]):
                kinds.add("crossing")
    assert len(kinds) == 4, kinds
