"""Sweeps: the product of scenarios, controllers, horizons and setting overrides, one task per
run, in-process or on a Dask cluster, with the same code path per task (see :doc:`/sweeps`).

A sweep file (TOML)::

    [sweep]
    scenarios = ["examples/scenarios/*.toml", "paper"]   # files, globs, shipped names
    generated = { count = 20, seed = 0 }                 # optional: linmpc.generate scenarios
    controllers = ["ltv:osqp", "ltv:piqp"]
    horizons = [10, 20]
    run_time_limit = 300.0                               # wall-clock seconds per run
    [grid]                                               # every combination of these
    "mpc.energy_weight" = [0.05, 0.1]
    "navigation.replan" = ["off", "blocked"]

The results table has one row per run: every result-JSON key (nested ones flattened as
``step_time_ms.median``), the overrides as columns, the task's id and an ``error`` column,
empty unless the run raised or ran out of time.
"""

from __future__ import annotations

import csv
import glob
import importlib
import io
import itertools
import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from linmpc.errors import LinmpcError, ScenarioError

log = logging.getLogger("linmpc")
RESULT_FLUSH_S = 2.0  # seconds between rewrites of the results table
SECTIONS = ("mpc", "navigation")  # the scenario tables an override may set


@dataclass(frozen=True)
class Task:
    """One run of a sweep.

    Attributes
    ----------
    key : str
        A stable id (scenario, controller, horizon, overrides), for ``--resume``.
    scenario : str or dict
        A scenario file, a shipped scenario's name, or a generated scenario mapping.
    controller : str
        ``KIND:SOLVER``.
    horizon : int or None
        N, or None for the scenario's.
    overrides : dict
        ``section.key`` -> value, for the ``[mpc]`` and ``[navigation]`` tables.
    time_limit : float
        Wall-clock seconds the run may take.
    """

    key: str
    scenario: str | dict[str, Any]
    controller: str
    horizon: int | None
    overrides: dict[str, Any] = field(default_factory=dict)
    time_limit: float = math.inf


class _OutOfTime(Exception):
    pass


class _Deadline:
    """The controller, stopped between two steps once the run's wall-clock budget is spent."""

    def __init__(self, inner: Any, seconds: float) -> None:
        self.inner, self.deadline = inner, time.perf_counter() + seconds
        self.config, self.model = inner.config, inner.model
        self.kind = getattr(inner, "kind", None)
        self.solver_name = getattr(inner, "solver_name", None)

    def step(self, state: Any, t: float, obstacles: Any = ()) -> Any:
        if time.perf_counter() > self.deadline:
            raise _OutOfTime
        return self.inner.step(state, t, obstacles)

    def follow(self, reference: Any) -> None:
        self.inner.follow(reference)


def run_result(task: Task) -> dict[str, Any]:
    """Run one task and return its result JSON (see :doc:`/result-json`); errors raise.

    Parameters
    ----------
    task : Task
        What to run.
    """
    from linmpc.bench import make_controller, parse_controllers
    from linmpc.metrics import result
    from linmpc.pipeline import plan
    from linmpc.sim import simulate

    scenario = _apply(_load(task.scenario), task.overrides)
    spec = parse_controllers(task.controller)[0]
    p = plan(scenario)
    controller = make_controller(p, spec, task.horizon)
    if math.isfinite(task.time_limit):
        controller = _Deadline(controller, task.time_limit)
    return result(simulate(p, controller))


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its row; it never raises (an error becomes the row's ``error``).

    Parameters
    ----------
    task : Task
        What to run.
    """
    row: dict[str, Any] = {"task": task.key, **task.overrides}
    started = time.perf_counter()
    try:
        row.update(flatten(run_result(task)))
        row["error"] = ""
    except _OutOfTime:
        row.update(_failed(task, f"run time limit of {task.time_limit:g} s exceeded"))
    except Exception as exc:  # a task's failure is its row, never the sweep's
        row.update(_failed(task, f"{type(exc).__name__}: {exc}"))
    row["task_time_s"] = time.perf_counter() - started
    return row


def _failed(task: Task, error: str) -> dict[str, Any]:
    name = task.scenario if isinstance(task.scenario, str) else task.scenario.get("name", "")
    return {"scenario": Path(str(name)).stem, "controller": task.controller, "error": error}


def _load(source: str | dict[str, Any]) -> Any:
    from linmpc.scenario import load_scenario, parse_scenario

    if isinstance(source, dict):
        return parse_scenario(source, source=str(source.get("name", "<generated>")))
    return load_scenario(source)


def _apply(scenario: Any, overrides: Mapping[str, Any]) -> Any:
    """The scenario with ``section.key`` overrides, validated as a file's tables would be."""
    if not overrides:
        return scenario
    from linmpc.config import MPCConfig, split_mpc_table

    mpc = dict(scenario.mpc)
    nav: dict[str, Any] = {}
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        (mpc if section == "mpc" else nav)[name] = value
    MPCConfig(**split_mpc_table(mpc)[0])
    navigation = replace(scenario.navigation, **nav) if nav else scenario.navigation
    return replace(scenario, mpc=mpc, navigation=navigation)


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping as one level: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; other values, lists
    included, as JSON text when they are not scalars.

    Parameters
    ----------
    data : mapping
        A result JSON object.
    prefix : str
        Prepended to every key.
    """
    out: dict[str, Any] = {}
    for k, v in data.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping) and k not in ("status_counts", "errors", "versions"):
            out.update(flatten(v, name + "."))
        elif isinstance(v, Mapping | list | tuple):
            out[name] = json.dumps(v, sort_keys=True)
        else:
            out[name] = v
    return out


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
    from linmpc.scenario import read_toml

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
    from linmpc.bench import parse_controllers
    from linmpc.generate import random_scenario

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
        import numpy as np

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
    from linmpc.scenario import shipped_scenarios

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


def _check_key(key: str, error: Callable[[str], ScenarioError]) -> None:
    from dataclasses import fields

    from linmpc.config import NavigationSettings
    from linmpc.scenario import MPC_KEYS

    section, dot, name = key.partition(".")
    if not dot or section not in SECTIONS or not name:
        raise error(f"override {key!r} must be mpc.KEY or navigation.KEY")
    known = MPC_KEYS if section == "mpc" else {f.name for f in fields(NavigationSettings)}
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
    order = {t.key: i for i, t in enumerate(tasks)}
    done: dict[str, dict[str, Any]] = {}
    if resume and Path(out).exists():
        done = {r["task"]: r for r in read_table(out) if r.get("task") in order}
    todo = [t for t in tasks if t.key not in done]
    last = time.perf_counter()
    bar = progress_bar(len(todo), progress, "sweep")
    failures = 0
    for row in engine(todo, workers, scheduler):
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


def progress_bar(total: int, enabled: bool, name: str) -> Any:
    """A tqdm bar of ``total`` runs named ``name``, or None (disabled, or tqdm not installed).

    Parameters
    ----------
    total : int
        Runs to come.
    enabled : bool
        Whether to show one.
    name : str
        The bar's label.
    """
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=name, unit="run")  # left on screen: the summary line


def engine(
    tasks: Sequence[Task],
    workers: int | None,
    scheduler: str | None,
    fn: Callable[[Task], dict[str, Any]] = run_task,
) -> Iterator[dict[str, Any]]:
    """``fn`` of each task as it finishes: in-process, or through Dask (see :func:`run_sweep`).

    Parameters
    ----------
    tasks : sequence of Task
        What to run.
    workers : int, optional
        A LocalCluster of this many workers.
    scheduler : str, optional
        An existing scheduler's address.
    fn : callable
        :func:`run_task` (rows) or :func:`run_result` (result JSON).
    """
    if workers is None and scheduler is None:
        for task in tasks:
            yield fn(task)
        return
    client, cluster = _client(workers, scheduler)
    try:
        as_completed = importlib.import_module("distributed").as_completed
        log.info("dask dashboard: %s", client.dashboard_link)
        futures = client.map(fn, list(tasks), pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _client(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    try:
        dask: Any = importlib.import_module("dask")
        distributed: Any = importlib.import_module("distributed")
    except ImportError as exc:
        from linmpc.errors import MissingDependency, install_line

        raise MissingDependency(
            f"--workers and --scheduler need Dask ({exc}): "
            + install_line("'dask[distributed]'", "dask")
        ) from None
    # One BLAS thread per task: set in the workers' environment before numpy loads there.
    one = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    dask.config.set({"distributed.nanny.pre-spawn-environ": one})
    if scheduler is not None:
        return distributed.Client(scheduler), None
    cluster = distributed.LocalCluster(
        n_workers=int(workers or 1),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    )
    return distributed.Client(cluster), cluster


# The table ------------------------------------------------------------------------------------
def write_table(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ``rows`` atomically: Parquet (pandas and pyarrow) for a ``.parquet`` name, else CSV.

    Parameters
    ----------
    path : str or Path
        The table.
    rows : sequence of mapping
        One row per run; the columns are the union of their keys.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    columns = _columns(rows)
    tmp = target.with_name(f".{target.name}.tmp")
    if target.suffix == ".parquet":
        pd: Any = importlib.import_module("pandas")
        pd.DataFrame(list(rows), columns=columns).to_parquet(tmp, index=False)
    else:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
    os.replace(tmp, target)


def _columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        for k in row:
            seen.setdefault(k, None)
    return list(seen)


def _cell(v: Any) -> Any:
    return "" if v is None else v


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results table written by :func:`write_table`, as plain Python values (numbers
    and booleans parsed back; an empty cell is None), whichever the format.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` or ``.parquet`` table.
    """
    p = Path(path)
    if p.suffix == ".parquet":
        pd: Any = importlib.import_module("pandas")
        records = pd.read_parquet(p).to_dict(orient="records")
        return [{k: _plain(v) for k, v in r.items()} for r in records]
    with open(p, encoding="utf-8", newline="") as fh:
        return [{k: _parse(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _plain(value: Any) -> Any:
    """A Parquet cell as the CSV reading gives it: numpy scalars as Python ones, "" as None."""
    if isinstance(value, np.generic):
        value = value.item()
    return None if value == "" else value


def _parse(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


# The report -----------------------------------------------------------------------------------
def report(rows: Sequence[Mapping[str, Any]]) -> str:
    """A markdown summary per controller and setting: runs, reached, failed, collisions, median
    RMSE and energy, and the median and 95th percentile of the runs' median step times.

    Parameters
    ----------
    rows : sequence of mapping
        A sweep's rows (:func:`read_table`).
    """
    import numpy as np

    from linmpc.bench import markdown_table

    groups: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    setting_cols = sorted(
        {k for r in rows for k in r if k.split(".")[0] in SECTIONS and k != "task"}
    )
    for r in rows:
        label = f"{r.get('controller', '')}:{r.get('solver', '')}".rstrip(":")
        key = (label, str(r.get("horizon", "")), *(str(r.get(c, "")) for c in setting_cols))
        groups.setdefault(key, []).append(r)
    table = []
    for key, members in groups.items():
        ok = [m for m in members if not m.get("error")]

        def med(col: str, pick: Sequence[Mapping[str, Any]] = ok) -> str:
            vals = [float(m[col]) for m in pick if m.get(col) not in (None, "")]
            return f"{np.median(vals):.3f}" if vals else "-"

        steps = [
            float(m["step_time_ms.median"]) for m in ok if m.get("step_time_ms.median") is not None
        ]
        table.append(
            [
                *key,
                str(len(members)),
                str(sum(bool(m.get("reached_goal")) for m in ok)),
                str(len(members) - len(ok)),
                str(sum(int(m.get("collisions") or 0) for m in ok)),
                med("tracking_rmse_m"),
                med("energy"),
                f"{np.median(steps):.3f}" if steps else "-",
                f"{np.percentile(steps, 95):.3f}" if steps else "-",
            ]
        )
    header = ["controller", "horizon", *setting_cols, "runs", "reached", "failed", "collisions"]
    header += ["RMSE m (median)", "energy (median)", "step ms (median)", "step ms (p95)"]
    return markdown_table(header, table)
