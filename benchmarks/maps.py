"""Real maps at scale: memory, load, plan and step time on generated map_saver-style maps.

The maps come from ``planners.generate.slam_map``: a building of rooms, doors, diagonal walls,
sensor speckle and unseen patches in a larger canvas of unknown cells, written as map_saver
writes them (trinary PGM, 8- or 16-bit, negative origins, one with an origin yaw). Each map runs
in a child process of its own, so its peak resident memory is its own:

- load (the scenario with its map), plan (inflate and A*), the boxes the map becomes;
- for each native solver, the tracker on the map and the same tracker on the same reference in
  an empty arena (the plan with no known obstacle), alternated ``--repeats`` times in one
  process: median step time of each, their ratio, and where the time goes (fill, solve,
  iterations); then the first map and empty runs' steps replayed ``--repeats`` times, each
  step's least time, and their median and ratio;
- a robot stuck until ``max_time = 300`` s in front of a surprise that seals its way (replanning
  off), on a map at 0.10 m like the Willow Garage scan: the worst case for the collision check;
- ``linmpc bench`` over 12 scenarios (three start and goal pairs on each of four maps).

Writes ``docs/benchmarks/maps.md``.

    python benchmarks/maps.py [--size 2000] [--solvers osqp,piqp,proxsuite] [--repeats 5]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common

from linmpc import ObstacleSet
from linmpc.compiled import kernels
from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate
from planners import OccupancyGrid, write_ros_map
from planners.generate import connected_queries, slam_map

ROBOT = "[robot]\nradius = 0.2\nv_max = 1.0\nw_max = 1.5\n"
MAPS = {  # name: (canvas cells, resolution m, origin, origin yaw rad, PGM bits, seed)
    "slam_8bit": (None, 0.05, (-50.3, -20.7), 0.0, 8, 1),
    "slam_16bit": (None, 0.05, (-12.0, -80.0), 0.0, 16, 2),
    "slam_yaw": (None, 0.05, (-30.0, -30.0), 0.4, 8, 3),
    "slam_canvas_x2": ("x2", 0.05, (-100.0, -100.0), 0.0, 8, 1),
    "willow_like": (None, 0.10, (-40.0, -60.0), 0.0, 8, 4),
}


BENCHED = ("slam_8bit", "slam_16bit", "slam_yaw", "willow_like")  # the 12 of ``linmpc bench``


NOTES = "## What the numbers say"  # hand-written, kept when the page is generated again


def write_map(folder: Path, name: str, size: int) -> Path:
    """The map's YAML and PGM; ``slam_canvas_x2`` is ``slam_8bit``'s building in a canvas of
    twice the side (four times the cells), to show what the map's size costs."""
    canvas, res, origin, yaw, bits, seed = MAPS[name]
    occ, unknown = slam_map((size, size), np.random.default_rng(seed))
    if canvas == "x2":
        big = np.ones((2 * size, 2 * size), dtype=bool)
        taken = np.zeros_like(big)
        big[size // 2 : size // 2 + size, size // 2 : size // 2 + size] = unknown
        taken[size // 2 : size // 2 + size, size // 2 : size // 2 + size] = occ
        occ, unknown = taken, big
    return write_ros_map(
        folder / f"{name}.yaml", occ, res, origin, unknown=unknown, bits=bits, yaw=yaw
    )


def write_scenarios(folder: Path, name: str, pairs: int, seed: int) -> list[Path]:
    """``pairs`` scenarios on the map: start and goal far apart in one free region, reachable
    by the robot (found on the map's own grid, as the scenario reads it)."""
    grid = OccupancyGrid.from_ros_yaml(folder / f"{name}.yaml")
    fits = grid.inflate(0.3, border=True)  # the planner's 0.2 m + half a cell, and room to spare
    span = np.sqrt(np.count_nonzero(~fits.occupied))  # cells across the free space, roughly
    queries = connected_queries(fits.occupied, pairs, np.random.default_rng(seed), 0.3 * span)
    if len(queries) < pairs:
        raise RuntimeError(f"{name}: found {len(queries)} of {pairs} start and goal pairs")
    out = []
    for k, (s, g) in enumerate(queries):
        (sx, sy), (gx, gy) = grid.centers([s, g])
        path = folder / f"{name}_{k}.toml"
        path.write_text(
            f'name = "{name}_{k}"\n[arena]\nmap = "{name}.yaml"\n{ROBOT}'
            f"[start]\nx = {sx:.3f}\ny = {sy:.3f}\n[goal]\nx = {gx:.3f}\ny = {gy:.3f}\n"
            "[sim]\nmax_time = 300.0\n"
        )
        out.append(path)
    return out


def stuck_scenario(source: Path) -> Path:
    """The scenario with a surprise disc over its goal, replanning off: the robot drives the
    whole way, then waits in front of the disc until ``max_time``."""
    path = source.with_name(source.stem + "_stuck.toml")
    path.write_text(
        source.read_text()
        + "[[surprises]]\non_path = 1.0\nradius = 1.0\nappear_at = 0.0\n"
        + '[navigation]\nreplan = "off"\n'
    )
    return path


def measure_map(scenario: Path, solvers: list[str], repeats: int) -> dict[str, Any]:
    """In this process: load, plan, and each solver on the map and in the empty arena,
    ``repeats`` times each, alternated."""
    t0 = time.perf_counter()
    sc = load_scenario(scenario)
    load_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    planned = plan(sc)
    plan_s = time.perf_counter() - t0
    empty = dataclasses.replace(planned, known=())
    out: dict[str, Any] = {
        "cells": sc.map_grid.occupied.size if sc.map_grid is not None else 0,
        "boxes": len(sc.map_boxes),
        "load_s": load_s,
        "plan_s": plan_s,
        "path_m": planned.path_length,
        "runs": {},
    }
    for solver in solvers:
        meds: dict[str, list[dict[str, float]]] = {"map": [], "empty": []}
        run: dict[str, Any] = {}
        inputs: dict[str, list[tuple[Any, ...]]] = {}
        for rep in range(repeats):
            # Alternate which goes first, so that a slow spell of the shared machine falls on
            # both; each repetition gives one ratio, and the page reports their median.
            order = (("map", planned), ("empty", empty))
            for label, p in order if rep % 2 == 0 else order[::-1]:
                tracker = make_tracker(p, solver=solver)
                if rep == 0:
                    inputs[label] = record_steps(tracker)
                t0 = time.perf_counter()
                sim = simulate(p, tracker)
                wall = time.perf_counter() - t0
                recs = sim.records
                meds[label].append(
                    {
                        "step": float(np.median([r.step_time_s for r in recs])),
                        "p95": float(np.percentile([r.step_time_s for r in recs], 95)),
                        "fill": float(np.median([r.fill_time_s for r in recs])),
                        "solve": float(np.median([r.solve_time_s for r in recs])),
                        "iters": float(np.median([r.iterations or 0 for r in recs])),
                        "iters_mean": float(np.mean([r.iterations or 0 for r in recs])),
                    }
                )
                if label == "map":
                    run.update(
                        reached=sim.reached_goal,
                        collisions=sim.collisions,
                        clearance_m=sim.min_clearance_m,
                        sim_s=wall,
                    )
        for label in ("map", "empty"):
            for key in meds[label][0]:
                scale = 1.0 if key.startswith("iters") else 1e3
                run[f"{label}_{key}"] = scale * float(np.median([m[key] for m in meds[label]]))
        pairs = zip(meds["map"], meds["empty"], strict=True)
        run["ratio"] = float(np.median([m["step"] / e["step"] for m, e in pairs]))
        replayed = replay_steps({"map": planned, "empty": empty}, inputs, solver, repeats)
        run.update({f"{label}_replayed": 1e3 * v for label, v in replayed.items()})
        run["ratio_replayed"] = replayed["map"] / replayed["empty"]
        if kernels.enabled():  # the same replay on the numpy path, in this process
            with kernels.disabled():
                plain = replay_steps({"map": planned, "empty": empty}, inputs, solver, repeats)
            run.update({f"{label}_numpy": 1e3 * v for label, v in plain.items()})
            run["ratio_numpy"] = plain["map"] / plain["empty"]
        out["runs"][solver] = run
    return out


def record_steps(tracker: Any) -> list[tuple[Any, ...]]:
    """The inputs of every call of ``tracker.step`` from now on, appended to the list returned."""
    calls: list[tuple[Any, ...]] = []
    step = tracker.step

    def recording(state: Any, t: float, obstacles: Any = ()) -> Any:
        calls.append((np.array(state, dtype=float), t, obstacles))
        return step(state, t, obstacles)

    tracker.step = recording
    return calls


def replay_steps(
    plans: dict[str, Any], inputs: dict[str, list[tuple[Any, ...]]], solver: str, repeats: int
) -> dict[str, float]:
    """The recorded steps given again, in order, to a new tracker, ``repeats`` times for each
    plan (alternated): the median over the steps of each step's least time, in seconds.

    The same inputs give the same QPs, so the least of a step's times leaves out most of the
    slow spells of a shared machine that a median over closed-loop runs still feels. Each
    repetition takes fresh copies of the recorded obstacle sets, so that their windows and
    subsets are built at the steps where the run built them, as in a run.
    """
    times: dict[str, list[list[float]]] = {label: [] for label in plans}
    for rep in range(repeats):
        for label in list(plans) if rep % 2 == 0 else list(plans)[::-1]:
            steps = replay_once(plans[label], inputs[label], solver)
            times[label].append([rec.step_time_s for _, rec in steps])
    return {label: float(np.median(np.min(t, axis=0))) for label, t in times.items()}


def replay_once(p: Any, calls: list[tuple[Any, ...]], solver: str) -> list[tuple[Any, Any]]:
    """The recorded calls given to a new tracker, with fresh copies of their obstacle sets:
    each step's control and record."""
    tracker = make_tracker(p, solver=solver)
    fresh: dict[int, ObstacleSet] = {}
    out = []
    for state, t, obs in calls:
        if id(obs) not in fresh:
            fresh[id(obs)] = ObstacleSet(obs.obstacles)
        out.append(tracker.step(state, t, fresh[id(obs)]))
    return out


def measure_stuck(scenario: Path) -> dict[str, Any]:
    """In this process: the stuck run to ``max_time``."""
    planned = plan(load_scenario(scenario))
    t0 = time.perf_counter()
    sim = simulate(planned, make_tracker(planned))
    return {
        "termination": sim.termination,
        "steps": len(sim.records),
        "boxes": len(planned.scenario.map_boxes),
        "collisions": sim.collisions,
        "clearance_m": sim.min_clearance_m,
        "sim_s": time.perf_counter() - t0,
    }


def peak_rss_mb() -> float:
    """This process's peak resident memory in MB: VmHWM, the high-water mark of its own address
    space. (getrusage's ru_maxrss would also count the parent's pages from before exec.)"""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmHWM in /proc/self/status")


def run_child(kind: str, *args: str) -> dict[str, Any]:
    """This script in a child process of its own (``--child KIND ARGS``): its JSON result."""
    argv = [sys.executable, str(Path(__file__).resolve()), "--child", kind, *args]
    out = subprocess.run(argv, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {out.returncode}: {out.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def child_main(kind: str, args: list[str], solvers: list[str], repeats: int) -> None:
    """What a child process measures, printed as one JSON line (last), with its peak RSS."""
    if kind == "map":
        data = measure_map(Path(args[0]), solvers, repeats)
    elif kind == "stuck":
        data = measure_stuck(Path(args[0]))
    else:  # the CLI's bench, as a user runs it
        from linmpc.cli import main as cli

        code = cli(
            ["bench", *args[1:], "--controllers", "ltv:osqp", "--no-plots", "--json", args[0]]
        )
        data = {"exit": code}
    data["peak_mb"] = peak_rss_mb()
    print(json.dumps(data))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=2000, help="canvas side in cells")
    parser.add_argument("--solvers", default="osqp,piqp,proxsuite")
    parser.add_argument("--repeats", type=int, default=5, help="map and empty runs, alternated")
    parser.add_argument("--out", default="docs/benchmarks/maps.md")
    parser.add_argument("--child", nargs="+", metavar="ARG", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child_main(args.child[0], args.child[1:], args.solvers.split(","), args.repeats)
        return
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenarios: dict[str, list[Path]] = {}
        for seed, name in enumerate(MAPS):
            write_map(folder, name, args.size)
            scenarios[name] = write_scenarios(folder, name, 3, seed)
        per_map = {}
        for name, files in scenarios.items():
            per_map[name] = run_child(
                "map", str(files[0]), "--solvers", args.solvers, "--repeats", str(args.repeats)
            )
            print(name, json.dumps(per_map[name]), flush=True)
        stuck = run_child("stuck", str(stuck_scenario(scenarios["willow_like"][0])))
        print("stuck", stuck, flush=True)
        twelve = [str(p) for name in BENCHED for p in scenarios[name]]
        bench = run_child("bench", str(folder / "b.json"), *twelve)
        print("bench", bench, flush=True)
        bench["rows"] = json.loads((folder / "b.json").read_text())
    report(args, per_map, stuck, bench, time.perf_counter() - started)


def report(
    args: argparse.Namespace,
    per_map: dict[str, dict[str, Any]],
    stuck: dict[str, Any],
    bench: dict[str, Any],
    elapsed: float,
) -> None:
    solvers = args.solvers.split(",")
    maps_rows, step_rows, parts_rows, numpy_rows = [], [], [], []
    for name, d in per_map.items():
        res, yaw, bits = MAPS[name][1], MAPS[name][3], MAPS[name][4]
        maps_rows.append(
            [
                name,
                f"{int(np.sqrt(d['cells']))}^2" if d["cells"] else "-",
                f"{res:g}",
                f"{bits}-bit" + (f", yaw {yaw:g}" if yaw else ""),
                d["boxes"],
                f"{d['peak_mb']:.0f}",
                f"{d['load_s']:.2f}",
                f"{d['plan_s']:.2f}",
                f"{d['path_m']:.1f}",
            ]
        )
        for solver in solvers:
            r = d["runs"][solver]
            step_rows.append(
                [
                    name,
                    solver,
                    "yes" if r["reached"] else "no",
                    r["collisions"],
                    f"{r['clearance_m']:.3f}",
                    f"{r['map_step']:.3f}",
                    f"{r['map_p95']:.3f}",
                    f"{r['empty_step']:.3f}",
                    f"{r['ratio']:.2f}x",
                    f"{r['map_replayed']:.3f} / {r['empty_replayed']:.3f}",
                    f"{r['ratio_replayed']:.2f}x",
                ]
            )
            if "ratio_numpy" in r:
                numpy_rows.append((name, solver, r))
            parts_rows.append(
                [
                    name,
                    solver,
                    f"{r['map_fill']:.3f} / {r['empty_fill']:.3f}",
                    f"{r['map_solve']:.3f} / {r['empty_solve']:.3f}",
                    f"{r['map_iters']:.0f} / {r['empty_iters']:.0f}",
                    f"{r['map_iters_mean']:.1f} / {r['empty_iters_mean']:.1f}",
                ]
            )
    summary = [
        [
            s,
            *ratio_cells([d["runs"][s]["ratio"] for d in per_map.values()]),
            *ratio_cells([d["runs"][s]["ratio_replayed"] for d in per_map.values()]),
        ]
        for s in solvers
    ]
    stuck_data, stuck_peak = stuck, stuck["peak_mb"]
    rows, bench_peak = bench["rows"], bench["peak_mb"]
    reached = sum(1 for r in rows if r["reached_goal"])
    collisions = sum(int(r["collisions"]) for r in rows)
    worst = min(np.inf if r["min_clearance_m"] is None else r["min_clearance_m"] for r in rows)
    lines = [
        "# Real maps at scale",
        "",
        f"Generated by `python benchmarks/maps.py --size {args.size} --solvers {args.solvers} "
        f"--repeats {args.repeats}` "
        f"in {elapsed / 60:.1f} min. The maps are `planners.generate.slam_map` buildings (rooms, "
        "doors, diagonal walls, speckle, unseen patches) in canvases of unknown cells, written as "
        "map_saver writes them; every scenario has `[robot] radius = 0.2`. Each map runs in a "
        "child process of its own, and its peak resident memory (its own VmHWM) covers "
        "loading, planning and all the runs. The empty arena is the same plan and reference with "
        f"no known obstacle, run alternately with the map in the same process ({args.repeats} "
        "of each, the first of each pair in turn): a ratio is the median over the pairs of the "
        "map's median step over the empty arena's.",
        "",
        machine_note(("numpy", "scipy", "osqp", "piqp", "proxsuite")),
        "",
        "## Maps: memory, load and plan",
        "",
        markdown_table(
            [
                "map",
                "cells",
                "m per cell",
                "image",
                "boxes",
                "peak RSS MB",
                "load s",
                "plan s",
                "path m",
            ],
            maps_rows,
        ),
        "",
        "## Step time: map against empty arena",
        "",
        markdown_table(
            [
                "map",
                "solver",
                "reached",
                "collisions",
                "min clearance m",
                "map median ms",
                "map p95 ms",
                "empty median ms",
                "map / empty",
                "replayed ms, map / empty",
                "replayed map / empty",
            ],
            step_rows,
        ),
        "",
        "`replayed`: the steps of the first map run and of the first empty run given again, in "
        f"order, to a new tracker, {args.repeats} times each (alternated); each step's least "
        "time, then the median over the steps. The same inputs make the same QPs, so this leaves "
        "out most of the slow spells of the shared machine that the closed-loop medians still "
        "feel (the sim's own work between steps is left out too); each repetition takes fresh "
        "copies of the obstacle sets, so that the windows of `near` are built where the run "
        "built them.",
        "",
        "Target: the step on a map within 1.5x of the same tracker in an empty arena, for every "
        "native solver.",
        "",
        markdown_table(
            [
                "solver",
                "median ratio",
                "worst ratio",
                "within 1.5x",
                "replayed, median",
                "replayed, worst",
                "replayed, within 1.5x",
            ],
            summary,
        ),
        "",
        *numpy_section(numpy_rows, args.repeats),
        "Where the step's time goes, map / empty (medians over the steps, then over the "
        "repetitions): `fill` is the tracker's own work before the solver is called "
        "(linearising, the obstacle cuts, the bounds), `solve` the solver's own time.",
        "",
        markdown_table(
            [
                "map",
                "solver",
                "fill ms",
                "solve ms",
                "iterations, median",
                "iterations, mean",
            ],
            parts_rows,
        ),
        "",
        "## Worst cases for memory",
        "",
        "- Stuck until `max_time = 300` s (a surprise over the goal, replanning off) on "
        f"`willow_like` ({stuck_data['boxes']} boxes): {stuck_data['steps']} steps, termination "
        f"`{stuck_data['termination']}`, {stuck_data['collisions']} collisions (least clearance "
        f"{stuck_data['clearance_m']:.3f} m), "
        f"{stuck_data['sim_s']:.1f} s of wall time, **peak RSS {stuck_peak:.0f} MB** "
        "(target 1 GB).",
        f"- `linmpc bench` over 12 map scenarios (three on each of {', '.join(BENCHED)}, "
        f"`ltv:osqp`): {reached}/{len(rows)} reached, {collisions} collisions, worst clearance "
        f"{worst:.3f} m, **peak RSS {bench_peak:.0f} MB** (target 2 GB).",
        "",
    ]
    write_page(args.out, "\n".join(lines), keep_from=NOTES)
    print("wrote", args.out)


def numpy_section(runs: list[tuple[str, str, dict[str, Any]]], repeats: int) -> list[str]:
    """The replay with the compiled kernel against the same replay on the numpy path (empty
    when numba is not installed: then every figure above is the numpy path's)."""
    if not runs:
        return [
            "numba is not installed here: every figure above is the numpy path's (without the "
            "`fast` extra).",
            "",
        ]
    return [
        "## The compiled kernel against the numpy path",
        "",
        "The replay above (with the `fast` extra's compiled kernel for the nearest boxes' cuts) "
        f"and the same recorded steps replayed on the numpy path (`kernels.disabled()`), "
        f"{repeats} times each, in the same process:",
        "",
        markdown_table(
            [
                "map",
                "solver",
                "kernel ms, map / empty",
                "kernel map / empty",
                "numpy ms, map / empty",
                "numpy map / empty",
            ],
            [
                [
                    name,
                    solver,
                    f"{r['map_replayed']:.3f} / {r['empty_replayed']:.3f}",
                    f"{r['ratio_replayed']:.2f}x",
                    f"{r['map_numpy']:.3f} / {r['empty_numpy']:.3f}",
                    f"{r['ratio_numpy']:.2f}x",
                ]
                for name, solver, r in runs
            ],
        ),
        "",
        markdown_table(
            ["solver", "numpy, median", "numpy, worst", "numpy, within 1.5x"],
            [
                [s, *ratio_cells([r["ratio_numpy"] for _, solver, r in runs if solver == s])]
                for s in dict.fromkeys(solver for _, solver, _ in runs)
            ],
        ),
        "",
    ]


def ratio_cells(ratios: list[float]) -> list[str]:
    """The median and the worst of the maps' ratios, and whether the worst is within 1.5x."""
    worst = max(ratios)
    return [f"{np.median(ratios):.2f}x", f"{worst:.2f}x", "yes" if worst <= 1.5 else "no"]


if __name__ == "__main__":
    main()
