"""Random scenarios, for property tests and the soak benchmark.

A generated scenario is a plain mapping in the scenario file's layout (see :doc:`/scenario-format`),
so it goes through :func:`linmpc.scenarios.files.parse_scenario` like a file would, and can be
written out as TOML to reproduce a failure."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def random_scenario(
    rng: np.random.Generator,
    *,
    size: float = 20.0,
    discs: tuple[int, int] = (2, 9),
    boxes: tuple[int, int] = (0, 3),
    surprise: bool = True,
    horizon: int = 15,
) -> dict[str, Any]:
    """A random arena: discs and boxes, a start, a goal and a heading, maybe a surprise.

    Obstacles keep clear of the start and the goal (by the robot radius plus 0.3 m), so the
    scenario is valid; whether a path exists is left to the planner.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    size : float
        Side of the square arena in metres.
    discs, boxes : (low, high)
        Ranges (inclusive) of the number of known discs and boxes.
    surprise : bool
        Add, with probability one half, a disc that appears on the planned path.
    horizon : int
        The MPC horizon N.

    Returns
    -------
    dict
        A scenario mapping for :func:`linmpc.scenarios.files.parse_scenario`.
    """
    radius = 0.35
    keep = radius + 0.3
    margin = radius + 0.5

    def point() -> np.ndarray:
        return rng.uniform(margin, size - margin, 2)

    start, goal = point(), point()
    while np.hypot(*(goal - start)) < size / 3:
        goal = point()
    ends = np.array([start, goal])
    obstacles = []
    for _ in range(int(rng.integers(discs[0], discs[1] + 1))):
        c, r = point(), float(rng.uniform(0.4, size / 10))
        gap = np.hypot(*(ends - c).T) - r
        if gap.min() > keep:
            obstacles.append({"x": float(c[0]), "y": float(c[1]), "radius": r})
    rectangles = []
    for _ in range(int(rng.integers(boxes[0], boxes[1] + 1))):
        c, half = point(), rng.uniform(0.3, size / 8, 2)
        lo, hi = np.maximum(c - half, 0.0), np.minimum(c + half, size)
        nearest = np.clip(ends, lo, hi)
        if np.hypot(*(ends - nearest).T).min() > keep:
            rectangles.append(
                {"x0": float(lo[0]), "y0": float(lo[1]), "x1": float(hi[0]), "y1": float(hi[1])}
            )
    data: dict[str, Any] = {
        "name": "random",
        "arena": {"width": size, "height": size, "resolution": 0.2},
        "robot": {"radius": radius, "v_max": 1.0, "w_max": 1.2},
        "start": {
            "x": float(start[0]),
            "y": float(start[1]),
            "theta": float(rng.uniform(-math.pi, math.pi)),
        },
        "goal": {"x": float(goal[0]), "y": float(goal[1]), "tolerance": 0.3},
        "obstacles": obstacles,
        "rectangles": rectangles,
        "mpc": {"horizon": horizon, "reference_speed": 0.8},
        "sim": {"max_time": float(6.0 * size)},
    }
    if surprise and rng.random() < 0.5:
        data["surprises"] = [
            {"on_path": float(rng.uniform(0.3, 0.7)), "radius": float(rng.uniform(0.2, 0.6))}
        ]
    return data


def to_toml(data: dict[str, Any]) -> str:
    """A generated scenario as TOML text (for a failure report to be rerun with ``linmpc run``).

    Parameters
    ----------
    data : dict
        A mapping from :func:`random_scenario`.
    """

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict | list)]
    for key, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{key}]")
            lines += [f"{k} = {value(v)}" for k, v in table.items()]
        elif isinstance(table, list):
            for item in table:
                lines.append(f"\n[[{key}]]")
                lines += [f"{k} = {value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


CROWD_KINDS = ("crossing", "head_on", "behind", "standing")
"""The people of :func:`random_crowd`: crossing the robot's way, coming at it along it, coming
from behind faster than it, and standing on it."""


def random_crowd(
    rng: np.random.Generator,
    *,
    people: tuple[int, int] = (4, 16),
    length: float = 34.0,
    horizon: int = 20,
    shares: tuple[float, float, float, float] = (0.6, 0.15, 0.15, 0.1),
) -> dict[str, Any]:
    """A straight walk through a crowd of moving discs the planner does not know: a robot from
    (3, 8) to (3 + ``length``, 8) in a ``length + 6`` by 16 m arena, and people of each kind of
    :data:`CROWD_KINDS` by ``shares``: walkers that cross its way about when the robot gets
    there, people coming at it along its way, faster people from behind (up to 1.5 times the
    robot's top speed), and people standing on it. Speeds are m/s, constant; every person keeps
    a metre off the robot's start.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    people : (low, high)
        Range (inclusive) of the number of people.
    length : float
        Metres from start to goal.
    horizon : int
        The MPC horizon N.
    shares : 4 floats
        The chance of each kind of :data:`CROWD_KINDS` (summing to 1).

    Returns
    -------
    dict
        A scenario mapping for :func:`linmpc.scenarios.files.parse_scenario`.
    """
    radius, v_max, cruise = 0.3, 2.0, 1.0
    start, lane = np.array([3.0, 8.0]), 8.0
    goal_x = start[0] + length
    surprises: list[dict[str, Any]] = []
    while len(surprises) < int(rng.integers(people[0], people[1] + 1)):
        kind = CROWD_KINDS[int(rng.choice(len(CROWD_KINDS), p=shares))]
        r = float(rng.uniform(0.25, 0.6))
        if kind == "crossing":
            at = float(rng.uniform(start[0] + 5.0, goal_x - 2.0))
            when = (at - start[0]) / cruise + float(rng.uniform(-3.0, 3.0))
            side = rng.choice([-1.0, 1.0])
            heading = side * (math.pi / 2 + float(rng.uniform(-0.7, 0.7)))
            speed = float(rng.uniform(0.4, 1.5))
            v = speed * np.array([math.cos(heading), math.sin(heading)])
            c = np.array([at, lane]) - v * max(when, 0.0)
        elif kind == "head_on":
            c = np.array([float(rng.uniform(start[0] + 10.0, goal_x + 3.0)), lane])
            c[1] += float(rng.uniform(-0.6, 0.6))
            v = np.array([-float(rng.uniform(0.4, 1.5)), float(rng.normal(0.0, 0.05))])
        elif kind == "behind":
            c = np.array([float(rng.uniform(start[0] - 8.0, start[0] - 2.0)), lane])
            c[1] += float(rng.uniform(-0.5, 0.5))
            v = np.array([float(rng.uniform(1.2 * cruise, 1.5 * v_max)), 0.0])
        else:  # standing on the way
            c = np.array([float(rng.uniform(start[0] + 6.0, goal_x - 3.0)), lane])
            c[1] += float(rng.uniform(-1.0, 1.0))
            v = np.zeros(2)
        if np.hypot(*(c - start)) - r < radius + 1.0:
            continue
        surprises.append(
            {
                "x": float(c[0]),
                "y": float(c[1]),
                "radius": r,
                "velocity": [float(v[0]), float(v[1])],
                "appear_at": 0.0,
            }
        )
    return {
        "name": "crowd",
        "arena": {"width": length + 6.0, "height": 16.0, "resolution": 0.2},
        "robot": {"radius": radius, "v_max": v_max},
        "start": {"x": float(start[0]), "y": lane, "theta": 0.0},
        "goal": {"x": goal_x, "y": lane, "tolerance": 0.3},
        "surprises": surprises,
        "mpc": {"horizon": horizon, "reference_speed": cruise},
        "sim": {"max_time": float(3.0 * length / cruise)},
    }
