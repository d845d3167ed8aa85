"""Where the planner meets the tracker: plan a scenario and build its reference (the controllers
are built from a plan by :mod:`linmpc.scenarios.factory`)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import planners
from linmpc import defaults
from linmpc.control.config import MPCConfig
from linmpc.errors import ConfigError, PlanningError
from linmpc.obstacles import Circle, Obstacle
from linmpc.obstacles.raster import rasterise
from linmpc.reference.timed import Reference
from linmpc.scenarios.arguments import scenario_from
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.placement import blocked_point
from linmpc.scenarios.scenario import Scenario

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Plan:
    """A scenario after planning.

    Attributes
    ----------
    scenario : Scenario
    grid : planners.OccupancyGrid
        The known obstacles rasterised.
    inflated : planners.OccupancyGrid
        ``grid`` inflated by the robot radius and the rasterisation error, walls included.
    grid_path : planners.GridPath
        The search's path on ``inflated``: A*'s cells, or Theta*'s turning points.
    path : ndarray (k, 2)
        The planned polyline in metres after smoothing, exact start and goal at its ends.
    reference : Reference
        The time-parameterised path.
    known : tuple of Circle, Box and Polygon
        Obstacles known to the planner (and to the controller).
    surprises : tuple of Circle
        Obstacles unknown to the planner, placed; each visible from its ``t0`` on.
    plan_time_s : float
        Wall time of :func:`plan` in seconds (rasterise, inflate, search, smooth).
    """

    scenario: Scenario
    grid: planners.OccupancyGrid
    inflated: planners.OccupancyGrid
    grid_path: planners.GridPath
    path: Array
    reference: Reference
    known: tuple[Obstacle, ...]
    surprises: tuple[Circle, ...]
    plan_time_s: float = 0.0

    def tracker_config(self, **overrides: Any) -> MPCConfig:
        """The controllers' settings of the planned scenario (its robot, arena, goal tolerance and
        ``[mpc]`` table, then ``overrides``): what ``LTVTracker(plan)`` and ``NMPC(plan)``
        take (:meth:`Scenario.tracker_config <linmpc.scenarios.scenario.Scenario.tracker_config>`).

        Parameters
        ----------
        **overrides
            MPCConfig fields that replace the scenario's (None values are ignored).
        """
        return self.scenario.tracker_config(**overrides)

    @property
    def path_length(self) -> float:
        """Length of the planned polyline in metres."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())

    @property
    def path_clearance(self) -> float:
        """Metres between the robot's disc and the nearest known obstacle, at the narrowest
        point of the planned path (sampled every 5 cm); inf with no obstacles."""
        from linmpc.obstacles import ObstacleSet

        pts = resample(self.path, 0.05)[1]
        clear = ObstacleSet(self.known).least_clearance(pts, np.zeros(len(pts)))
        return float(clear.min()) - self.scenario.radius


_LEAD_IN_ALIGNED = math.radians(5.0)  # a robot under way this close to the path needs no stub
_LEAD_IN_SHARPEST = math.radians(100.0)  # sharper: stop and turn on the spot instead


def inflation_radius(scenario: Scenario) -> float:
    """Planner inflation in metres: the robot radius plus half a cell diagonal.

    A free cell's centre is then at least about the robot radius from the obstacle itself; the
    MPC's obstacle rows, not the grid, keep the robot off the obstacles.

    Parameters
    ----------
    scenario : Scenario
        The scenario (robot radius and grid resolution).
    """
    return scenario.radius + 0.5 * math.sqrt(2.0) * scenario.resolution


def plan(scenario: Scenario | str | Path, *, start_speed: float = 0.0) -> Plan:
    """Plan the scenario: rasterise, inflate, search, smooth (the scenario's ``[planner]``).

    By default: A* with the paper's Euclidean heuristic, then line-of-sight shortcutting, and
    the staircases that line of sight cannot straighten cut along their diagonals.

    Parameters
    ----------
    scenario : Scenario, or str or Path
        A validated scenario, or a scenario file or shipped scenario's name, read by
        :func:`~linmpc.scenarios.files.load_scenario`.
    start_speed : float
        Speed in m/s at which the reference starts (a replan under a moving robot); at rest by
        default.

    Raises
    ------
    PlanningError
        No path joins the start and the goal.
    ScenarioError
        A file or name that :func:`~linmpc.scenarios.files.load_scenario` refuses.
    ConfigError
        ``scenario`` is none of these, or ``start_speed`` is not a finite speed of at least 0.
    """
    started = time.perf_counter()
    scenario = _scenario(scenario, start_speed)
    empty = planners.OccupancyGrid.from_shapes(
        scenario.width, scenario.height, scenario.resolution, origin=scenario.origin
    )
    # Same size, resolution and origin as the map's grid by construction (the map sets them).
    occupied = np.zeros(empty.shape, dtype=bool)
    if scenario.map_grid is not None:
        occupied |= scenario.map_grid.occupied
    shapes: tuple[Obstacle, ...] = (
        *scenario.obstacles,
        *scenario.rectangles,
        *scenario.polygons,
        *scenario.points,
    )
    occupied |= rasterise(shapes, empty)
    unknown = None if scenario.map_grid is None else scenario.map_grid.unknown
    grid = planners.OccupancyGrid(occupied, empty.resolution, empty.origin, unknown)
    inflated = _inflated(grid, inflation_radius(scenario))
    reach = 2.0 * inflation_radius(scenario)
    ends = []
    for label, (x, y) in (("start", scenario.start[:2]), ("goal", scenario.goal)):
        cell = inflated.cell_of(x, y)
        cell = (
            min(max(cell[0], 0), inflated.shape[0] - 1),
            min(max(cell[1], 0), inflated.shape[1] - 1),
        )
        free = inflated.nearest_free(cell, reach)
        if free is None:
            raise PlanningError(
                f"{scenario.source}: {label} ({x:g}, {y:g}) has no free planner cell within "
                f"{reach:.2f} m: it " + blocked_point(grid, inflated, x, y, scenario.radius)
            )
        ends.append(free)
    costs = None
    if scenario.planner.costmap_weight > 0 and scenario.planner.path != "theta":  # Theta*: none
        costs = planners.inflation_costs(
            inflated, weight=scenario.planner.costmap_weight, decay=scenario.planner.costmap_decay
        )
    try:
        grid_path = _search(scenario, inflated, ends[0], ends[1], costs)
    except planners.NoPathError:
        raise PlanningError(
            f"{scenario.source}: goal ({scenario.goal[0]:g}, {scenario.goal[1]:g}) is unreachable "
            f"from start ({scenario.start[0]:g}, {scenario.start[1]:g}): "
            + _why_unreachable(scenario, grid, ends[0], ends[1])
        ) from None
    cells = grid_path.cells
    if scenario.planner.path == "shortcut":
        cells = planners.shortcut(inflated, cells, costs)
        pts = planners.straighten_stairs(inflated.centers(cells), inflated.resolution)
    else:
        pts = inflated.centers(cells)
    # The exact start and goal replace the centres of the cells that hold them: a stub from a
    # cell centre to a point inside the same cell has an arbitrary direction, and the reference
    # would turn on the spot to it (at the goal, to a final heading the robot then chases).
    exact = np.array([scenario.start[:2], scenario.goal])
    for i, (end, cell) in enumerate(zip((0, -1), ends, strict=True)):
        if tuple(inflated.cell_of(*exact[i])) == tuple(cell) and len(pts) > 1:
            pts[end] = exact[i]
    path = planners.drop_repeats(np.vstack([scenario.start[:2], pts, scenario.goal]))
    reference = None
    if start_speed > defaults.REST_SPEED:
        path, reference = _lead_in(scenario, inflated, path, start_speed)
    if reference is None:
        reference = reference_for(scenario, path, start_heading=scenario.start[2])
    surprises = tuple(_place(scenario, path, i) for i in range(len(scenario.surprises)))
    return Plan(
        scenario,
        grid,
        inflated,
        grid_path,
        path,
        reference,
        scenario.known_obstacles,
        surprises,
        time.perf_counter() - started,
    )


def plan_path(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Any = (),
    *,
    arena: Any,
    **settings: Any,
) -> Plan:
    """Plan from Python values, with no scenario file: the :class:`Plan` that :func:`plan`
    gives for the same scenario, for :func:`linmpc.make_tracker` and :func:`linmpc.simulate`.

    Parameters
    ----------
    start : (x, y, theta) or (x, y)
        Start pose, metres and radians.
    goal : (x, y) or (x, y, theta)
        Goal, metres; a pose's heading is not planned for (see
        :func:`linmpc.scenarios.arguments.scenario_from`).
    obstacles : iterable of Circle, Box, Polygon, Points or LaserScan, or an array
        Known to the planner; see :func:`linmpc.scenarios.arguments.scenario_from`.
    arena : (xmin, ymin, xmax, ymax) or planners.OccupancyGrid
        The world, metres.
    **settings
        The scenario's ``[robot]`` and ``[mpc]`` keys by their own names (``v_max``,
        ``horizon``, ``dt``, ``solver``, ...), the robot's radius as ``robot_radius``, and
        ``goal_tolerance`` (see :func:`linmpc.scenarios.arguments.scenario_from` for the rest).

    Raises
    ------
    ScenarioError
        A bad value, named as a scenario file's would be.
    PlanningError
        No path joins the start and the goal.

    Examples
    --------
    >>> planned = plan_path((1, 1, 0), (9, 7), [Circle(5, 4, 1)], arena=(0, 0, 10, 8),
    ...                     robot_radius=0.3, v_max=1.0, horizon=20)  # doctest: +SKIP
    >>> linmpc.simulate(planned).reached_goal  # doctest: +SKIP
    True
    """
    return plan(scenario_from(start, goal, obstacles, arena=arena, **settings))


_LAST_INFLATION: list[tuple[tuple[Any, ...], NDArray[np.bool_], planners.OccupancyGrid]] = []
"""The last grid inflated in full: its key (shape, resolution, origin, radius), its blocked
cells and its inflation. One, for a map of 16 million cells holds 32 MB here."""


def _scenario(given: Scenario | str | Path, start_speed: float) -> Scenario:
    """The scenario :func:`plan` was given, read when a file or a name; its arguments
    checked."""
    scenario = load_scenario(given) if isinstance(given, str | Path) else given
    if not isinstance(scenario, Scenario):
        raise ConfigError(
            f"plan takes a Scenario, a scenario file or a shipped scenario's name, got "
            f"{type(given).__name__}; from Python values, use linmpc.plan_path"
        )
    if not (isinstance(start_speed, int | float) and math.isfinite(start_speed)) or start_speed < 0:
        raise ConfigError(
            f"start_speed must be a finite speed of at least 0 m/s, got {start_speed!r}"
        )
    return scenario


def _inflated(grid: planners.OccupancyGrid, radius: float) -> planners.OccupancyGrid:
    """``grid`` inflated by ``radius`` with the border kept, incrementally where it can be.

    A replan's grid is the last one planned on plus the obstacles seen since: its inflation is
    then the last one's with only the new cells inflated
    (:meth:`planners.OccupancyGrid.inflate_added`), the same grid cell for cell, in
    milliseconds where the whole map's distance transform took up to seconds. Any other grid
    (one that lost a blocked cell, or another map) is inflated in full and remembered.
    """
    key = (grid.shape, grid.resolution, grid.origin, radius)
    for last_key, last_occupied, last_inflated in _LAST_INFLATION:
        if last_key == key and not (last_occupied & ~grid.occupied).any():
            added = grid.occupied & ~last_occupied
            return grid.inflate_added(last_inflated, added, radius)
    inflated = grid.inflate(radius, border=True)
    _LAST_INFLATION[:] = [(key, grid.occupied.copy(), inflated)]
    return inflated


def reference_for(
    scenario: Scenario,
    path: Array,
    *,
    start_heading: float | None,
    start_speed: float = 0.0,
) -> Reference:
    """The scenario's reference along ``path``: its ``[mpc]`` reference settings, the speed
    capped at 0.9 v_max and the turn rate at 0.8 w_max, so the tracker has room to correct.

    Parameters
    ----------
    scenario : Scenario
        Its dt, limits and reference settings.
    path : array (k, 2)
        The polyline in metres.
    start_heading : float or None
        The robot's heading at the start, rad (the reference turns on the spot to the path
        first); None starts along the path.
    start_speed : float
        Speed at the start, m/s.
    """
    settings = scenario.mpc.reference
    speed, turn_rate = _reference_limits(scenario)
    return Reference.from_path(
        path if len(path) > 1 else np.repeat(path, 2, axis=0),  # start on the goal: stay there
        scenario.mpc.dt,
        speed=speed,
        turn_rate=turn_rate,
        accel=settings.accel,
        max_corner_deviation=settings.max_corner_deviation,
        start_heading=start_heading,
        start_speed=start_speed,
    )


def _reference_limits(scenario: Scenario) -> tuple[float, float]:
    """The reference's cruise speed and turn rate: the ``[mpc]`` settings, capped at
    ``REFERENCE_SPEED_SHARE`` of ``v_max`` and ``REFERENCE_TURN_SHARE`` of ``w_max``."""
    settings = scenario.mpc.reference
    return (
        min(settings.speed, defaults.REFERENCE_SPEED_SHARE * scenario.v_max),
        min(settings.turn_rate, defaults.REFERENCE_TURN_SHARE * scenario.w_max),
    )


def _lead_in(
    scenario: Scenario, inflated: planners.OccupancyGrid, path: Array, speed: float
) -> tuple[Array, Reference | None]:
    """For a robot under way: the path with a straight stub ahead of the robot, as long as the
    turn onto the path's first segment needs, and its reference at ``speed``; or the path and
    None where the turn is too sharp or the stub would leave free space (then the reference
    starts from rest and turns on the spot)."""
    heading = scenario.start[2]
    if len(path) < 2:
        return path, None
    h = np.array([math.cos(heading), math.sin(heading)])
    first = path[1] - path[0]
    turn = abs(math.atan2(h[0] * first[1] - h[1] * first[0], float(h @ first)))
    if turn < _LEAD_IN_ALIGNED:
        return path, reference_for(scenario, path, start_heading=None, start_speed=speed)
    if turn > _LEAD_IN_SHARPEST:
        return path, None
    speed_cap, turn_rate = _reference_limits(scenario)
    radius = speed_cap / turn_rate
    stub = path[0] + h * (radius * math.tan(0.5 * turn) + inflated.resolution)
    cells = [inflated.cell_of(*pt) for pt in (path[0], stub, path[1])]
    if not all(inflated.contains(c) for c in cells) or inflated.occupied[cells[1]]:
        return path, None
    if not planners.line_of_sight(inflated, cells[0], cells[1]):
        return path, None
    rest = path[1:]
    if not planners.line_of_sight(inflated, cells[1], cells[2]):
        # The way on from the stub is not the old first leg: search again from the stub's end.
        ahead = replace(scenario, start=(float(stub[0]), float(stub[1]), heading))
        try:
            rest = plan(ahead).path[1:]
        except PlanningError:
            return path, None
    led = np.vstack([path[:1], stub, rest])
    return led, reference_for(scenario, led, start_heading=heading, start_speed=speed)


def _why_unreachable(
    scenario: Scenario, grid: planners.OccupancyGrid, start: tuple[int, int], goal: tuple[int, int]
) -> str:
    """What stops the robot: a gap narrower than it needs, or a goal enclosed (by unknown cells,
    perhaps, that ``arena.unknown`` could open)."""
    gap = planners.narrowest_gap(grid, start, goal)
    if gap is None:
        unknown = grid.unknown
        if unknown is not None and (unknown & grid.occupied).any():
            known = planners.OccupancyGrid(grid.occupied & ~unknown, grid.resolution, grid.origin)
            if planners.narrowest_gap(known, start, goal) is not None:
                return (
                    "the goal is enclosed by occupied and unknown cells; a way through the "
                    'unknown cells exists (arena.unknown = "free" would open it)'
                )
        return "the goal is enclosed: no free cells join it to the start, even for a point robot"
    # A run of k free cells holds a free centre of the inflated grid where (k + 1) / 2 cells
    # reach past the inflation: k cells of width above twice the inflation, less a cell.
    need = 2.0 * inflation_radius(scenario) - scenario.resolution
    x, y = grid.centers([gap.cell])[0]
    cells = round(gap.width / scenario.resolution)
    return (
        f"the widest way to it passes a gap about {gap.width:.2f} m wide at ({x:.2f}, {y:.2f}) "
        f"({cells} free cells of {scenario.resolution:g} m; an obstacle's edge within a cell "
        f"makes the cell blocked), narrower than the {need:.2f} m the robot needs (twice its "
        f"{scenario.radius:g} m radius, and {need - 2.0 * scenario.radius:.2f} m for the grid's "
        "rounding)"
    )


def _search(
    scenario: Scenario,
    inflated: planners.OccupancyGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    costs: NDArray[np.float64] | None,
) -> planners.GridPath:
    """The scenario's grid search: Theta*, or A* (the paper's Euclidean heuristic) with costs."""
    if scenario.planner.path == "theta":
        return planners.theta_star(inflated, start, goal)
    return planners.astar(inflated, start, goal, heuristic="euclidean", costs=costs)


def _place(scenario: Scenario, path: Array, i: int) -> Circle:
    s = scenario.surprises[i]
    if s.on_path is None:
        assert s.x is not None and s.y is not None
        x, y = s.x, s.y
    else:
        x, y = point_along(path, s.on_path)
    return Circle(x, y, s.radius, s.velocity, s.appear_at)


def resample(path: Array, spacing: float) -> tuple[Array, Array]:
    """A polyline sampled every ``spacing`` metres or a little less, both ends included: the
    arc lengths (n,) and the points (n, 2), metres.

    Parameters
    ----------
    path : array (k, 2)
        Polyline in metres.
    spacing : float
        Largest distance between samples, metres.
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], max(2, math.ceil(cum[-1] / spacing) + 1))
    return s, np.column_stack([np.interp(s, cum, path[:, i]) for i in (0, 1)])


def point_along(path: Array, fraction: float) -> tuple[float, float]:
    """The point at ``fraction`` (0..1) of a polyline's length, in metres.

    Parameters
    ----------
    path : array (k, 2)
        Polyline in metres.
    fraction : float
        Position along it, 0 (start) to 1 (end), by arc length.
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    target = fraction * cum[-1]
    return float(np.interp(target, cum, path[:, 0])), float(np.interp(target, cum, path[:, 1]))
