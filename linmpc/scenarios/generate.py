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
