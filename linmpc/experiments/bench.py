"""Controllers x scenarios: the ``linmpc bench`` runner (its table is
:func:`linmpc.experiments.report.results_table`).

Controllers are named ``KIND:SOLVER`` (:func:`linmpc.scenarios.factory.parse_controllers`). Options
in a scenario's ``[mpc]`` table apply to every controller, so the comparison is like for like."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from linmpc.errors import ConfigError
from linmpc.experiments.executor import engine, progress_bar
from linmpc.experiments.tasks import Task
from linmpc.scenarios.factory import ControllerSpec, mpc_config
from linmpc.scenarios.files import load_scenario
from linmpc.sim.result import SimResult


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
        Run through Dask (see :func:`linmpc.experiments.executor.engine`): a LocalCluster of
        ``workers``, or the scheduler at that address. The results are the same, timings aside; the
        runs' simulations stay on the workers, so ``sims`` is then empty.

    Returns
    -------
    results : list of dict
        One result JSON per run, scenario by scenario.
    sims : dict
        ``sims[scenario_name][controller_label]`` for the runs made now, for the plots.
    """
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
    """A bench task: plan its scenario and run its controller (:meth:`Task.run`); returns the
    task's slot, the result JSON and, when ``keep_sim``, the run itself."""

    def __init__(self, keep_sim: bool) -> None:
        self.keep_sim = keep_sim

    def __call__(self, task: Task) -> dict[str, Any]:
        sim, res = task.run()
        out: dict[str, Any] = {"slot": task.key, "label": task.controller, "result": res}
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
