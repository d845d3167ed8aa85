"""Closed-loop simulation on the robot model's plant (the exact unicycle by default), with
surprises and sub-sampled collision checks.

:func:`closed_loop` drives the controller it is handed; the front door
:func:`linmpc.simulate` builds the scenario's tracker and its Navigator first. A run's result
JSON and summary come from :mod:`linmpc.metrics`, which never imports this module back.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.controller import Controller
from linmpc.errors import ConfigError
from linmpc.models import Model
from linmpc.obstacles import Obstacle, ObstacleSet

if TYPE_CHECKING:
    from linmpc.pipeline import Plan
    from linmpc.reference import Reference

Array = NDArray[np.float64]


@dataclass
class SimResult:
    """A closed-loop run.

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
        :class:`~linmpc.controller.Controller`).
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

    def result(self) -> dict[str, Any]:
        """The run's result JSON object (see :doc:`/result-json`)."""
        from linmpc.metrics import result

        return result(self)

    def summary(self) -> str:
        """A few lines about the run: outcome, safety, tracking, energy, step times."""
        from linmpc.metrics import summary

        return summary(self.result())

    def to_json(self, path: str | Path | None = None) -> dict[str, Any]:
        """The result JSON object; with ``path``, also written there atomically.

        Parameters
        ----------
        path : str or Path, optional
            Where to write it.
        """
        res = self.result()
        if path is not None:
            from linmpc.io import write_json

            write_json(path, res)
        return res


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


def closed_loop(
    plan: Plan,
    controller: Controller,
    *,
    substeps: int = defaults.COLLISION_SUBSTEPS,
    max_time: float | None = None,
    model: Model | None = None,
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
        :class:`~linmpc.navigator.Navigator` for the scenario's sensing and replanning, as
        :func:`linmpc.simulate` does.
    substeps : int
        Plant samples per control step used for collision and clearance checks.
    max_time : float, optional
        Seconds; defaults to the scenario's ``sim.max_time``.
    model : Model, optional
        The plant; by default the controller's ``model``.
    """
    if model is None:
        model = controller.model
    sc = plan.scenario
    dt = plan.reference.dt
    horizon_t = sc.max_time if max_time is None else float(max_time)
    n_steps = int(np.ceil(horizon_t / dt - 1e-9))
    fractions = np.arange(1, substeps + 1) / substeps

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
        sub = model.plant_step(
            np.broadcast_to(state, (substeps, nx)),
            np.broadcast_to(u, (substeps, nu)),
            fractions * dt,
        )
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
    sample_arr = np.asarray(samples)
    sample_t = np.concatenate(
        [[0.0], (np.arange(len(controls))[:, None] * dt + fractions[None, :] * dt).ravel()]
    )
    collisions, min_clear, min_known = _clearances(plan, sample_arr[:, :2], sample_t)
    state_arr = np.asarray(states)
    control_arr = np.asarray(controls).reshape(-1, nu)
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
    )


def _clearances(
    plan: Plan, points: Array, times: Array, extra: Sequence[Obstacle] = ()
) -> tuple[int, float, float]:
    """The samples that overlap an obstacle, the least clearance to any, and the least to the
    known ones: the known obstacles, the surprises once they have appeared, and ``extra``
    (each from its ``t0`` if it has one). In bounded memory however long the run and however
    many boxes a map has."""
    radius = plan.scenario.radius
    to_known = ObstacleSet(plan.known).least_clearance(points, times) - radius
    seen = ObstacleSet([*plan.surprises, *extra])
    since = [getattr(ob, "t0", 0.0) for ob in seen.obstacles]  # a box is there from 0
    to_all = np.minimum(to_known, seen.least_clearance(points, times, since) - radius)
    collisions = int(np.count_nonzero(to_all < 0))
    return collisions, float(to_all.min(initial=np.inf)), float(to_known.min(initial=np.inf))


def from_log(
    plan: Plan,
    times: ArrayLike,
    states: ArrayLike,
    controls: ArrayLike,
    *,
    records: Sequence[Any] = (),
    model: Model | None = None,
    samples: ArrayLike | None = None,
    sample_times: ArrayLike | None = None,
    obstacles: Sequence[Obstacle] = (),
    controller: str = "external",
    solver: str = "",
    horizon: int = 0,
) -> SimResult:
    """A run made elsewhere (another simulator, a real robot), scored as linmpc scores its
    own: the same :class:`SimResult`, so the same metrics, summary and result JSON
    (:meth:`SimResult.result`, :meth:`SimResult.to_json`) as ``linmpc run`` gives.

    The goal counts as reached at the first logged time the robot is within the scenario's
    goal tolerance and at rest; the tracking error is against the plan's reference on the
    log's clock.

    Parameters
    ----------
    plan : Plan
        The planned scenario the run tracked (:func:`linmpc.plan_path`, :func:`linmpc.plan`).
    times : array (K + 1,)
        Seconds of each logged state, from 0, one control period apart.
    states : array (K + 1, nx)
        The measured states of the model ((x, y, theta) for the unicycle), metres, radians.
    controls : array (K, nu)
        The input applied after each state but the last ((v, w) for the unicycle).
    records : sequence of StepRecord, optional
        The controller's step records, for the step times and statuses.
    model : Model, optional
        The model of ``states`` and ``controls``; the scenario's by default.
    samples : array (S, >= 2), optional
        Denser positions for the collision check (a physics engine's states, say), metres;
        ``states`` by default.
    sample_times : array (S,), optional
        Their times in seconds (needed with ``samples``).
    obstacles : sequence of Obstacle, optional
        Obstacles of the other simulator beyond the plan's known ones and surprises (each
        counted from its ``t0``, if it has one).
    controller, solver : str
        What ran, for the result ("external" by default).
    horizon : int
        Its horizon N, if it has one.

    Raises
    ------
    ConfigError
        Arrays of the wrong shape, of non-finite values, or times that are not one control
        period apart.
    """
    model = plan.scenario.model if model is None else model
    t = _checked("times", times, (-1,))
    x = _checked("states", states, (len(t), model.nx))
    u = _checked("controls", controls, (len(t) - 1, model.nu))
    dt = plan.reference.dt
    if not np.allclose(np.diff(t), dt, atol=1e-6 * max(1.0, dt)):
        raise ConfigError(f"times must be one control period ({dt:g} s) apart")
    if samples is None:
        pts, pts_t = x[:, :2], t
    else:
        pts = _checked("samples", samples, (-1, -1))[:, :2]
        if sample_times is None:
            raise ConfigError("samples need their sample_times")
        pts_t = _checked("sample_times", sample_times, (len(pts),))
    collisions, min_clear, min_known = _clearances(plan, pts, pts_t, obstacles)
    sc = plan.scenario
    near = np.hypot(*(x[1:, :2] - np.asarray(sc.goal)).T) <= sc.goal_tolerance
    velocities = np.asarray(model.velocities(x[1:], u), dtype=float).reshape(-1, 2)
    done = np.flatnonzero(near & (np.abs(velocities[:, 0]) <= defaults.REST_SPEED))
    reached = bool(done.size)
    return SimResult(
        plan,
        t,
        x,
        u,
        list(records),
        reached,
        float(t[done[0] + 1]) if reached else None,
        collisions,
        min_clear,
        x if samples is None else np.asarray(samples, dtype=float),
        min_known,
        model,
        velocities,
        controller,
        solver,
        int(horizon),
        "reached" if reached else "timeout",
        0,
        [(0.0, plan.reference)],
    )


def _checked(name: str, values: ArrayLike, shape: tuple[int, ...]) -> Array:
    """``values`` as a float array of ``shape`` (-1: any), finite, or a ConfigError."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be an array of numbers") from None
    if arr.ndim != len(shape) or any(
        w not in (-1, g) for w, g in zip(shape, arr.shape, strict=True)
    ):
        want = " x ".join("n" if w == -1 else str(w) for w in shape)
        raise ConfigError(f"{name} must have shape ({want}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ConfigError(f"{name} must be finite")
    return arr
