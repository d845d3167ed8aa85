"""Controllers x scenarios: the ``linmpc bench`` runner and its table.

A controller is ``KIND:SOLVER`` split at the first colon: ``ltv:osqp``, ``ltv:qpsolvers:osqp``
(the LTV tracker on the generic qpsolvers path), ``nmpc:ipopt``. Options in a scenario's ``[mpc]``
table apply to every controller, so the comparison is like for like.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from linmpc import defaults
from linmpc.errors import ConfigError, LinmpcError
from linmpc.metrics import result
from linmpc.obstacles import Box
from linmpc.pipeline import Plan, mpc_config, plan
from linmpc.scenario import load_scenario
from linmpc.sim import SimResult, simulate

DEFAULT_CONTROLLERS = f"ltv:{defaults.SOLVER},nmpc:ipopt"
KINDS = ("ltv", "nmpc")


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of a bench: its kind ("ltv" or "nmpc") and its solver name.

    Attributes
    ----------
    kind : {"ltv", "nmpc"}
        The controller family.
    solver : str
        QP solver name for "ltv"; "ipopt" for "nmpc".
    """

    kind: str
    solver: str

    @property
    def label(self) -> str:
        """``KIND:SOLVER``."""
        return f"{self.kind}:{self.solver}"


def parse_controllers(text: str) -> list[ControllerSpec]:
    """Parse ``"ltv:osqp,nmpc:ipopt"``; each item is split at its first colon.

    Parameters
    ----------
    text : str
        Comma-separated ``kind:solver`` items, e.g. ``"ltv:osqp,nmpc:ipopt"``.

    Raises
    ------
    ConfigError
        An item without a colon, or of an unknown kind.
    """
    specs = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        kind, sep, solver = item.partition(":")
        if not sep or not solver:
            raise ConfigError(f"controller {item!r} must be KIND:SOLVER, e.g. ltv:osqp")
        if kind not in KINDS:
            raise ConfigError(f"controller kind {kind!r} in {item!r} must be one of {KINDS}")
        if kind == "nmpc" and solver != "ipopt":
            raise ConfigError(f"the NMPC solves with Ipopt only: use nmpc:ipopt, not {item!r}")
        specs.append(ControllerSpec(kind, solver))
    if not specs:
        raise ConfigError(f"no controllers in {text!r}")
    return specs


def make_controller(p: Plan, spec: ControllerSpec, horizon: int | None = None) -> Any:
    """Build the controller ``spec`` for a planned scenario (its [mpc] options applied).

    Parameters
    ----------
    p : Plan
        The planned scenario.
    spec : ControllerSpec
        Which controller and solver.
    horizon : int or None
        MPC horizon N; None keeps the scenario's.
    """
    if spec.kind == "nmpc":
        from linmpc.nonlinear import NMPC

        cfg = mpc_config(p.scenario, horizon=horizon)
        return NMPC(p.reference, cfg, boxes=any(isinstance(ob, Box) for ob in p.known))
    from linmpc.tracker import LTVTracker

    return LTVTracker(p.reference, mpc_config(p.scenario, solver=spec.solver, horizon=horizon))


def run_one(
    p: Plan, spec: ControllerSpec, horizon: int | None = None
) -> tuple[SimResult, dict[str, Any]]:
    """Simulate one controller on one planned scenario; return the run and its result JSON.

    Parameters
    ----------
    p : Plan
        The planned scenario.
    spec : ControllerSpec
        Which controller and solver.
    horizon : int or None
        MPC horizon N; None keeps the scenario's.
    """
    controller = make_controller(p, spec, horizon)
    sim = simulate(p, controller)
    res = result(sim)
    return sim, res


def run_bench(
    scenarios: Sequence[str | Path],
    controllers: Sequence[ControllerSpec],
    *,
    horizon: int | None = None,
    progress: bool = True,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    done: Sequence[dict[str, Any]] = (),
    workers: int | None = None,
    scheduler: str | None = None,
) -> tuple[list[dict[str, Any]], dict[str, dict[str, SimResult]]]:
    """Every controller on every scenario, skipping the runs already in ``done``.

    Parameters
    ----------
    scenarios : sequence of paths
        Scenario files.
    controllers : sequence of ControllerSpec
    horizon : int, optional
        Overrides each scenario's horizon.
    progress : bool
        Show a tqdm progress bar when tqdm is installed.
    on_result : callable, optional
        Called with each result as soon as it is finished (to save progress).
    done : sequence of dict
        Results of an earlier, interrupted bench: a run whose scenario, controller, solver and
        horizon match one of them is not run again, and that result is returned in its place.
    workers, scheduler : optional
        Run through Dask (see :func:`linmpc.sweep.run_sweep`): a LocalCluster of ``workers``,
        or the scheduler at that address. The results are the same, timings aside; the runs'
        simulations stay on the workers, so ``sims`` is then empty.

    Returns
    -------
    results : list of dict
        One result JSON per run, scenario by scenario.
    sims : dict
        ``sims[scenario_name][controller_label]`` for the runs made now, for the plots.
    """
    from linmpc.sweep import Task, engine, progress_bar

    finished = {run_key(r): r for r in done}
    slots: list[dict[str, Any] | None] = []
    tasks = []
    for path in scenarios:
        sc = load_scenario(path)
        n = mpc_config(sc, horizon=horizon).horizon
        for spec in controllers:
            earlier = finished.get((sc.name, spec.kind, spec.solver, n))
            slots.append(earlier)
            if earlier is None:
                tasks.append(Task(str(len(slots) - 1), str(path), spec.label, horizon))
    # One path for every engine; only in-process do the runs come back whole, for the plots.
    in_process = workers is None and scheduler is None
    sims: dict[str, dict[str, SimResult]] = {}
    bar = progress_bar(len(tasks), progress, "bench")
    for out in engine(tasks, workers, scheduler, fn=_BenchRun(keep_sim=in_process)):
        res = out["result"]
        slots[int(out["slot"])] = res
        if "sim" in out:
            sims.setdefault(res["scenario"], {})[out["label"]] = out["sim"]
        if on_result is not None:
            on_result(res)
        if bar is not None:
            bar.set_postfix_str(f"{res['scenario']} {out['label']}")
            bar.update(1)
    if bar is not None:
        bar.close()
    return [r for r in slots if r is not None], sims


class _BenchRun:
    """A bench task: plan its scenario and run its controller (:func:`run_one`); returns the
    task's slot, the result JSON and, when ``keep_sim``, the run itself."""

    def __init__(self, keep_sim: bool) -> None:
        self.keep_sim = keep_sim

    def __call__(self, task: Any) -> dict[str, Any]:
        spec = parse_controllers(task.controller)[0]
        sim, res = run_one(plan(load_scenario(task.scenario)), spec, task.horizon)
        out = {"slot": task.key, "label": spec.label, "result": res}
        if self.keep_sim:
            out["sim"] = sim
        return out


def run_key(res: dict[str, Any]) -> tuple[Any, Any, Any, Any]:
    """What identifies a run in a bench: scenario name, controller, solver and horizon.

    Parameters
    ----------
    res : dict
        A result record (see :doc:`/result-json`).
    """
    return res.get("scenario"), res.get("controller"), res.get("solver"), res.get("horizon")


def load_results(path: str | Path) -> list[dict[str, Any]]:
    """The result list an earlier bench wrote with ``--json``, for ``--resume``.

    Parameters
    ----------
    path : str or Path
        The JSON file; a missing file is an empty list.

    Raises
    ------
    ConfigError
        The file is not a JSON list of result objects.
    """
    p = Path(path)
    if not p.exists():
        return []
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{p}: cannot resume from it: {exc}") from None
    if not isinstance(data, list) or not all(
        isinstance(r, dict) and {"scenario", "controller", "solver", "horizon"} <= set(r)
        for r in data
    ):
        raise ConfigError(f"{p}: cannot resume from it: not a JSON list of bench results")
    return data


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table; floats get three significant digits (whole numbers from 1000).

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequences
        The cells, row by row; strings as they are.
    """

    def cell(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def results_table(results: Sequence[dict[str, Any]]) -> str:
    """The bench table: outcome, safety, tracking, energy, step time, speed-up over the NMPC.

    Parameters
    ----------
    results : sequence of dict
        Result records (see :doc:`/result-json`), in run order.
    """
    nmpc_step = {
        r["scenario"]: r["step_time_ms"]["median"] for r in results if r["controller"] == "nmpc"
    }
    header = [
        "scenario",
        "controller",
        "reached",
        "collisions",
        "min clearance m",
        "RMSE m",
        "energy",
        "step median ms",
        "step p95 ms",
        "step max ms",
        "speed-up vs NMPC",
    ]
    rows = []
    for r in results:
        ref = nmpc_step.get(r["scenario"])
        med = r["step_time_ms"]["median"]
        clear = r["min_clearance_m"]
        rows.append(
            [
                r["scenario"],
                f"{r['controller']}:{r['solver']}",
                "yes" if r["reached_goal"] else "no",
                str(r["collisions"]),
                "-" if clear is None else f"{clear:.3f}",
                f"{r['tracking_rmse_m']:.3f}",
                f"{r['energy']:.1f}",
                f"{med:.3f}",
                f"{r['step_time_ms']['p95']:.3f}",
                f"{r['step_time_ms']['max']:.2f}",
                f"{ref / med:.1f}x" if ref and med > 0 else "-",
            ]
        )
    return markdown_table(header, rows)


def check_unique(specs: Sequence[ControllerSpec]) -> None:
    """Refuse a bench that names the same controller twice.

    Parameters
    ----------
    specs : sequence of ControllerSpec
        The parsed ``--controllers`` list.
    """
    labels = [s.label for s in specs]
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise LinmpcError(f"controllers listed twice: {', '.join(sorted(dup))}")
