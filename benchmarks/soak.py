"""Soak: many generated scenarios through planner and tracker, counting what went wrong.

Each scenario is random (discs, boxes, start, goal, heading, sometimes a surprise on the path; see
``linmpc.scenarios.generate.random_scenario``). The soak is a sweep
(:mod:`linmpc.experiments.sweep`): one task per scenario, in-process or on Dask (``--workers N``,
``--scheduler ADDRESS``), its rows written to a results table (``--table``). From the rows it
counts: planned (a path exists), reached the goal, runs with a collision, runs with an input over
its limits or not finite, runs with fallback steps, and crashes (an error other than the project's
own PlanningError). Failing scenarios are written as TOML files for ``linmpc run``. Writes
docs/benchmarks/soak.md.

    python benchmarks/soak.py [--count 500] [--seed 0] [--solver osqp] [--replan blocked]
                              [--workers N | --scheduler ADDRESS]

With replanning on (the default), a run that ends ``unreachable`` is checked: planning again
with every obstacle, the surprises included, known from the start must find no path either.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import math
import time
from collections import Counter
from pathlib import Path
from typing import Any

from _common import machine_note, markdown_table, write_page  # first: see _common

from linmpc.errors import PlanningError
from linmpc.experiments.sweep import run_sweep, tasks_from
from linmpc.scenarios.files import parse_scenario
from linmpc.scenarios.generate import to_toml
from linmpc.scenarios.planning import plan

STEP = ("solved", "inaccurate", "infeasible", "failed")  # solver statuses of status_counts


def step_counts(row: dict[str, Any]) -> dict[str, int]:
    """The run's ``status_counts``: the row holds them as JSON text (see
    :func:`linmpc.experiments.sweep.flatten`)."""
    return {k: int(v) for k, v in json.loads(row["status_counts"]).items()}


def has_path(data: dict[str, Any]) -> bool:
    """Whether the scenario has a path with every obstacle, the surprises included, known from
    the start."""
    p = plan(parse_scenario(data, source=str(data["name"])))
    sc = p.scenario
    everything = dataclasses.replace(sc, obstacles=(*sc.obstacles, *p.surprises), surprises=())
    try:
        plan(everything)
    except PlanningError:
        return False
    return True


def problems(row: dict[str, Any], data: dict[str, Any], counts: Counter[str]) -> list[str]:
    """Count one finished run's outcome into ``counts``; what went wrong with it, if anything."""
    bad = []
    if row["reached_goal"]:
        counts["reached"] += 1
    elif row["termination"] == "unreachable" and not has_path(data):
        counts["unreachable, confirmed"] += 1
    else:
        bad.append(f"not reached ({row['termination']})")
        counts[f"ended {row['termination']}"] += 1
    counts["replans"] += int(row["replans"])
    if row["collisions"]:
        counts["runs with a collision (surprises included)"] += 1
        bad.append("collision")
    known = row["min_known_clearance_m"]
    if known is not None and known < 0:
        counts["runs with a collision with a known obstacle"] += 1
        bad.append("known collision")
    over = [row["limit_violation"], row["max_abs_v"], row["max_abs_w"]]
    if row["limit_violation"] or not all(math.isfinite(float(v)) for v in over):
        counts["runs with an input over its limits or not finite"] += 1
        bad.append("limits")
    statuses = step_counts(row)
    fallbacks = statuses.get("shifted", 0) + statuses.get("brake", 0)
    if fallbacks:
        counts["runs with fallback steps"] += 1
        counts["fallback steps"] += fallbacks
    return bad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solver", default="osqp")
    parser.add_argument("--replan", default="blocked", choices=("off", "blocked", "always"))
    parser.add_argument("--workers", type=int, default=None, help="a Dask LocalCluster")
    parser.add_argument("--scheduler", default=None, help="an existing Dask scheduler")
    parser.add_argument("--table", default="soak-results.csv", help="the sweep's results table")
    parser.add_argument("--failures", default="soak-failures", help="folder for failing TOMLs")
    parser.add_argument("--out", default="docs/benchmarks/soak.md")
    args = parser.parse_args()
    tasks = tasks_from(
        {
            "sweep": {
                "generated": {"count": args.count, "seed": args.seed},
                "controllers": [f"ltv:{args.solver}"],
            },
            "grid": {"navigation.replan": [args.replan]},
        }
    )
    scenarios = {t.key: t.scenario for t in tasks}
    start = time.perf_counter()
    rows = run_sweep(
        tasks, args.table, workers=args.workers, scheduler=args.scheduler, progress=True
    )
    counts: Counter[str] = Counter()
    statuses: Counter[str] = Counter()
    fails = Path(args.failures)
    for row in rows:
        data = scenarios[row["task"]]
        assert isinstance(data, dict)
        counts["run"] += 1
        error = row.get("error") or ""
        if error.startswith(PlanningError.__name__):
            counts["no path"] += 1
            continue
        if error:
            counts["crashes"] += 1
            fails.mkdir(exist_ok=True)
            (fails / f"{data['name']}.toml").write_text(f"# {error}\n" + to_toml(data))
            continue
        counts["planned"] += 1
        statuses.update({k: v for k, v in step_counts(row).items() if k in STEP})
        bad = problems(row, data, counts)
        if bad:
            fails.mkdir(exist_ok=True)
            (fails / f"{data['name']}.toml").write_text(f"# {', '.join(bad)}\n" + to_toml(data))
    elapsed = time.perf_counter() - start
    keys = [
        "run",
        "no path",
        "planned",
        "reached",
        "unreachable, confirmed",
        "ended timeout",
        "ended stalled",
        "ended unreachable",
        "replans",
        "runs with a collision with a known obstacle",
        "runs with a collision (surprises included)",
        "runs with an input over its limits or not finite",
        "runs with fallback steps",
        "fallback steps",
        "crashes",
    ]
    table = markdown_table(["count", "value"], [[k, counts.get(k, 0)] for k in keys])
    status_table = markdown_table(["step status", "steps"], sorted(statuses.items()))
    engine = (
        f"on a Dask LocalCluster of {args.workers} workers"
        if args.workers
        else f"on the Dask scheduler at {args.scheduler}"
        if args.scheduler
        else "in-process"
    )
    text = "\n\n".join(
        [
            f"# Soak: {args.count} generated scenarios ({args.solver})",
            f"Generated by `python benchmarks/soak.py --count {args.count} --seed {args.seed} "
            f"--solver {args.solver} --replan {args.replan}` in {elapsed / 60:.1f} min, a sweep "
            f"(`linmpc.experiments.sweep`) run {engine}. "
            "Scenarios come from `linmpc.scenarios.generate.random_scenario`: a 20 m arena, "
            "2-9 discs, 0-3 boxes, random start, goal and heading, and half of the time a disc "
            f"that appears on the planned path. Replanning is `{args.replan}`; *unreachable, "
            "confirmed* counts runs that ended `unreachable` where planning with every "
            "obstacle known (the surprises included) finds no path either. Failing scenarios "
            "are written as TOML to `soak-failures/`.",
            machine_note(("numpy", "scipy", "osqp")),
            table,
            status_table,
        ]
    )
    write_page(args.out, text)
    print(text)


if __name__ == "__main__":
    main()
