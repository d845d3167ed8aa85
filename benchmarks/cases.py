"""The benchmarks' hard cases, which the tests run too: the sealed-gap scenarios
(:func:`sealed_gap`) and the safety benchmark's hard cases (:func:`hard_cases`), each a plain
mapping in the scenario file's layout (see docs/scenario-format.md), read as a file would be
(:func:`linmpc.scenarios.files.parse_scenario`)."""

from __future__ import annotations

import math
from typing import Any

SEALED_GAPS = ("near", "late", "edge", "disc", "pocket", "moving", "none")
"""The sealed-gap scenarios of :func:`sealed_gap`; all but "none" have a way round."""


def sealed_gap(variant: str, *, replan: str = "blocked") -> dict[str, Any]:
    """A scenario in which a surprise seals the gap the planned path goes through.

    A wall across a 30 m x 20 m arena has a near gap on the straight line from start to goal and
    a far one; the surprise (a static disc of radius 1.4 m) fills the near gap. Variants:

    * "near": the surprise is there from the start;
    * "late": it appears when the robot is about 5 m from the wall;
    * "edge": the near gap is at the arena's edge;
    * "disc": the near gap lies between the wall and a large disc;
    * "pocket": the start is in a pocket open towards the wall, and the surprise appears as the
      robot drives out of it;
    * "moving": as "near", with a disc crossing the way round;
    * "none": both gaps are sealed: no way round.

    Parameters
    ----------
    variant : str
        One of :data:`SEALED_GAPS`.
    replan : str
        The ``[navigation] replan`` setting.
    """
    if variant not in SEALED_GAPS:
        raise ValueError(f"variant must be one of {SEALED_GAPS}, got {variant!r}")

    def plug(x: float, y: float, t: float = 0.0, r: float = 1.4) -> dict[str, Any]:
        return {"x": x, "y": y, "radius": r, "appear_at": t}

    near_y = 1.5 if variant == "edge" else 5.0
    walls = [_box(14.0, 6.5, 15.0, 14.5), _box(14.0, 17.5, 15.0, 20.0)]
    walls.append(_box(14.0, 3.0, 15.0, 6.5) if variant == "edge" else _box(14.0, 0.0, 15.0, 3.5))
    obstacles: list[dict[str, float]] = []
    surprises = [plug(14.5, near_y, 8.0 if variant == "late" else 0.0)]
    start = {"x": 2.0, "y": near_y, "theta": 0.0}
    if variant == "disc":
        walls[-1] = _box(14.0, 0.0, 15.0, 1.5)
        obstacles.append({"x": 14.5, "y": 3.0, "radius": 1.5})
        surprises = [plug(14.5, 5.5, r=1.0)]
        start["y"] = 5.5
    if variant == "pocket":
        walls += [_box(4.0, 2.0, 12.0, 2.5), _box(4.0, 7.5, 12.0, 8.0), _box(3.5, 2.0, 4.0, 8.0)]
        start = {"x": 5.0, "y": 5.0, "theta": 0.0}
        surprises = [plug(14.5, 5.0, 4.0)]
    if variant == "moving":
        surprises.append({"x": 11.0, "y": 18.0, "radius": 0.6, "velocity": [0.0, -0.6]})
    if variant == "none":
        surprises.append(plug(14.5, 16.0))
    return {
        "name": f"sealed_{variant}",
        "arena": {"width": 30.0, "height": 20.0, "resolution": 0.25},
        "start": start,
        "goal": {"x": 28.0, "y": start["y"] if variant != "pocket" else near_y},
        "obstacles": obstacles,
        "rectangles": walls,
        "surprises": surprises,
        "navigation": {"replan": replan},
        "sim": {"max_time": 90.0},
    }


HARD_KINDS = ("gap", "head_on", "crossing", "bend", "blocked", "on_robot")
"""The kinds of :func:`hard_cases`."""


def hard_cases() -> dict[str, dict[str, Any]]:
    """Scenarios off the point the controllers were tuned at, by name, for the safety benchmark
    and the regression tests (see :doc:`/benchmarks/safety`): six kinds (:data:`HARD_KINDS`),
    each name starting with its kind.

    * ``gap_*``: a gap a little wider than the robot, beside the arena's edge, between boxes,
      between discs or between polygons;
    * ``head_on_*``: a disc driving down the path at the robot;
    * ``crossing_*``: discs crossing the path at an angle;
    * ``bend_*``: polygons and discs close to a bend of the path;
    * ``blocked_*``: a surprise seals the way (the sealed gaps of :func:`sealed_gap`, "none"
      with no way round);
    * ``on_robot_*``: a surprise appears where the robot stands.

    Returns
    -------
    dict
        Name -> scenario mapping for :func:`linmpc.scenarios.files.parse_scenario`. The
        ``[navigation] replan`` setting is ``"blocked"``; a benchmark overrides it.
    """
    cases: dict[str, dict[str, Any]] = {}

    def add(
        name: str,
        width: float,
        height: float,
        start: tuple[float, float, float],
        goal: tuple[float, float],
        **tables: Any,
    ) -> None:
        cases[name] = {
            "name": name,
            "arena": {"width": width, "height": height, "resolution": 0.1},
            "start": {"x": start[0], "y": start[1], "theta": start[2]},
            "goal": {"x": goal[0], "y": goal[1]},
            "navigation": {"replan": "blocked"},
            "sim": {"max_time": 80.0},
            **tables,
        }

    # Tight gaps, for the default robot of 1.0 m across.
    for width in (1.8, 2.0):
        tag = f"{round(width * 10):d}"
        add(
            f"gap_edge_{tag}",
            20.0,
            10.0,
            (2.0, 2.0, 0.0),
            (18.0, 2.0),
            rectangles=[_box(9.0, width, 11.0, 10.0)],
        )
        add(
            f"gap_boxes_{tag}",
            20.0,
            12.0,
            (2.0, 3.0, 0.0),
            (18.0, 9.0),
            rectangles=[
                _box(9.0, 0.0, 10.0, 6.0 - width / 2),
                _box(9.0, 6.0 + width / 2, 10.0, 12.0),
            ],
        )
    add(
        "gap_discs",
        20.0,
        12.0,
        (2.0, 6.0, 0.0),
        (18.0, 6.0),
        obstacles=[{"x": 10.0, "y": 3.1, "radius": 2.0}, {"x": 10.0, "y": 8.9, "radius": 2.0}],
    )
    add(
        "gap_polygons",
        20.0,
        12.0,
        (2.0, 4.0, 0.0),
        (18.0, 8.0),
        polygons=[
            {"points": [[8.0, 0.0], [12.0, 0.0], [10.0, 5.1]]},
            {"points": [[8.0, 12.0], [10.0, 7.0], [12.0, 12.0]]},
        ],
    )
    # Discs driving at the robot, down the path.
    for speed in (0.5, 1.0):
        tag = f"{round(speed * 10):d}"
        add(
            f"head_on_{tag}",
            30.0,
            12.0,
            (2.0, 6.0, 0.0),
            (28.0, 6.0),
            surprises=[{"x": 26.0, "y": 6.0, "radius": 0.8, "velocity": [-speed, 0.0]}],
        )
    add(
        "head_on_offset",
        30.0,
        12.0,
        (2.0, 6.0, 0.0),
        (28.0, 6.0),
        surprises=[{"x": 26.0, "y": 6.4, "radius": 0.6, "velocity": [-0.8, 0.0]}],
    )
    # Discs crossing the path.
    for angle in (45, 90, 135):
        a = math.radians(angle)
        speed = 0.8
        # The crossing point is 14 m along the path; the disc gets there when the robot does.
        t_meet = 12.0
        vx, vy = speed * math.cos(a), speed * math.sin(a)
        add(
            f"crossing_{angle}",
            30.0,
            20.0,
            (2.0, 10.0, 0.0),
            (28.0, 10.0),
            surprises=[
                {
                    "x": 16.0 - vx * t_meet,
                    "y": 10.0 - vy * t_meet,
                    "radius": 0.8,
                    "velocity": [vx, vy],
                }
            ],
        )
    add(
        "crossing_two",
        30.0,
        20.0,
        (2.0, 10.0, 0.0),
        (28.0, 10.0),
        surprises=[
            {"x": 12.0, "y": 2.0, "radius": 0.7, "velocity": [0.0, 0.8]},
            {"x": 18.0, "y": 18.0, "radius": 0.7, "velocity": [0.0, -0.8]},
        ],
    )
    # Obstacles close to a bend of the path.
    add(
        "bend_triangle_disc",
        20.0,
        20.0,
        (2.0, 2.0, 0.0),
        (16.0, 18.0),
        polygons=[{"points": [[11.0, 0.0], [17.0, 0.0], [17.0, 6.0]]}],
        obstacles=[{"x": 12.5, "y": 6.0, "radius": 1.0}],
        rectangles=[_box(0.0, 5.0, 10.0, 6.0)],
    )
    add(
        "bend_l_wall",
        20.0,
        20.0,
        (2.0, 2.0, 0.0),
        (18.0, 18.0),
        rectangles=[_box(0.0, 4.0, 14.0, 5.0), _box(16.0, 0.0, 20.0, 14.0)],
        obstacles=[{"x": 15.0, "y": 7.0, "radius": 0.5}],
    )
    add(
        "bend_polygons",
        20.0,
        20.0,
        (2.0, 10.0, 0.0),
        (10.0, 18.0),
        polygons=[
            {"points": [[6.0, 11.5], [9.0, 11.5], [9.0, 14.0]]},
            {"points": [[11.0, 8.0], [13.0, 12.0], [11.0, 14.0]]},
        ],
    )
    add(
        "bend_zigzag",
        24.0,
        14.0,
        (2.0, 2.0, 0.0),
        (22.0, 12.0),
        rectangles=[
            _box(6.0, 0.0, 7.0, 9.5),
            _box(12.0, 4.5, 13.0, 14.0),
            _box(18.0, 0.0, 19.0, 9.5),
        ],
    )
    # A surprise seals the way.
    for variant in ("near", "late", "edge", "disc", "none"):
        scenario = sealed_gap(variant)
        scenario["name"] = f"blocked_{variant}"
        cases[scenario["name"]] = scenario
    # A surprise appears where the robot stands.
    add(
        "on_robot_open",
        20.0,
        12.0,
        (2.0, 6.0, 0.0),
        (18.0, 6.0),
        surprises=[{"on_path": 0.25, "radius": 0.6, "appear_at": 4.0}],
    )
    add(
        "on_robot_start",
        20.0,
        12.0,
        (3.0, 6.0, 0.0),
        (18.0, 6.0),
        surprises=[{"x": 3.3, "y": 6.0, "radius": 0.5, "appear_at": 0.0}],
    )
    add(
        "on_robot_corridor",
        24.0,
        10.0,
        (2.0, 5.0, 0.0),
        (22.0, 5.0),
        rectangles=[_box(6.0, 0.0, 18.0, 3.2), _box(6.0, 6.8, 18.0, 10.0)],
        surprises=[{"on_path": 0.4, "radius": 0.5, "appear_at": 8.0}],
    )
    return cases


def _box(x0: float, y0: float, x1: float, y1: float) -> dict[str, float]:
    """A ``[[rectangles]]`` row."""
    return {"x0": x0, "y0": y0, "x1": x1, "y1": y1}


def overtaking() -> dict[str, Any]:
    """A disc of 0.8 m at 3.5 m/s coming from behind on the robot's line, faster than the robot
    can drive (2 m/s, cruising at 1 m/s) down a straight 34 m walk: it cannot be outrun, only
    stepped aside from."""
    return {
        "name": "overtaking",
        "arena": {"width": 40.0, "height": 16.0, "resolution": 0.2},
        "robot": {"radius": 0.3, "v_max": 2.0},
        "start": {"x": 3.0, "y": 8.0, "theta": 0.0},
        "goal": {"x": 37.0, "y": 8.0, "tolerance": 0.3},
        "surprises": [
            {"x": -6.0, "y": 8.0, "radius": 0.8, "velocity": [3.5, 0.0], "appear_at": 0.0}
        ],
        "mpc": {"reference_speed": 1.0},
        "sim": {"max_time": 102.0},
    }
