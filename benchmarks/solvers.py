"""Per-step time of the LTV tracker for every solver, formulation and horizon.

Runs the paper's scenario in closed loop for each available solver, each formulation and N in {10,
20, 40, 80}. Next to each native backend it runs ``qpsolvers:<same solver>``, alternating the two,
and reports the ratio of their median step times. The runs are a sweep
(:mod:`linmpc.experiments.sweep`): one task per run, their rows in a results table (``--table``).
They run in-process, one after the other, by default: a timing benchmark wants the machine to
itself, and side-by-side ratios want the same conditions for both. Writes
``docs/benchmarks/solvers.md``.

    python benchmarks/solvers.py              # the full table
    python benchmarks/solvers.py --quick      # N in {10, 20}, a shorter run
"""

from __future__ import annotations

import os

# One BLAS thread: tiny dense products (the condensed QP) run far slower on two contending
# threads here, and a control loop should not spawn them. Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common

import linmpc
from linmpc.cli import paper_scenario_path
from linmpc.errors import ConfigError
from linmpc.experiments.sweep import run_sweep
from linmpc.experiments.tasks import Task
from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import parse_scenario, read_toml
from linmpc.scenarios.planning import plan
from linmpc.solvers import is_native

DENSE_ONLY = {"daqp", "quadprog"}


def tasks_for(
    scenario: dict[str, Any],
    names: list[str],
    horizons: list[int],
    repeats: int,
    budget_s: float,
    skip: set[str],
) -> tuple[list[Task], list[str]]:
    """The sweep's tasks, each native backend's runs alternating with its generic twin's, and
    the configurations left out (with why)."""
    p = plan(parse_scenario(scenario, source="paper"))
    tasks, skipped = [], []
    for formulation in ("sparse", "condensed"):
        for N in horizons:
            for name in names:
                if formulation == "sparse" and name in DENSE_ONLY:
                    continue
                if f"{name}@{N}" in skip:
                    skipped.append(f"{formulation} N={N} {name}")
                    continue
                try:  # a backend may refuse a horizon it is known not to handle
                    make_tracker(p, solver=name, formulation=formulation, horizon=N)
                except ConfigError as exc:
                    skipped.append(f"{formulation} N={N} {name} (refused: {exc})")
                    continue
                pair = [name] + ([f"qpsolvers:{name}"] if is_native(name) else [])
                for r in range(repeats):
                    for k in pair:
                        tasks.append(
                            Task(
                                f"{formulation}/{N}/{k}/{r}",
                                scenario,
                                f"ltv:{k}",
                                N,
                                {"mpc.formulation": formulation},
                                budget_s,
                            )
                        )
    return tasks, skipped


def medians(rows: list[dict[str, Any]]) -> dict[tuple[str, int, str], dict[str, float]]:
    """Per (formulation, N, solver): the median over its repeats of each timing, the steps,
    collisions, and whether every repeat finished within its time limit."""
    groups: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for row in rows:
        formulation, N, solver, _ = row["task"].split("/")
        groups.setdefault((formulation, int(N), solver), []).append(row)
    out = {}
    for key, runs in groups.items():
        done = [r for r in runs if not r.get("error")]
        med = {
            col: float(np.median([float(r[col]) for r in done])) if done else float("nan")
            for col in COLUMNS
        }
        med["complete"] = float(len(done) == len(runs))
        out[key] = med
    return out


COLUMNS = (
    "step_time_ms.median",
    "step_time_ms.p95",
    "step_time_ms.max",
    "fill_time_ms.median",
    "solve_time_ms.median",
    "steps",
    "collisions",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N in {10, 20} and 30 s of run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per configuration")
    parser.add_argument(
        "--max-time",
        type=float,
        default=None,
        help="simulated seconds per run (default 70, or 30 with --quick)",
    )
    parser.add_argument(
        "--budget",
        type=float,
        default=60.0,
        help="wall-clock seconds per run; a slower run is stopped and marked",
    )
    parser.add_argument(
        "--skip", default="", help="comma-separated SOLVER@N to leave out ('' for none)"
    )
    parser.add_argument("--table", default="solvers-results.csv", help="the sweep's table")
    parser.add_argument(
        "--resume", action="store_true", help="keep the runs already in --table, run the rest"
    )
    parser.add_argument("--out", default="docs/benchmarks/solvers.md")
    args = parser.parse_args()
    horizons = [10, 20] if args.quick else [10, 20, 40, 80]
    max_time = args.max_time or (30.0 if args.quick else 70.0)
    scenario = read_toml(paper_scenario_path(), "scenario")
    scenario.setdefault("sim", {})["max_time"] = max_time
    names = [n for n in linmpc.available_solvers() if n != "testplugin"]
    skip = {item.strip() for item in args.skip.split(",") if item.strip()}
    tasks, skipped = tasks_for(scenario, names, horizons, args.repeats, args.budget, skip)
    rows_out = run_sweep(tasks, args.table, resume=args.resume, progress=True)
    results = medians(rows_out)
    rows = []
    for (formulation, N, k), med in results.items():
        if med["complete"] < 1:  # a run stopped at its time limit has no timings to show
            rows.append([formulation, N, k, *["-"] * 6, "over the time limit", "-"])
            continue
        speedup = ""
        generic = results.get((formulation, N, f"qpsolvers:{k}"))
        if generic is not None and generic["complete"] >= 1:
            speedup = f"{generic['step_time_ms.median'] / med['step_time_ms.median']:.1f}x"
        rows.append(
            [
                formulation,
                N,
                k,
                med["step_time_ms.median"],
                med["step_time_ms.p95"],
                med["step_time_ms.max"],
                med["fill_time_ms.median"],
                med["solve_time_ms.median"],
                speedup,
                f"{int(med['steps'])}",
                int(med["collisions"]),
            ]
        )
    slopes = []
    for formulation in ("sparse", "condensed"):
        for name in names:
            pts = [
                (N, results[(formulation, N, name)]["step_time_ms.median"])
                for N in horizons
                if (formulation, N, name) in results
                and results[(formulation, N, name)]["complete"] >= 1
            ]
            if len(pts) >= 2:
                n_arr, t_arr = np.array(pts).T
                slope, icpt = np.polyfit(n_arr, t_arr, 1)
                slopes.append([formulation, name, slope * 1e3, icpt])
    worst = max(v["step_time_ms.max"] for v in results.values() if v["complete"] >= 1)
    text = (
        "\n\n".join(
            [
                "# Solver benchmark: per-step time of the LTV tracker",
                f"Generated by `python benchmarks/solvers.py{' --quick' if args.quick else ''} "
                f"--repeats {args.repeats}{f' --skip {args.skip}' if args.skip else ''}`: "
                "a sweep of the paper's scenario in "
                f"closed loop ({max_time:g} s of simulated time), run in-process, medians over "
                f"{args.repeats} runs of the result JSON's timings (so *step max* includes the "
                "first step, the solver's set-up). Times in ms. *fill* is linearising and "
                "filling the QP values (and condensing); *solve* is the solver's own reported "
                "time. *vs generic* is the median step time of `qpsolvers:<same solver>`, run "
                "alternately in the same process, divided by the native backend's. A run that "
                f"takes more than {args.budget:g} s of wall time is stopped and recorded as "
                "failed (*over the time limit*).",
                machine_note(
                    (
                        "numpy",
                        "scipy",
                        "osqp",
                        "piqp",
                        "proxsuite",
                        "qpsolvers",
                        "daqp",
                        "clarabel",
                        "quadprog",
                        "highspy",
                    )
                ),
                markdown_table(
                    [
                        "formulation",
                        "N",
                        "solver",
                        "step median",
                        "step p95",
                        "step max",
                        "fill median",
                        "solve median",
                        "vs generic",
                        "steps",
                        "collisions",
                    ],
                    rows,
                ),
                "## Growth with the horizon\n\nSlope of the median step time against N "
                "(least squares), in µs per stage, and the intercept in ms.",
                markdown_table(["formulation", "solver", "µs per stage", "intercept ms"], slopes),
                f"Largest single step over the whole suite: {worst:.1f} ms.",
                ("Left out: " + "; ".join(skipped) + ".") if skipped else "",
            ]
        )
        + "\n"
    )
    out = write_page(args.out, text)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
