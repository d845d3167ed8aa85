"""Sweeps: the product of scenarios, controllers, horizons and setting overrides, one task per
run, in-process or on a Dask cluster, with the same code path per task (see :doc:`/sweeps`).

A sweep file (TOML)::

    [sweep] scenarios = ["examples/scenarios/*.toml", "paper"]   # files, globs, shipped names
    generated = { count = 20, seed = 0 }                 # optional: linmpc.scenarios.generate
    scenarios controllers = ["ltv:osqp", "ltv:piqp"] horizons = [10, 20] run_time_limit = 300.0
    # wall-clock seconds per run [grid]                                               # every
    combination of these "mpc.energy_weight" = [0.05, 0.1] "navigation.replan" = ["off", "blocked"]

The results table has one row per run: every result-JSON key (nested ones flattened as
``step_time_ms.median``), the overrides as columns, the task's id and an ``error`` column,
empty unless the run raised or ran out of time.
"""

from __future__ import annotations

import glob
import itertools
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from linmpc import defaults
from linmpc.errors import LinmpcError, ScenarioError
from linmpc.experiments.executor import engine, progress_bar
from linmpc.experiments.tasks import Task, run_row
from linmpc.io import check_table, read_table, write_table
from linmpc.scenarios.factory import parse_controllers
from linmpc.scenarios.files import KEYS, SECTIONS, read_toml, shipped_scenarios
from linmpc.scenarios.generate import random_scenario

RESULT_FLUSH_S = 2.0  # seconds between rewrites of the results table


# The sweep file -------------------------------------------------------------------------------
def load_sweep(path: str | Path) -> list[Task]:
    """The tasks of a sweep file (see the module's documentation).

    Parameters
    ----------
    path : str or Path
        The sweep TOML file; relative scenario paths are relative to it.

    Raises
    ------
    ScenarioError
        A missing or malformed key, naming the file and the field.
    """
    p = Path(path)
    return tasks_from(read_toml(p, "sweep"), source=str(p), base=p.parent)


def tasks_from(
    data: Mapping[str, Any], *, source: str = "<sweep>", base: Path | None = None
) -> list[Task]:
    """The tasks a parsed sweep mapping names.

    Parameters
    ----------
    data : mapping
        ``[sweep]`` and optionally ``[grid]`` and ``[[list]]``.
    source : str
        For error messages.
    base : Path, optional
        Folder that relative scenario paths start from.
    """

    def error(msg: str) -> ScenarioError:
        return ScenarioError(f"{source}: {msg}")

    unknown = sorted(set(data) - {"sweep", "grid", "list"})
    if unknown:
        raise error(f"unknown table {unknown[0]}; allowed: grid, list, sweep")
    sw = data.get("sweep")
    if not isinstance(sw, Mapping):
        raise error("missing [sweep] table")
    allowed = {"scenarios", "generated", "controllers", "horizons", "run_time_limit"}
    extra = sorted(set(sw) - allowed)
    if extra:
        raise error(f"unknown key sweep.{extra[0]}; allowed: {', '.join(sorted(allowed))}")
    scenarios: list[str | dict[str, Any]] = []
    for item in _strings(sw.get("scenarios", []), "sweep.scenarios", error):
        scenarios.extend(_expand(item, base, error))
    gen = sw.get("generated")
    if gen is not None:
        if not isinstance(gen, Mapping) or set(gen) - {"count", "seed"}:
            raise error(f"sweep.generated must be {{count = N, seed = S}}, got {gen!r}")
        count, seed = gen.get("count", 0), gen.get("seed", 0)
        if not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in (count, seed)
        ):
            raise error(f"sweep.generated count and seed must be integers >= 0, got {gen!r}")
        _within_runs(count, "sweep.generated.count", error)
        rng = np.random.default_rng(seed)
        for i in range(count):
            scenario = random_scenario(rng)
            scenario["name"] = f"generated-{seed}-{i}"
            scenarios.append(scenario)
    if not scenarios:
        raise error("the sweep names no scenarios (sweep.scenarios, sweep.generated)")
    controllers = _strings(sw.get("controllers", ["ltv:osqp"]), "sweep.controllers", error)
    try:
        for c in controllers:
            parse_controllers(c)
    except LinmpcError as exc:
        raise error(f"sweep.controllers: {exc}") from None
    horizons = sw.get("horizons", [None])
    if not isinstance(horizons, list) or not all(
        h is None or (isinstance(h, int) and not isinstance(h, bool) and h >= 1) for h in horizons
    ):
        raise error(f"sweep.horizons must be a list of integers >= 1, got {horizons!r}")
    limit = sw.get("run_time_limit", math.inf)
    if isinstance(limit, bool) or not isinstance(limit, int | float) or not limit > 0:
        raise error(f"sweep.run_time_limit must be seconds > 0, got {limit!r}")
    settings = _settings(data, error)
    runs = len(scenarios) * len(controllers) * len(horizons) * len(settings)
    _within_runs(runs, "the runs (scenarios x controllers x horizons x settings)", error)
    tasks = []
    for scenario, controller, horizon, overrides in itertools.product(
        scenarios, controllers, horizons, settings
    ):
        name = scenario if isinstance(scenario, str) else scenario["name"]
        key = json.dumps([str(name), controller, horizon, overrides], sort_keys=True)
        tasks.append(Task(key, scenario, controller, horizon, dict(overrides), float(limit)))
    return tasks


def _strings(value: Any, field: str, error: Callable[[str], ScenarioError]) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise error(f"{field} must be a list of strings, got {value!r}")
    return list(value)


def _expand(item: str, base: Path | None, error: Callable[[str], ScenarioError]) -> list[str]:
    """A file, a glob (sorted) or a shipped scenario's name."""
    if item in shipped_scenarios():
        return [item]
    pattern = item if base is None or Path(item).is_absolute() else str(base / item)
    found = sorted(glob.glob(pattern))
    if not found:
        raise error(f"sweep.scenarios: {item!r} matches no file and no shipped scenario")
    return found


def _settings(
    data: Mapping[str, Any], error: Callable[[str], ScenarioError]
) -> list[dict[str, Any]]:
    """The override sets: the grid's product, then the list's entries (one empty set if none)."""
    sets: list[dict[str, Any]] = []
    grid = data.get("grid", {})
    if not isinstance(grid, Mapping):
        raise error(f"[grid] must be a table of lists, got {grid!r}")
    for key, values in grid.items():
        _check_key(key, error)
        if not isinstance(values, list) or not values:
            raise error(f"grid.{key} must be a non-empty list of values, got {values!r}")
    if grid:
        names = list(grid)
        _within_runs(math.prod(len(v) for v in grid.values()), "the [grid]'s product", error)
        sets += [
            dict(zip(names, combo, strict=True)) for combo in itertools.product(*grid.values())
        ]
    for i, entry in enumerate(data.get("list", [])):
        if not isinstance(entry, Mapping):
            raise error(f"list[{i}] must be a table of overrides, got {entry!r}")
        for key in entry:
            _check_key(key, error)
        sets.append(dict(entry))
    return sets or [{}]


def _within_runs(count: int, what: str, error: Callable[[str], ScenarioError]) -> None:
    """Refuse, before any is made, more runs than :data:`linmpc.defaults.MAX_SWEEP_RUNS`."""
    if count > defaults.MAX_SWEEP_RUNS:
        raise error(
            f"{what}: {count} runs, at most {defaults.MAX_SWEEP_RUNS} "
            "(linmpc.defaults.MAX_SWEEP_RUNS); split the sweep"
        )


def _check_key(key: str, error: Callable[[str], ScenarioError]) -> None:
    section, dot, name = key.partition(".")
    if not dot or section not in SECTIONS or not name:
        raise error(f"override {key!r} must be mpc.KEY or navigation.KEY")
    known = KEYS[section]
    if name not in known:
        raise error(f"override {key!r}: no such key; allowed: {', '.join(sorted(known))}")


# Running --------------------------------------------------------------------------------------
def run_sweep(
    tasks: Sequence[Task],
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``tasks`` and write their rows to ``out`` (CSV, or Parquet for a ``.parquet`` name).

    The table is rewritten atomically every few seconds as rows come in, so an interrupted
    sweep keeps what it finished; with ``resume`` the rows already in ``out`` are kept and their
    tasks skipped.

    Parameters
    ----------
    tasks : sequence of Task
        What to run.
    out : str or Path
        The results table.
    workers : int, optional
        Start a Dask ``LocalCluster`` of this many single-threaded worker processes.
    scheduler : str, optional
        The address of an existing Dask scheduler, e.g. ``tcp://127.0.0.1:8786``.
    resume : bool
        Keep the finished rows of ``out`` and run only the other tasks.
    progress : bool
        Show a progress bar (tqdm, if installed).
    on_row : callable, optional
        Called with every row as it arrives.

    Returns
    -------
    list of dict
        The rows, in task order.
    """
    check_table(out)
    order = {t.key: i for i, t in enumerate(tasks)}
    done: dict[str, dict[str, Any]] = {}
    if resume and Path(out).exists():
        done = {r["task"]: r for r in read_table(out) if r.get("task") in order}
    todo = [t for t in tasks if t.key not in done]
    last = time.perf_counter()
    bar = progress_bar(len(todo), progress, "sweep")
    failures = 0
    for row in engine(todo, workers, scheduler, fn=run_row):
        done[row["task"]] = row
        failures += bool(row.get("error"))
        if bar is not None:
            bar.set_postfix_str(
                f"{row.get('scenario', '')} {row.get('controller', '')}, {failures} failed"
            )
            bar.update(1)
        if on_row is not None:
            on_row(row)
        if time.perf_counter() - last > RESULT_FLUSH_S:
            write_table(out, _ordered(done, order))
            last = time.perf_counter()
    if bar is not None:
        bar.close()
    rows = _ordered(done, order)
    write_table(out, rows)
    return rows


def _ordered(done: Mapping[str, dict[str, Any]], order: Mapping[str, int]) -> list[dict[str, Any]]:
    return sorted(done.values(), key=lambda r: order.get(r["task"], len(order)))
