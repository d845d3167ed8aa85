"""A scenario from Python values, for :func:`linmpc.plan_path`: the start, the goal, the
obstacles, the arena (a box or a grid) and the settings by their own names, turned into the
mapping a scenario file gives and checked as one (:func:`linmpc.scenarios.files.parse_scenario`),
with the same messages."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from linmpc.errors import ConfigError, LinmpcError, ScenarioError
from linmpc.obstacles import Box, Circle, Obstacle, ObstacleSet, Points, Polygon
from linmpc.scenarios.files import KEYS, parse_scenario
from linmpc.scenarios.scenario import Scenario
from planners import OccupancyGrid

SETTING_TABLES = ("robot", "mpc", "planner", "navigation", "sim")
"""The tables whose keys :func:`scenario_from` takes as settings by their own names."""


def scenario_from(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Any = (),
    *,
    arena: Any,
    name: str = "plan_path",
    **settings: Any,
) -> Scenario:
    """A scenario from Python values, checked as a file's would be, with the same messages.

    Parameters
    ----------
    start : (x, y, theta) or (x, y)
        Start pose, metres and radians (heading 0 if not given).
    goal : (x, y) or (x, y, theta)
        Goal position, metres. A pose, as simulators give one, is taken too; its heading is
        not planned for: the path ends at (x, y), at whatever heading it arrives.
    obstacles : iterable of Circle, Box, Polygon, Points or LaserScan, an ObstacleSet, or an array
        Known to the planner (a scan as its hits): (n, 3) discs, (n, 4) boxes (see
        :meth:`~linmpc.obstacles.ObstacleSet.from_array`). A moving disc ((n, 5) rows, or a
        Circle with a velocity) is no planner obstacle: it becomes a surprise seen from t = 0.
    arena : (xmin, ymin, xmax, ymax) or planners.OccupancyGrid
        The world box, metres, or a grid whose blocked cells are known obstacles.
    name : str
        The scenario's name (in messages and results).
    **settings
        The ``[robot]``, ``[mpc]``, ``[planner]``, ``[navigation]`` and ``[sim]`` keys by
        their own names (``v_max``, ``horizon``, ``solver``, ``replan``, ``max_time``, ...),
        but the robot's radius, ``robot_radius``; plus ``goal_tolerance`` and ``resolution``
        (the planner's cell, metres).

    Raises
    ------
    ScenarioError
        An unknown setting, or a value the file format refuses; the message names both.
    """
    source = str(name)
    data: dict[str, Any] = {"name": source, "arena": {}}
    grid = None
    if isinstance(arena, OccupancyGrid):
        grid = arena
    else:
        box = _plain(arena)
        if not (isinstance(box, list) and len(box) == 4):
            raise ScenarioError(
                f"{source}: arena must be (xmin, ymin, xmax, ymax) or an OccupancyGrid, "
                f"got {arena!r}"
            )
        try:
            x0, y0, x1, y1 = (float(v) for v in box)
        except (TypeError, ValueError):
            raise ScenarioError(f"{source}: arena must be four numbers, got {arena!r}") from None
        data["arena"] = {"origin": [x0, y0], "width": x1 - x0, "height": y1 - y0}
    pose = _plain(start)
    if not isinstance(pose, list) or len(pose) not in (2, 3):
        raise ScenarioError(f"{source}: start must be (x, y, theta) or (x, y), got {start!r}")
    data["start"] = dict(zip(("x", "y", "theta"), pose, strict=False))
    end = _plain(goal)
    if not isinstance(end, list) or len(end) not in (2, 3):
        raise ScenarioError(f"{source}: goal must be (x, y) or (x, y, theta), got {goal!r}")
    heading = end[2:]
    if heading and not (
        isinstance(heading[0], int | float)
        and not isinstance(heading[0], bool)
        and math.isfinite(heading[0])
    ):
        raise ScenarioError(f"{source}: goal's heading must be a finite number, got {goal!r}")
    data["goal"] = dict(zip(("x", "y"), end[:2], strict=True))  # the heading is no target
    where = {"robot_radius": ("robot", "radius"), "goal_tolerance": ("goal", "tolerance")}
    where["resolution"] = ("arena", "resolution")
    for table in SETTING_TABLES:
        where.update({k: (table, k) for k in KEYS[table] if k != "radius"})
    unknown = sorted(set(settings) - set(where))
    if unknown:
        close = difflib.get_close_matches(unknown[0], list(where), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ScenarioError(
            f"{source}: unknown setting {unknown[0]!r}; {hint}allowed: {', '.join(sorted(where))}"
        )
    for key, value in settings.items():
        table, field_name = where[key]
        data.setdefault(table, {})[field_name] = _plain(value)
    try:
        seen = obstacles if isinstance(obstacles, ObstacleSet) else _known_set(obstacles)
    except LinmpcError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    for ob in seen.obstacles:
        table, entry = _entry(ob)
        data.setdefault(table, []).append(entry)
    return parse_scenario(data, source=source, grid=grid)


def _known_set(obstacles: Any) -> ObstacleSet:
    """Obstacles given as objects, or rows of numbers (an array, or a list of them)."""
    if obstacles is None:
        return ObstacleSet()
    rows = _plain(obstacles) if hasattr(obstacles, "tolist") else obstacles
    if isinstance(rows, list) and rows and all(isinstance(r, list | tuple) for r in rows):
        try:
            table = np.asarray(rows, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(
                "obstacles as rows must be numbers, every row of one length: (x, y, r) discs, "
                "(x, y, r, vx, vy) moving discs or (xmin, ymin, xmax, ymax) boxes; "
                f"got {obstacles!r}"
            ) from None
        return ObstacleSet(table)
    return ObstacleSet(obstacles)


def _entry(ob: Obstacle) -> tuple[str, dict[str, Any]]:
    """The scenario table and entry of an obstacle known to the planner (a moving disc is a
    surprise from t = 0)."""
    if isinstance(ob, Circle):
        x, y = ob.center_at(0.0)
        if ob.velocity != (0.0, 0.0):
            return "surprises", {"x": x, "y": y, "radius": ob.radius, "velocity": list(ob.velocity)}
        return "obstacles", {"x": x, "y": y, "radius": ob.radius}
    if isinstance(ob, Box):
        return "rectangles", {"x0": ob.x0, "y0": ob.y0, "x1": ob.x1, "y1": ob.y1}
    if isinstance(ob, Polygon):
        return "polygons", {"points": [list(p) for p in ob.points]}
    if isinstance(ob, Points):
        return "points", {"xy": ob.xy.tolist()}
    raise ConfigError(f"cannot plan round {ob!r}")


def _plain(value: Any) -> Any:
    """Python values as TOML gives them: numbers, lists (for tuples and arrays), tables."""
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value
