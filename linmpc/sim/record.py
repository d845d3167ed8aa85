"""What a closed-loop run leaves (:class:`RunRecord`): the plant's states, the inputs, the
controller's records and what the run found; its metrics (:mod:`linmpc.sim.metrics`) read it,
and :class:`~linmpc.sim.result.SimResult` adds their report."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from linmpc.models import Model

if TYPE_CHECKING:
    from linmpc.reference.timed import Reference
    from linmpc.scenarios.planning import Plan

Array = NDArray[np.float64]


@dataclass
class RunRecord:
    """What a closed-loop run leaves (see :class:`~linmpc.sim.result.SimResult`).

    Attributes
    ----------
    plan : Plan
    times : ndarray (K + 1,)
        Control step times in seconds, the last one after the final step.
    states : ndarray (K + 1, nx)
        Plant states at those times.
    controls : ndarray (K, nu)
        Applied inputs ((v, w) for the unicycle).
    records : list
        The controller's step records.
    reached_goal : bool
    time_to_goal_s : float or None
    collisions : int
        Sub-samples at which the robot disc overlapped an obstacle.
    min_clearance_m : float
        Smallest clearance over all sub-samples and obstacles.
    min_known_clearance_m : float
        The same over the known obstacles only (those the planner had), without the surprises.
    samples : ndarray (S, nx)
        The sub-sampled plant states used for the collision checks.
    model : Model or None
        The robot model the plant ran.
    velocities : ndarray (K, 2)
        Forward speed v (m/s) and turn rate w (rad/s) over each step (for a model with speed
        states, those reached at its end).
    controller, solver : str
        The controller's kind ("ltv", "nmpc", or the class name of your own) and its solver as
        named ("" when it does not say).
    horizon : int
        The controller's N (0 when it does not say).
    termination : str
        "reached", "timeout", or the reason the controller gave to stop (see
        :class:`~linmpc.control.controller.Controller`).
    replans : int
        How often the controller planned again (its ``replans``; 0 when it has none).
    references : list of (float, Reference)
        Each reference the controller tracked and the time it started (one without replans).
    loop_times_s : ndarray (K,)
        Wall time of each control step as the loop saw it, seconds: the controller's step and
        whatever its wrapper did in it (a Navigator's sensing and replanning).
    replan_times_s : list of float
        Wall time of each replan, seconds (the controller's ``replan_times_s``; empty when it
        has none).
    collisions_at_fault : int
        The colliding sub-samples at which the robot moved towards the obstacle it touched
        (:func:`~linmpc.sim.loop.collisions_at_fault`); the rest of ``collisions`` were taken at
        rest or moving away.
    """

    plan: Plan
    times: Array
    states: Array
    controls: Array
    records: list[Any] = field(repr=False)
    reached_goal: bool
    time_to_goal_s: float | None
    collisions: int
    min_clearance_m: float
    samples: Array = field(repr=False)
    min_known_clearance_m: float = float("inf")
    model: Model | None = None
    velocities: Array = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    controller: str = ""
    solver: str = ""
    horizon: int = 0
    termination: str = "timeout"
    replans: int = 0
    references: list[tuple[float, Reference]] = field(default_factory=list, repr=False)
    loop_times_s: Array = field(default_factory=lambda: np.zeros(0), repr=False)
    replan_times_s: list[float] = field(default_factory=list, repr=False)
    collisions_at_fault: int = 0
