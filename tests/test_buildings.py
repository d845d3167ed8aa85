"""A real SLAM map (``benchmarks/maps``, see its SOURCES.md): a surprise in a bookstore's aisle
that the planner passes beside is passed by the tracker too, replanning off (the way round once
wanted 0.2 m of room beyond the robot's inflation either side, took the gap for sealed, and the
robot timed out in front of the surprise, chattering)."""

from __future__ import annotations

import pytest
from buildings import MAPS, cases

from linmpc.experiments.tasks import Task

pytestmark = pytest.mark.slow  # left out of the quick subset (README)


def test_the_real_maps_are_in_the_project_with_their_licences():
    for name in ("aws_bookstore", "aws_small_house"):
        folder = MAPS / name
        assert {"map.yaml", "map.pgm", "LICENSE"} <= {p.name for p in folder.iterdir()}
        assert "Permission is hereby granted" in (folder / "LICENSE").read_text()
    assert "aws-robotics" in (MAPS / "SOURCES.md").read_text()


def test_a_surprise_in_an_aisle_that_the_robot_fits_past_is_passed():
    ((case),) = cases(1, 0, {"aws_bookstore": MAPS / "aws_bookstore" / "map.yaml"})
    assert case["place"] == "door" and not case["sealed"]  # a 0.76 m aisle, a 0.36 m disc
    task = Task("aisle", case["scenario"], "ltv:osqp", None, {"navigation.replan": "off"})
    res = task.run()[1]
    assert res["termination"] == "reached", res["termination"]
    assert res["collisions"] == 0 and res["limit_violation"] == 0.0
