"""A scenario as read (:class:`Scenario`): the arena, the robot, start and goal, the obstacles
the planner knows, the surprises it does not (:class:`Surprise`), and the tables' settings."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any

from linmpc import defaults
from linmpc.control.config import MPCConfig
from linmpc.errors import ConfigError, ScenarioError
from linmpc.models import Model, Unicycle
from linmpc.obstacles import Box, Circle, Obstacle, Points, Polygon
from linmpc.scenarios.settings import (
    MPCSettings,
    NavigationSettings,
    PlannerSettings,
)
from planners import OccupancyGrid

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass


@dataclass(frozen=True)
class Surprise:
    """An obstacle the planner does not know, seen by the controller from ``appear_at`` on.

    Attributes
    ----------
    radius : float
        Metres.
    appear_at : float
        Seconds.
    velocity : (vx, vy)
        m/s, from ``appear_at`` on.
    on_path : float or None
        Fraction (0..1) of the planned path's length where its centre is placed.
    x, y : float or None
        Its centre in metres at ``appear_at``, when ``on_path`` is not given.
    """

    radius: float
    appear_at: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)
    on_path: float | None = None
    x: float | None = None
    y: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Units: metres, seconds, radians.

    Attributes
    ----------
    name : str
        Scenario name.
    width, height : float
        Arena size in metres.
    resolution : float
        Planner grid cell size in metres.
    radius : float
        Robot radius in metres.
    v_max : float
        Speed limit in m/s.
    w_max : float
        Turn-rate limit in rad/s.
    mass : float
        Robot mass in kg (scales the energy).
    start : (x, y, theta)
        Start pose in metres and radians.
    goal : (x, y)
        Goal position in metres.
    goal_tolerance : float
        Distance in metres at which the goal counts as reached.
    obstacles : tuple of Circle
        Known discs.
    rectangles : tuple of Box
        Known boxes.
    surprises : tuple of Surprise
        Obstacles unknown to the planner.
    mpc : MPCSettings
        The ``[mpc]`` table: the tracker's settings and the reference's.
    max_time : float
        Simulation limit in seconds.
    seed : int
        Random seed for anything stochastic.
    source : str
        Where the scenario came from (for error messages).
    origin : (x, y)
        World position of the arena's lower-left corner in metres.
    planner : PlannerSettings
        The ``[planner]`` table.
    map_grid : OccupancyGrid or None
        The ROS map of ``arena.map``, if any.
    map_boxes : tuple of Box
        The map's blocked cells merged into boxes.
    model : Model
        The robot model of ``[robot] model`` with its parameters; the unicycle by default.
    polygons : tuple of Polygon
        Known convex polygons.
    points : tuple of Points
        Known obstacle points: ``[[points]]`` clouds and ``[[scans]]``' hits.
    input_delay : float
        ``[robot] input_delay``: seconds the drive takes to apply a command (the plant delays
        it, and the tracker predicts across it).
    footprint : tuple of (x, y) or None
        ``[robot] footprint``'s vertices in the robot's frame; with one, ``radius`` is its
        circumscribed disc about the reference point.
    navigation : NavigationSettings
        The ``[navigation]`` table: replanning and sensing (off, and everything seen, without
        it).
    load_time_s : float
        Seconds it took to validate the scenario, its map included.
    """

    name: str
    width: float
    height: float
    resolution: float
    radius: float
    v_max: float
    w_max: float
    mass: float
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float
    obstacles: tuple[Circle, ...]
    rectangles: tuple[Box, ...]
    surprises: tuple[Surprise, ...]
    mpc: MPCSettings = field(default_factory=MPCSettings)
    max_time: float = defaults.MAX_TIME
    seed: int = 0
    source: str = "<scenario>"
    origin: tuple[float, float] = (0.0, 0.0)
    planner: PlannerSettings = field(default_factory=lambda: PlannerSettings())
    map_grid: OccupancyGrid | None = None
    map_boxes: tuple[Box, ...] = ()
    model: Model = field(default_factory=Unicycle)
    polygons: tuple[Polygon, ...] = ()
    points: tuple[Points, ...] = ()
    input_delay: float = 0.0
    footprint: tuple[tuple[float, float], ...] | None = None
    navigation: NavigationSettings = field(default_factory=NavigationSettings)
    load_time_s: float = 0.0

    @property
    def known_obstacles(self) -> tuple[Obstacle, ...]:
        """Every obstacle the planner knows: discs, boxes, polygons, point clouds, then the
        map's boxes."""
        return (*self.obstacles, *self.rectangles, *self.polygons, *self.points, *self.map_boxes)

    def with_known(self, extra: Iterable[Obstacle]) -> Scenario:
        """This scenario with ``extra`` obstacles known to the planner too, each in the table of
        its kind (a Navigator replanning round what it has seen), and no surprises.

        Parameters
        ----------
        extra : iterable of Obstacle
            Circles, boxes, polygons and point clouds.
        """
        extra = tuple(extra)
        return replace(
            self,
            obstacles=(*self.obstacles, *(ob for ob in extra if isinstance(ob, Circle))),
            rectangles=(*self.rectangles, *(ob for ob in extra if isinstance(ob, Box))),
            polygons=(*self.polygons, *(ob for ob in extra if isinstance(ob, Polygon))),
            points=(*self.points, *(ob for ob in extra if isinstance(ob, Points))),
            surprises=(),
        )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """The arena as (xmin, ymin, xmax, ymax) in metres."""
        x0, y0 = self.origin
        return x0, y0, x0 + self.width, y0 + self.height

    def tracker_config(self, **overrides: Any) -> MPCConfig:
        """The controllers' settings this scenario gives: its robot, its arena, its goal
        tolerance and its ``[mpc]`` table, then ``overrides``.

        Parameters
        ----------
        **overrides
            MPCConfig fields that replace the scenario's (None values are ignored).

        Raises
        ------
        ScenarioError
            A setting MPCConfig refuses, named with the scenario's file.
        """
        given = {
            "v_max": self.v_max,
            "w_max": self.w_max,
            "robot_radius": self.radius,
            "arena": self.bounds,
            "model": self.model,
            "goal_tolerance": self.goal_tolerance,
            "input_delay": self.input_delay,
            "footprint": self.footprint,
        }
        changes = {k: v for k, v in overrides.items() if v is not None}
        try:
            return self.mpc.config(**{**given, **changes})
        except ConfigError as exc:
            raise ScenarioError(f"{self.source}: [mpc] {exc}") from None
