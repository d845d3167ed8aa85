"""A run made elsewhere (another simulator, a real robot) scored as linmpc scores its own
(:func:`from_log`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.errors import ConfigError
from linmpc.models import Model
from linmpc.obstacles import ObstacleSet
from linmpc.scenarios.planning import Plan
from linmpc.sim.loop import clearances, collisions_at_fault, sample_clearances
from linmpc.sim.result import SimResult

Array = NDArray[np.float64]

JITTER = 0.25
"""How far a logged period may be from the plan's control period, as a share of it: a real
robot's timestamps jitter by a few milliseconds (as :meth:`linmpc.LTVTracker.step` allows)."""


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
    obstacles: Any = (),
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
        Seconds of each logged state, from 0, one control period apart within
        :data:`JITTER` of it. The tracking errors are measured at these times; the energy
        sums ``v^2`` over the plan's control period.
    states : array (K + 1, nx)
        The measured states of the model ((x, y, theta) for the unicycle), metres, radians;
        (K + 1, nx, 1), states as column vectors, is taken too.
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
    obstacles : sequence, optional
        Obstacles of the other simulator beyond the plan's known ones and surprises: obstacle
        objects for the whole run (each counted from its ``t0``, if it has one), or one entry
        per logged state (or per control) of any form :meth:`linmpc.LTVTracker.step` takes
        (an array, a list, a ``LaserScan``, ``None``, ...), each counted from its state's time
        to the next (moving discs as rows placed at that time): what a sensor saw, step by
        step.
    controller, solver : str
        What ran, for the result ("external" by default).
    horizon : int
        Its horizon N, if it has one.

    Raises
    ------
    ConfigError
        ``plan`` is no Plan, ``model`` no Model; arrays of the wrong shape or of non-finite
        values; fewer than two logged states; or times that do not start at 0 or are further
        than :data:`JITTER` from one control period apart.
    """
    if not isinstance(plan, Plan):
        raise ConfigError(
            f"from_log scores a run against a Plan (linmpc.plan, linmpc.plan_path), got "
            f"{type(plan).__name__}"
        )
    model = plan.scenario.model if model is None else model
    if not isinstance(model, Model):
        raise ConfigError(f"model must be a linmpc Model, got {type(model).__name__}")
    t = _checked("times", times, (-1,))
    if len(t) < 2:
        raise ConfigError(
            f"times must hold at least two logged states (one control step), got {len(t)}"
        )
    x = _checked("states", _columns_as_rows(states), (len(t), model.nx))
    u = _checked("controls", controls, (len(t) - 1, model.nu))
    _check_clock(t, plan.reference.dt)
    if samples is None:
        pts, pts_t = x[:, :2], t
    else:
        pts = _checked("samples", samples, (-1, -1))[:, :2]
        if sample_times is None:
            raise ConfigError("samples need their sample_times")
        pts_t = _checked("sample_times", sample_times, (len(pts),))
    if isinstance(obstacles, np.ndarray):  # rows for the whole run: (n, 3) discs, ...
        obstacles = list(ObstacleSet(obstacles))
    if _per_step(obstacles, len(t)):
        collisions, min_clear, min_known, at_fault = _scored_per_step(
            plan, pts, pts_t, t, obstacles
        )
    else:
        collisions, min_clear, min_known = clearances(plan, pts, pts_t, obstacles)
        at_fault = collisions_at_fault(plan, pts, pts_t, obstacles) if collisions else 0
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
        collisions_at_fault=at_fault,
    )


def _check_clock(t: Array, dt: float) -> None:
    """Logged times start at 0 and are one control period ``dt`` apart, within
    :data:`JITTER` of it; a ConfigError otherwise."""
    periods = np.diff(t)
    if t[0] != 0.0 or np.abs(periods - dt).max() > JITTER * dt:
        worst = float(periods[np.argmax(np.abs(periods - dt))])
        raise ConfigError(
            f"times must start at 0 and be one control period ({dt:g} s) apart, within "
            f"{JITTER:.0%} of it (a clock's jitter); got {t[0]:g} s first and a period of "
            f"{worst:g} s"
        )


def _per_step(obstacles: Sequence[Any], states: int) -> bool:
    """Whether ``obstacles`` is one entry per logged state or control (anything but a run's
    own obstacle objects: an array, a list, None, a set, a scan), or obstacles for the whole
    run; a ConfigError when it is per step but of neither length."""
    from linmpc.obstacles import Box, Circle, Polygon

    if not len(obstacles):
        return False
    if all(isinstance(ob, Circle | Box | Polygon) for ob in obstacles):
        return False
    if len(obstacles) not in (states, states - 1):
        raise ConfigError(
            f"obstacles per step must be one entry per logged state ({states}) or per control "
            f"({states - 1}), got {len(obstacles)}"
        )
    return True


def _scored_per_step(
    plan: Plan, pts: Array, pts_t: Array, t: Array, obstacles: Sequence[Any]
) -> tuple[int, float, float, int]:
    """The collisions, least clearances and collisions at fault of samples ``pts`` at
    ``pts_t``, each against the plan's obstacles and those logged for its step (the last
    state at or before it)."""
    radius = plan.scenario.radius
    to_all, to_known = sample_clearances(plan, pts, pts_t)
    step = np.clip(np.searchsorted(t, pts_t + 1e-9, side="right") - 1, 0, len(obstacles) - 1)
    sets = []
    for k, seen in enumerate(obstacles):
        mine = np.flatnonzero(step == k)
        try:
            sets.append(ObstacleSet([] if seen is None else seen, float(t[k])))
        except ConfigError as exc:
            raise ConfigError(f"obstacles[{k}]: {exc}") from None
        if mine.size and len(sets[-1]):
            near = sets[-1].least_clearance(pts[mine], pts_t[mine], sets[-1].since)
            to_all[mine] = np.minimum(to_all[mine], near - radius)
    hits = np.flatnonzero(to_all < 0)
    at_fault = 0
    for k in np.unique(step[hits]):
        # The step's samples with the one before, whose motion is none: it is never at fault.
        mine = np.flatnonzero(step == k)
        mine = np.r_[mine[0] - 1, mine] if mine[0] > 0 else mine
        extra = list(sets[k])
        at_fault += collisions_at_fault(plan, pts[mine], pts_t[mine], extra)
    least_known = float(to_known.min(initial=np.inf))
    return int(hits.size), float(to_all.min(initial=np.inf)), least_known, at_fault


def _columns_as_rows(states: ArrayLike) -> ArrayLike:
    """States logged as column vectors, (K + 1, nx, 1), as rows (K + 1, nx); else as given."""
    try:
        arr = np.asarray(states, dtype=float)
    except (TypeError, ValueError):
        return states  # _checked names what is wrong
    return arr[:, :, 0] if arr.ndim == 3 and arr.shape[2] == 1 else arr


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
