"""Replanning on large generated building maps: inside the control step against beside it.

Each map is a ``planners.generate.slam_map`` building (5 cm cells; 2000 x 2000 and 4000 x 4000
by default), written as a ROS map as ``benchmarks/maps.py`` writes them. On each, a few start
and goal pairs, each with a disc dropped on the planned path a few seconds into the run and
``replan = "blocked"``; every run twice, with the replan inside the control step
(``beside = false``) and beside the loop (``beside = true``, the sim's deterministic mode:
adopted ``replan_delay`` later, see docs/concepts/navigation.md). The table gives what the
result JSON says: the replans' wall time, the control periods missed (steps, replanning
included, longer than ``dt``), and whether the run reached the goal without collision.
Writes ``docs/benchmarks/replanning.md``.

    python benchmarks/replanning.py [--sizes 2000,4000] [--pairs 2]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common
from maps import write_map, write_scenarios

import linmpc
from linmpc.scenarios.files import load_scenario, override

NOTES = "## What the numbers say"  # hand-written, kept when the page is generated again
SURPRISE = "[[surprises]]\non_path = 0.4\nradius = 0.6\nappear_at = 4.0\n"


def run(scenario: Path, beside: bool) -> dict[str, Any]:
    """One run's result JSON, and where its late steps were (step index, ms, the tracker's
    own ms)."""
    sc = override(
        load_scenario(scenario), {"navigation.replan": "blocked", "navigation.beside": beside}
    )
    sim = linmpc.simulate(linmpc.plan(sc))
    res = sim.result()
    late = np.flatnonzero(sim.loop_times_s > sim.plan.reference.dt)
    res["late"] = [
        (int(k), 1e3 * float(sim.loop_times_s[k]), 1e3 * sim.records[k].step_time_s) for k in late
    ]
    return res


def replan_cost(scenario: Path, repeats: int = 5) -> tuple[float, float, float]:
    """Median ms of the first plan, of a full replan (nothing remembered) and of an incremental
    one (the first plan's inflation and move bits kept), from a third of the way along with a
    disc on the path ahead marked."""
    import dataclasses

    from linmpc.obstacles import Circle
    from linmpc.scenarios import planning as pipeline

    sc = load_scenario(scenario)
    first = pipeline.plan(sc)
    mid = first.path[2 * len(first.path) // 3]
    pose = first.reference.state_at(first.reference.duration / 3)
    here = dataclasses.replace(
        sc.with_known([Circle(float(mid[0]), float(mid[1]), 0.6)]),
        start=(float(pose[0]), float(pose[1]), float(pose[2])),
    )
    firsts, fulls, steps = [], [], []
    for _ in range(repeats):
        pipeline._LAST_INFLATION.clear()
        t0 = time.perf_counter()
        base = pipeline.plan(sc)
        firsts.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        pipeline.plan(here, start_speed=0.5)  # from the first plan's inflation
        steps.append(time.perf_counter() - t0)
        pipeline._LAST_INFLATION.clear()
        t0 = time.perf_counter()
        pipeline.plan(here, start_speed=0.5)  # the whole map again
        fulls.append(time.perf_counter() - t0)
        del base
    return tuple(1e3 * float(np.median(v)) for v in (firsts, fulls, steps))  # type: ignore[return-value]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="2000,4000", help="map sides in cells")
    parser.add_argument("--pairs", type=int, default=2, help="start and goal pairs per map")
    parser.add_argument("--out", default="docs/benchmarks/replanning.md")
    args = parser.parse_args()
    started = time.perf_counter()
    rows = []
    costs: list[tuple[int, str, tuple[float, float, float]]] = []
    with tempfile.TemporaryDirectory() as d:
        for size in (int(s) for s in args.sizes.split(",")):
            folder = Path(d) / str(size)
            folder.mkdir()
            write_map(folder, "slam_8bit", size)
            for scen in write_scenarios(folder, "slam_8bit", args.pairs, seed=size):
                cost = replan_cost(scen)
                print(scen.stem, size, "first / full / incremental ms", cost)
                costs.append((size, scen.stem, cost))
                scen.write_text(scen.read_text() + SURPRISE)
                for beside in (False, True):
                    res = run(scen, beside)
                    print(scen.stem, beside, res["replan_time_ms"], res["missed_periods"])
                    rows.append((size, scen.stem, beside, res))
    table = []
    for size, stem, beside, res in rows:
        rt = res["replan_time_ms"] or {"median": float("nan"), "max": float("nan")}
        late = ", ".join(f"{k}: {ms:.0f} ({own:.0f})" for k, ms, own in res["late"]) or "none"
        table.append(
            [
                f"{size} x {size}",
                stem,
                "beside" if beside else "in the step",
                str(res["replans"]),
                f"{rt['median']:.0f} / {rt['max']:.0f}",
                str(res["missed_periods"]),
                late,
                "yes" if res["reached_goal"] else f"no ({res['termination']})",
                str(res["collisions"]),
                f"{res['time_to_goal_s']:.1f}" if res["time_to_goal_s"] else "-",
            ]
        )
    header = [
        "map",
        "run",
        "replan",
        "replans",
        "replan ms (median / max)",
        "missed periods",
        "late steps: step: ms (the tracker's own ms)",
        "reached",
        "collisions",
        "time to goal s",
    ]
    cost_table = markdown_table(
        [
            "map",
            "run",
            "first plan ms",
            "full replan ms",
            "incremental replan ms",
            "full / incremental",
        ],
        [
            [f"{size} x {size}", stem, f"{a:.0f}", f"{b:.0f}", f"{c:.0f}", f"{b / c:.1f}"]
            for size, stem, (a, b, c) in costs
        ],
    )
    text = "\n".join(
        [
            "# Replanning on large maps: in the step against beside the loop",
            "",
            f"Generated by `python benchmarks/replanning.py --sizes {args.sizes} --pairs "
            f"{args.pairs}` in {(time.perf_counter() - started) / 60:.1f} min. "
            "`planners.generate.slam_map` buildings at 5 cm a cell; on each, start and goal "
            "pairs with a 0.6 m disc dropped on the planned path 4 s into the run, "
            '`replan = "blocked"`, dt = 0.1 s, N = 20, the LTV tracker with OSQP. '
            "*missed periods*: steps whose wall time, sensing and replanning included, "
            "exceeded dt (the result JSON's `missed_periods`); a replan beside the loop is "
            "not the loop's time. The late steps are listed with the tracker's own share.",
            "",
            machine_note(),
            "",
            "## A replan's cost: full against incremental",
            "",
            "One replan from a third of the way along, a 0.6 m disc on the path ahead marked, "
            "median of 5: *full* plans on the whole map again (rasterise, inflate, move bits, "
            "search, smooth); *incremental* keeps the first plan's inflation and move bits and "
            "redoes them round the disc only (`planners.OccupancyGrid.inflate_added`), the same "
            "grid and path cell for cell.",
            "",
            cost_table,
            "",
            "## Closed loop: in the step against beside the loop",
            "",
            markdown_table(header, table),
        ]
    )
    print(f"wrote {write_page(args.out, text, keep_from=NOTES)}")


if __name__ == "__main__":
    main()
