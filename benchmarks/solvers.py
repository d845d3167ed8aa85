"""Per-step time of the LTV tracker for every solver, formulation and horizon.

Runs the paper's scenario in closed loop for each available solver, each formulation and
N in {10, 20, 40, 80}. Next to each native backend it runs ``qpsolvers:<same solver>`` in the same
run, alternating the two, and reports the ratio of their median step times. Writes a markdown
table to ``docs/benchmarks/solvers.md``.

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
from pathlib import Path

import numpy as np
from _common import Budgeted, OutOfTime, machine_note, markdown_table  # first: see _common

import linmpc
from linmpc.cli import paper_scenario_path
from linmpc.errors import ConfigError
from linmpc.pipeline import make_tracker, plan
from linmpc.scenario import load_scenario
from linmpc.sim import simulate
from linmpc.solvers import is_native

DENSE_ONLY = {"daqp", "quadprog"}


def run(
    p, solver: str, formulation: str, horizon: int, max_time: float, budget_s: float
) -> dict[str, float]:
    tracker = Budgeted(
        make_tracker(p, solver=solver, formulation=formulation, horizon=horizon), budget_s
    )
    try:
        sim = simulate(p, tracker, max_time=max_time)
        reached, collisions, complete = float(sim.reached_goal), float(sim.collisions), 1.0
    except OutOfTime:
        reached, collisions, complete = 0.0, float("nan"), 0.0
    rec = tracker.records[1:]  # the first step includes the solver's set-up
    step = np.array([r.step_time_s for r in rec]) * 1e3
    solve = np.array([r.solve_time_s for r in rec]) * 1e3
    fill = np.array([r.fill_time_s for r in rec]) * 1e3
    return {
        "step_med": float(np.median(step)),
        "step_p95": float(np.percentile(step, 95)),
        "step_max": float(step.max()),
        "fill_med": float(np.median(fill)),
        "solve_med": float(np.median(solve)),
        "reached": reached,
        "collisions": collisions,
        "complete": complete,
        "steps": float(len(tracker.records)),
    }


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
    parser.add_argument("--out", default="docs/benchmarks/solvers.md")
    args = parser.parse_args()
    horizons = [10, 20] if args.quick else [10, 20, 40, 80]
    max_time = args.max_time or (30.0 if args.quick else 70.0)
    p = plan(load_scenario(paper_scenario_path()))
    names = [n for n in linmpc.available_solvers() if n != "testplugin"]
    rows, results = [], {}
    skip = {item.strip() for item in args.skip.split(",") if item.strip()}
    skipped: list[str] = []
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
                runs: dict[str, list[dict[str, float]]] = {k: [] for k in pair}
                for _ in range(args.repeats):  # alternate native and generic
                    for k in pair:
                        runs[k].append(run(p, k, formulation, N, max_time, args.budget))
                for k in pair:
                    med = {f: float(np.median([r[f] for r in runs[k]])) for f in runs[k][0]}
                    results[(formulation, N, k)] = med
                for k in pair:
                    med = results[(formulation, N, k)]
                    speedup = ""
                    if k == name and len(pair) == 2:
                        generic = results[(formulation, N, pair[1])]["step_med"]
                        speedup = f"{generic / med['step_med']:.1f}x"
                    rows.append(
                        [
                            formulation,
                            N,
                            k,
                            med["step_med"],
                            med["step_p95"],
                            med["step_max"],
                            med["fill_med"],
                            med["solve_med"],
                            speedup,
                            (
                                f"{int(med['steps'])}"
                                if med["complete"] >= 1
                                else f"stopped at {int(med['steps'])}"
                            ),
                            "-" if med["complete"] < 1 else int(med["collisions"]),
                        ]
                    )
                    print(rows[-1], flush=True)
    slopes = []
    for formulation in ("sparse", "condensed"):
        for name in names:
            pts = [
                (N, results[(formulation, N, name)]["step_med"])
                for N in horizons
                if (formulation, N, name) in results
            ]
            if len(pts) >= 2:
                n_arr, t_arr = np.array(pts).T
                slope, icpt = np.polyfit(n_arr, t_arr, 1)
                slopes.append([formulation, name, slope * 1e3, icpt])
    worst = max(v["step_max"] for v in results.values())
    text = (
        "\n\n".join(
            [
                "# Solver benchmark: per-step time of the LTV tracker",
                "Generated by `python benchmarks/solvers.py`. The paper's scenario in closed "
                f"loop ({max_time:g} s of simulated time), medians over {args.repeats} runs; the "
                "first step (solver set-up) is left out. Times in ms. *fill* is linearising and "
                "filling the QP values (and condensing); *solve* is the solver's own reported "
                "time. *vs generic* is the median step time of `qpsolvers:<same solver>`, run "
                "alternately in the same process, divided by the native backend's. A run that "
                f"takes more than {args.budget:g} s of wall time is stopped (*stopped at*): "
                "its times are those of the steps it ran.",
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
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
