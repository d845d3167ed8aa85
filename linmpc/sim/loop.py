"""Closed-loop simulation on the robot model's plant (the exact unicycle by default), with
surprises and sub-sampled collision checks.

:func:`closed_loop` drives the controller it is handed; the front door
:func:`linmpc.simulate` builds the scenario's tracker and its Navigator first. A run's result
JSON and summary come from :mod:`linmpc.sim.metrics`, which never imports this module back.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from linmpc import defaults
from linmpc.control.controller import Controller
from linmpc.control.delay import Commands
from linmpc.errors import ConfigError
from linmpc.models import Model
from linmpc.obstacles import Obstacle, ObstacleSet
from linmpc.sim.result import SimResult

if TYPE_CHECKING:
    from linmpc.scenarios.planning import Plan

Array = NDArray[np.float64]


def visible_obstacles(plan: Plan, t: float) -> list[Obstacle]:
    """Obstacles the controller sees at time ``t``: the known ones and the surprises so far.

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    t : float
        Time in seconds.
    """
    return [*plan.known, *(s for s in plan.surprises if s.t0 <= t + 1e-9)]


def _steps(max_time: Any, dt: float) -> int:
    """The control steps of a run of ``max_time`` seconds, refused when not a finite, positive
    time or when above :data:`linmpc.defaults.MAX_STEPS` (the same cap a scenario file has)."""
    try:
        seconds = float(max_time)
    except (TypeError, ValueError):
        raise ConfigError(f"max_time must be a number of seconds, got {max_time!r}") from None
    if not np.isfinite(seconds) or seconds <= 0:
        raise ConfigError(f"max_time must be finite and positive (seconds), got {max_time!r}")
    steps = int(np.ceil(seconds / dt - 1e-9))
    if steps > defaults.MAX_STEPS:
        raise ConfigError(
            f"max_time {seconds:g} s at dt {dt:g} s is {steps} control steps, above the cap of "
            f"{defaults.MAX_STEPS}; give a shorter max_time"
        )
    return steps


def closed_loop(
    plan: Plan,
    controller: Controller,
    *,
    substeps: int = defaults.COLLISION_SUBSTEPS,
    max_time: float | None = None,
    model: Model | None = None,
    input_delay: float | None = None,
) -> SimResult:
    """Run ``controller`` in closed loop on the model's plant until the goal, ``max_time``, or
    the controller's own stop (its ``termination``).

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    controller : Controller
        Called once per control step with the measured state and the visible obstacles (the
        known ones and the surprises that have appeared). Wrap it in a
        :class:`~linmpc.sim.navigator.Navigator` for the scenario's sensing and replanning, as
        :func:`linmpc.simulate` does.
    substeps : int
        Plant samples per control step used for collision and clearance checks.
    max_time : float, optional
        Seconds; defaults to the scenario's ``sim.max_time``.
    model : Model, optional
        The plant; by default the controller's ``model``.
    input_delay : float, optional
        Seconds the plant's drive takes to apply each input (:class:`~linmpc.control.delay.
        Commands`; the logged input of a step is the one in effect at its middle); by default
        the scenario's ``[robot] input_delay``.
    """
    if model is None:
        model = controller.model
    sc = plan.scenario
    dt = plan.reference.dt
    n_steps = _steps(sc.max_time if max_time is None else max_time, dt)
    if (
        isinstance(substeps, bool)
        or not isinstance(substeps, int | np.integer)
        or not 1 <= substeps <= defaults.MAX_SUBSTEPS
    ):
        raise ConfigError(
            f"substeps must be a whole number from 1 to {defaults.MAX_SUBSTEPS}, got {substeps!r}"
        )
    fractions = np.arange(1, substeps + 1) / substeps
    delay = sc.input_delay if input_delay is None else float(input_delay)
    drive = Commands(model, delay) if delay > 0 else None

    state = model.initial_state(sc.start)
    nx, nu = model.nx, model.nu
    times, states, controls, records, samples = [0.0], [state.copy()], [], [], [state.copy()]
    loop_times: list[float] = []
    cache: dict[tuple[bool, ...], ObstacleSet] = {}
    reached, t_goal, termination = False, None, "timeout"
    goal = np.asarray(sc.goal)
    for k in range(n_steps):
        t = k * dt
        key = tuple(s.t0 <= t + 1e-9 for s in plan.surprises)
        if key not in cache:
            cache[key] = ObstacleSet(visible_obstacles(plan, t))
        started = time.perf_counter()
        beside = getattr(controller, "beside_time_s", 0.0)
        u, rec = controller.step(state, t, cache[key])
        # What a real loop runs beside the step (a replan, simulated in it) is not its time.
        beside = getattr(controller, "beside_time_s", 0.0) - beside
        loop_times.append(time.perf_counter() - started - beside)
        u = np.asarray(u, dtype=float)
        if drive is None:
            sub = model.plant_step(
                np.broadcast_to(state, (substeps, nx)),
                np.broadcast_to(u, (substeps, nu)),
                fractions * dt,
            )
        else:  # the drive applies u later: what it was sent before drives it meanwhile
            drive.send(t, u)
            sub = np.array([drive.ahead(state, t, t + f * dt) for f in fractions])
            u = drive.in_effect(t + 0.5 * dt)
        samples.extend(sub)
        state = sub[-1].copy()
        times.append(t + dt)
        states.append(state.copy())
        controls.append(u.copy())
        records.append(rec)
        speed = model.velocities(state, u)[0]
        if np.hypot(*(state[:2] - goal)) <= sc.goal_tolerance and abs(speed) <= defaults.REST_SPEED:
            reached, t_goal, termination = True, t + dt, "reached"
            break
        stop = controller.termination
        if stop:
            termination = str(stop)
            break
    logged = (times, states, controls, records, samples, loop_times)
    return _result(plan, controller, model, logged, (reached, t_goal, termination), fractions)


def _result(
    plan: Plan,
    controller: Controller,
    model: Model,
    logged: tuple[list[Any], ...],
    outcome: tuple[bool, float | None, str],
    fractions: Array,
) -> SimResult:
    """The run of :func:`closed_loop` from what its loop logged: the collisions and clearances
    checked at the plant's samples, and the controller's own account."""
    times, states, controls, records, samples, loop_times = logged
    reached, t_goal, termination = outcome
    dt = plan.reference.dt
    sample_arr = np.asarray(samples)
    sample_t = np.concatenate(
        [[0.0], (np.arange(len(controls))[:, None] * dt + fractions[None, :] * dt).ravel()]
    )
    collisions, min_clear, min_known = clearances(plan, sample_arr[:, :2], sample_t)
    at_fault = collisions_at_fault(plan, sample_arr[:, :2], sample_t) if collisions else 0
    state_arr = np.asarray(states)
    control_arr = np.asarray(controls).reshape(-1, model.nu)
    return SimResult(
        plan,
        np.asarray(times),
        state_arr,
        control_arr,
        records,
        reached,
        t_goal,
        collisions,
        min_clear,
        sample_arr,
        min_known,
        model,
        np.asarray(model.velocities(state_arr[1:], control_arr), dtype=float).reshape(-1, 2),
        controller.kind,
        controller.solver_name,
        int(controller.config.horizon),
        termination,
        int(controller.replans),
        list(controller.references),
        np.asarray(loop_times),
        [float(v) for v in getattr(controller, "replan_times_s", ())],
        at_fault,
    )


def clearances(
    plan: Plan, points: Array, times: Array, extra: Sequence[Obstacle] = ()
) -> tuple[int, float, float]:
    """The samples that overlap an obstacle, the least clearance to any, and the least to the
    known ones: the known obstacles, the surprises once they have appeared, and ``extra``
    (each from its ``t0`` if it has one). In bounded memory however long the run and however
    many boxes a map has.

    Parameters
    ----------
    plan : Plan
        The planned scenario (its known obstacles, its surprises and the robot's radius).
    points : array (S, 2)
        The robot's positions, metres.
    times : array (S,)
        Their times, seconds.
    extra : sequence of Obstacle
        Further obstacles (another simulator's).
    """
    to_all, to_known = sample_clearances(plan, points, times, extra)
    collisions = int(np.count_nonzero(to_all < 0))
    return collisions, float(to_all.min(initial=np.inf)), float(to_known.min(initial=np.inf))


def sample_clearances(
    plan: Plan, points: Array, times: Array, extra: Sequence[Obstacle] = ()
) -> tuple[Array, Array]:
    """Each sample's clearance (S,) from every obstacle of :func:`clearances` and from the
    known ones alone, metres, the robot's radius taken off (negative: overlapping).

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    points : array (S, 2)
        The robot's positions, metres.
    times : array (S,)
        Their times, seconds.
    extra : sequence of Obstacle
        Further obstacles (another simulator's), each from its ``t0`` if it has one.
    """
    radius = plan.scenario.radius
    to_known = ObstacleSet(plan.known).least_clearance(points, times) - radius
    seen = ObstacleSet([*plan.surprises, *extra])
    to_all = np.minimum(to_known, seen.least_clearance(points, times, seen.since) - radius)
    return to_all, to_known


FAULT_CHUNK = 256
"""Colliding samples whose obstacles are found at once (bounded memory on a map's boxes)."""


def collisions_at_fault(
    plan: Plan, points: Array, times: Array, extra: Sequence[Obstacle] = ()
) -> int:
    """The colliding samples at which the robot moved towards the obstacle it touched: its
    motion into the sample (from the sample before) has a component of more than
    :data:`linmpc.defaults.REST_SPEED` towards the nearest point of the obstacle it overlaps
    most, and it closes on the obstacle (it comes on faster than the obstacle, if that moves,
    goes away). A contact taken at rest, or moving away, or by something faster that overtakes
    the robot, is not the robot's fault.

    Parameters
    ----------
    plan : Plan
        The planned scenario (its known obstacles, its surprises and the robot's radius).
    points : array (S, 2)
        The robot's positions, metres, in time order.
    times : array (S,)
        Their times, seconds.
    extra : sequence of Obstacle
        Further obstacles (another simulator's), each from its ``t0`` if it has one.
    """
    radius = plan.scenario.radius
    every = ObstacleSet([*plan.known, *plan.surprises, *extra])
    since = every.since
    step = np.diff(points, axis=0, prepend=points[:1])
    span = np.diff(times, prepend=times[:1])
    motion = step / np.where(span > 0.0, span, np.inf)[:, None]  # m/s into each sample
    clear = every.least_clearance(points, times, since) - radius
    count = 0
    hits = np.flatnonzero(clear < 0.0)
    for a in range(0, len(hits), FAULT_CHUNK):
        k = hits[a : a + FAULT_CHUNK]
        near = every.near(points[k], times[k], radius)
        _, normal, gap = near.nearest(points[k], times[k])
        seen = times[k, None] + 1e-9 >= since[near.source][None, :]
        touched = np.argmin(np.where(seen, gap, np.inf), axis=1)
        away = normal[np.arange(len(k)), touched]  # unit, from the obstacle to the robot
        towards = -np.einsum("pd,pd->p", motion[k], away)
        members = near.obstacles
        moves = np.array([getattr(members[j], "velocity", (0.0, 0.0)) for j in touched])
        closing = towards + np.einsum("pd,pd->p", moves.reshape(-1, 2), away)
        count += int(np.count_nonzero((towards > defaults.REST_SPEED) & (closing > 0.0)))
    return count
