"""The result JSON of a run (see :doc:`/result-json`) and its summary.

It reads a run's :class:`~linmpc.sim.record.RunRecord` and never the run itself
(:class:`~linmpc.sim.result.SimResult`): the run calls its report, as python-control's time
responses call their plots. The file is written by :func:`linmpc.io.write_json`."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from importlib import metadata
from typing import TYPE_CHECKING, Any

import numpy as np

from linmpc import defaults

if TYPE_CHECKING:
    from linmpc.sim.record import RunRecord

RESULT_KEYS = (
    "scenario",
    "controller",
    "solver",
    "horizon",
    "dt",
    "reached_goal",
    "time_to_goal_s",
    "steps",
    "collisions",
    "collisions_at_fault",
    "min_clearance_m",
    "min_known_clearance_m",
    "tracking_rmse_m",
    "max_tracking_error_m",
    "contour_rmse_m",
    "max_contour_error_m",
    "lag_rmse_m",
    "energy",
    "path_length_m",
    "max_abs_v",
    "max_abs_w",
    "reversals",
    "w_sign_changes_max",
    "limit_violation",
    "step_time_ms",
    "solve_time_ms",
    "fill_time_ms",
    "status_counts",
    "termination",
    "replans",
    "replan_time_ms",
    "missed_periods",
    "final_state",
    "errors",
    "plan_time_s",
    "load_time_s",
    "versions",
)
TIMING_KEYS = (
    "step_time_ms",
    "solve_time_ms",
    "fill_time_ms",
    "plan_time_s",
    "load_time_s",
    "replan_time_ms",
    "missed_periods",
)
"""Keys that change from run to run; everything else is deterministic."""

_TOLERANCE = 1e-6  # m or m/s: solver tolerance, not a violation
VERSIONED = ("linmpc", "numpy", "scipy", "osqp", "qpsolvers", "piqp", "proxsuite", "casadi")
"""Packages whose versions a result records (those installed)."""


def versions() -> dict[str, str]:
    """Versions of the packages in :data:`VERSIONED` that are installed here."""
    found = {}
    for name in VERSIONED:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return found


def error_counts(records: list[Any]) -> dict[str, int]:
    """How often each distinct solver error occurred, over a run's step records.

    Parameters
    ----------
    records : list
        Step records with an ``error`` attribute (None when the step had none).
    """
    counts = Counter(rec.error for rec in records if getattr(rec, "error", None))
    return dict(sorted(counts.items()))


def _stats_ms(seconds: list[float]) -> dict[str, float]:
    if not seconds:
        return {"median": 0.0, "p95": 0.0, "max": 0.0}
    ms = 1e3 * np.asarray(seconds, dtype=float)
    return {
        "median": float(np.median(ms)),
        "p95": float(np.percentile(ms, 95)),
        "max": float(ms.max()),
    }


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def kinetic_energy(v: Any, mass: float = defaults.MASS) -> Any:
    """The paper's kinetic energy ``kE = m v^2 / 2`` in joules; ``v^2`` for its 2 kg robot.

    Parameters
    ----------
    v : float or array
        Forward speed in m/s.
    mass : float
        Robot mass in kg; the paper's 2 kg by default.
    """
    return 0.5 * mass * np.square(v)


ENERGY_UNIT = "m^2/s"
"""The unit of a run's ``energy`` (:func:`energy`)."""


def energy(v: Any, dt: float) -> float:
    """The ``energy`` of a run in m^2/s: the paper's kinetic energy for its 2 kg robot,
    ``kE = v^2``, summed over the run, ``sum(v_k^2) dt``. This is what the MPC's energy weight
    penalises, so runs compare whatever robot mass a scenario gives. At constant speed over a
    distance L in a time T it is ``L^2 / T``, and no speed profile does better
    (``distance ** 2 / duration`` at constant speed).

    Parameters
    ----------
    v : array (K,)
        Forward speed over each control step, m/s.
    dt : float
        Control step in seconds.
    """
    return float(np.sum(kinetic_energy(np.asarray(v, dtype=float))) * dt)


def _reference_in_force(sim: RunRecord) -> tuple[list[Any], np.ndarray]:
    """The references of a run with their start times, and the index of the one in force at
    each control step time."""
    refs = sim.references or [(0.0, sim.plan.reference)]
    starts = np.array([t0 for t0, _ in refs])
    which = np.maximum(np.searchsorted(starts, sim.times + 1e-9, side="right") - 1, 0)
    return list(refs), which


def path_errors(sim: RunRecord) -> tuple[np.ndarray, np.ndarray]:
    """Tracking measured without the clock, per control step: the distance in metres from the
    robot to the path of the reference in force (the contouring error), and the lag, metres
    along that path from the robot's nearest point to where the reference is at the same time
    (positive: behind).

    Parameters
    ----------
    sim : RunRecord
        A closed-loop run.
    """
    from linmpc.reference.progress import Path

    refs, which = _reference_in_force(sim)
    pos = sim.states[:, :2]
    contour = np.zeros(len(pos))
    lag = np.zeros(len(pos))
    for i, (t0, ref) in enumerate(refs):
        steps = np.flatnonzero(which == i)
        if not steps.size:
            continue
        path = Path(ref.states[:, :2])
        # Metres along the path of each reference sample (a stop adds none).
        along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(ref.states[:, :2], axis=0).T))]
        k = np.clip(np.round((sim.times[steps] - t0) / ref.dt).astype(int), 0, len(along) - 1)
        for chunk in np.array_split(np.arange(steps.size), max(1, steps.size // 256)):
            theta, contour[steps[chunk]] = path.nearest(pos[steps[chunk]])
            lag[steps[chunk]] = along[k[chunk]] - theta
    return contour, lag


def reference_positions(sim: RunRecord) -> np.ndarray:
    """The reference's (x, y) in force at each control step time, (K + 1, 2) metres: the
    latest one after a replan, on its own clock.

    Parameters
    ----------
    sim : RunRecord
        A closed-loop run.
    """
    refs, which = _reference_in_force(sim)
    return np.array(
        [refs[i][1].state_at(t - refs[i][0])[:2] for i, t in zip(which, sim.times, strict=True)]
    )


def tracking_errors(sim: RunRecord) -> np.ndarray:
    """Position error in metres against the reference in force at the same time (the latest
    one after a replan), per control step.

    Parameters
    ----------
    sim : RunRecord
        A closed-loop run.
    """
    return np.asarray(np.linalg.norm(sim.states[:, :2] - reference_positions(sim), axis=1))


def result(
    sim: RunRecord,
    *,
    controller: str | None = None,
    solver: str | None = None,
    horizon: int | None = None,
) -> dict[str, Any]:
    """The result object of one run, every key of :doc:`/result-json` present.

    The controller, solver and horizon are the run's own (see
    :class:`~linmpc.sim.result.SimResult`); give them only to report something else.

    Parameters
    ----------
    sim : RunRecord
        The run.
    controller : str, optional
        "ltv" or "nmpc" (default: the run's).
    solver : str, optional
        The solver as named, e.g. "osqp", "qpsolvers:osqp", "ipopt" (default: the run's).
    horizon : int, optional
        N (default: the run's).
    """
    sc = sim.plan.scenario
    dt = sim.plan.reference.dt
    vel = sim.velocities
    err = tracking_errors(sim)
    contour, lag = path_errors(sim)
    r = sc.radius
    pos = sim.samples[:, :2]
    x0, y0, x1, y1 = sc.bounds
    arena_excess = max(
        float(np.max(x0 + r - pos[:, 0])),
        float(np.max(pos[:, 0] - (x1 - r))),
        float(np.max(y0 + r - pos[:, 1])),
        float(np.max(pos[:, 1] - (y1 - r))),
    )
    max_v = float(np.abs(vel[:, 0]).max(initial=0.0))
    max_w = float(np.abs(vel[:, 1]).max(initial=0.0))
    model = sim.model or sc.model
    own = model.violation(sim.states, sim.controls, dt, sc.v_max, sc.w_max)
    violation = max(0.0, max_v - sc.v_max, max_w - sc.w_max, arena_excess, own)
    counts = Counter(rec.status for rec in sim.records)
    for rec in sim.records:
        if rec.fallback is not None:
            counts[rec.fallback] += 1
    reversals, flips = calmness(sim)
    return {
        "scenario": sc.name,
        "controller": sim.controller if controller is None else controller,
        "solver": sim.solver if solver is None else solver,
        "horizon": int(sim.horizon if horizon is None else horizon),
        "dt": float(dt),
        "reached_goal": bool(sim.reached_goal),
        "time_to_goal_s": sim.time_to_goal_s,
        "steps": len(sim.records),
        "collisions": int(sim.collisions),
        "collisions_at_fault": int(sim.collisions_at_fault),
        "min_clearance_m": _finite_or_none(sim.min_clearance_m),
        "min_known_clearance_m": _finite_or_none(sim.min_known_clearance_m),
        "tracking_rmse_m": float(np.sqrt(np.mean(err**2))),
        "max_tracking_error_m": float(err.max()),
        "contour_rmse_m": float(np.sqrt(np.mean(contour**2))),
        "max_contour_error_m": float(contour.max()),
        "lag_rmse_m": float(np.sqrt(np.mean(lag**2))),
        "energy": energy(vel[:, 0], dt),
        "path_length_m": sim.plan.path_length,
        "max_abs_v": max_v,
        "max_abs_w": max_w,
        "reversals": reversals,
        "w_sign_changes_max": flips,
        "limit_violation": violation if violation > _TOLERANCE else 0.0,
        "step_time_ms": _stats_ms([rec.step_time_s for rec in sim.records]),
        "solve_time_ms": _stats_ms([rec.solve_time_s for rec in sim.records]),
        "fill_time_ms": _stats_ms([rec.fill_time_s for rec in sim.records]),
        "status_counts": dict(sorted(counts.items())),
        "termination": sim.termination,
        "replans": int(sim.replans),
        "replan_time_ms": _replan_stats(sim.replan_times_s),
        "missed_periods": missed_periods(sim),
        "final_state": [float(v) for v in model.pose(sim.states[-1])],
        "errors": error_counts(sim.records),
        "plan_time_s": float(sim.plan.plan_time_s),
        "load_time_s": float(sim.plan.scenario.load_time_s),
        "versions": versions(),
    }


def missed_periods(sim: RunRecord) -> int:
    """The control periods the loop missed: a step, replanning included, that took longer
    than ``dt`` missed every period boundary it ran past (0.25 s at dt = 0.1 s: two; the robot
    got no new command for them). From the run's ``loop_times_s``; a run rebuilt from a log has
    only its records' step times.

    Parameters
    ----------
    sim : RunRecord
        The run.
    """
    loop = sim.loop_times_s
    if len(loop) != len(sim.records):
        loop = np.array([rec.step_time_s for rec in sim.records])
    periods = np.asarray(loop, dtype=float) / sim.plan.reference.dt
    return int(np.maximum(np.ceil(periods) - 1.0, 0.0).sum())


def _replan_stats(times_s: Sequence[float]) -> dict[str, float] | None:
    """Median and largest replan time in ms, or None without replans."""
    if not len(times_s):
        return None
    ms = 1e3 * np.asarray(times_s, dtype=float)
    return {"median": float(np.median(ms)), "max": float(ms.max())}


def calmness(sim: RunRecord) -> tuple[int, int]:
    """How calmly a run drove: the control steps driven backwards (v < -0.05 m/s), and the most
    sign changes of the turn rate w (where ``abs(w) > 0.05`` rad/s) within any one second.

    Parameters
    ----------
    sim : RunRecord
        A closed-loop run.
    """
    v, w = sim.velocities[:, 0], sim.velocities[:, 1]
    sign = np.sign(np.where(np.abs(w) > 0.05, w, 0.0))
    turning = np.flatnonzero(sign)
    flips = turning[1:][np.diff(sign[turning]) != 0]
    per_s = round(1.0 / sim.plan.reference.dt)
    counts = np.searchsorted(flips, np.arange(len(w)) + per_s) - np.searchsorted(
        flips, np.arange(len(w))
    )
    return int(np.sum(v < -0.05)), int(counts.max(initial=0))


CHATTER = 3
"""Sign changes of w within one second from which :func:`summary` warns that a run chatters."""


def summary(res: dict[str, Any]) -> str:
    """A few human-readable lines about one result: outcome, safety, tracking, energy, step
    and solver times, statuses.

    Parameters
    ----------
    res : dict
        A result JSON object (:func:`result`).
    """
    reached = (
        f"reached the goal in {res['time_to_goal_s']:.1f} s"
        if res["reached_goal"]
        else f"did NOT reach the goal ({res['termination']})"
    )
    if res["replans"]:
        reached += f", {res['replans']} replan{'s' if res['replans'] > 1 else ''}"
    replanning = res.get("replan_time_ms")
    clear = res["min_clearance_m"]
    clear_text = "n/a" if clear is None else f"{clear:.3f} m"
    lines = [
        f"{res['scenario']}: {res['controller']}:{res['solver']} N={res['horizon']} {reached} "
        f"({res['steps']} steps)",
        f"  collisions {res['collisions']} ({res.get('collisions_at_fault', 0)} at fault), "
        f"min clearance {clear_text}, "
        f"limit violation {res['limit_violation']:.2g}",
        f"  tracking RMSE {res['tracking_rmse_m']:.3f} m "
        f"(max {res['max_tracking_error_m']:.3f} m); to the path RMSE "
        f"{res['contour_rmse_m']:.3f} m (max {res['max_contour_error_m']:.3f} m), lag RMSE "
        f"{res['lag_rmse_m']:.3f} m",
        f"  energy {res['energy']:.1f} {ENERGY_UNIT} (sum of v^2 dt), path "
        f"{res['path_length_m']:.1f} m",
        f"  step time median {res['step_time_ms']['median']:.3f} ms, p95 "
        f"{res['step_time_ms']['p95']:.3f} ms, max {res['step_time_ms']['max']:.3f} ms; "
        f"solver median {res['solve_time_ms']['median']:.3f} ms",
        f"  status {res['status_counts']}",
    ]
    flips = res.get("w_sign_changes_max", 0)
    if flips >= CHATTER:
        lines.insert(
            2,
            f"  WARNING: the run chatters: {flips} sign changes of w within one second "
            f"(calm runs have at most {CHATTER - 1}), {res.get('reversals', 0)} steps backwards",
        )
    if replanning:
        lines.insert(
            -1,
            f"  replan time median {replanning['median']:.1f} ms, max {replanning['max']:.1f} "
            f"ms; control periods missed {res['missed_periods']}",
        )
    return "\n".join(lines)
