"""Soak: many generated scenarios through planner and tracker, counting what went wrong.

Each scenario is random (discs, boxes, start, goal, heading, sometimes a surprise on the path;
see ``linmpc.generate.random_scenario``). For each one the counts are: planned (a path exists),
reached the goal, runs with a collision, runs with an input over its limits or not finite, runs
with fallback steps, and crashes (an exception other than the project's own PlanningError).
Failing scenarios are written as TOML files for ``linmpc run``. Writes docs/benchmarks/soak.md.

    python benchmarks/soak.py [--count 500] [--seed 0] [--solver osqp] [--replan blocked]

With replanning on (the default), a run that ends ``unreachable`` is checked: planning again
with every obstacle, the surprises included, known from the start must find no path either.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np
from _common import machine_note, markdown_table  # first: see _common

from linmpc.errors import PlanningError
from linmpc.generate import random_scenario, to_toml
from linmpc.pipeline import make_tracker, plan
from linmpc.scenario import parse_scenario
from linmpc.sim import simulate


def limits_broken(sim, v_max: float, w_max: float) -> bool:
    u = sim.controls
    return bool(
        not np.isfinite(u).all()
        or (np.abs(u[:, 0]) > v_max + 1e-9).any()
        or (np.abs(u[:, 1]) > w_max + 1e-9).any()
    )


def has_path(p) -> bool:  # type: ignore[no-untyped-def]
    """Whether a path exists with every obstacle of the run known from the start."""
    sc = p.scenario
    everything = dataclasses.replace(sc, obstacles=(*sc.obstacles, *p.surprises), surprises=())
    try:
        plan(everything)
    except PlanningError:
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solver", default="osqp")
    parser.add_argument("--replan", default="blocked", choices=("off", "blocked", "always"))
    parser.add_argument("--failures", default="soak-failures", help="folder for failing TOMLs")
    parser.add_argument("--out", default="docs/benchmarks/soak.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    counts: Counter[str] = Counter()
    statuses: Counter[str] = Counter()
    fails = Path(args.failures)
    start = time.perf_counter()
    for i in range(args.count):
        data = random_scenario(rng)
        data["name"] = f"soak-{args.seed}-{i}"
        data["navigation"] = {"replan": args.replan}
        counts["run"] += 1
        try:
            sc = parse_scenario(data, source=data["name"])
            try:
                p = plan(sc)
            except PlanningError:
                counts["no path"] += 1
                continue
            counts["planned"] += 1
            sim = simulate(p, make_tracker(p, solver=args.solver))
        except Exception:
            counts["crashes"] += 1
            fails.mkdir(exist_ok=True)
            (fails / f"{data['name']}.toml").write_text(to_toml(data))
            (fails / f"{data['name']}.txt").write_text(traceback.format_exc())
            continue
        statuses.update(rec.status for rec in sim.records)
        bad = []
        if sim.reached_goal:
            counts["reached"] += 1
        elif sim.termination == "unreachable" and not has_path(p):
            counts["unreachable, confirmed"] += 1
        else:
            bad.append(f"not reached ({sim.termination})")
            counts[f"ended {sim.termination}"] += 1
        counts["replans"] += sim.replans
        if sim.collisions:
            counts["runs with a collision (surprises included)"] += 1
            bad.append("collision")
        if sim.min_known_clearance_m < 0:
            counts["runs with a collision with a known obstacle"] += 1
            bad.append("known collision")
        if limits_broken(sim, sc.v_max, sc.w_max):
            counts["runs with an input over its limits or not finite"] += 1
            bad.append("limits")
        fallbacks = sum(rec.fallback is not None for rec in sim.records)
        if fallbacks:
            counts["runs with fallback steps"] += 1
            counts["fallback steps"] += fallbacks
        if bad:
            fails.mkdir(exist_ok=True)
            (fails / f"{data['name']}.toml").write_text(f"# {', '.join(bad)}\n" + to_toml(data))
        if (i + 1) % 25 == 0:
            print(f"{i + 1}/{args.count}: {dict(counts)}", flush=True)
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
    text = "\n\n".join(
        [
            f"# Soak: {args.count} generated scenarios ({args.solver})",
            f"Generated by `python benchmarks/soak.py --count {args.count} --seed {args.seed} "
            f"--solver {args.solver} --replan {args.replan}` in {elapsed / 60:.1f} min. "
            "Scenarios come from `linmpc.generate.random_scenario`: a 20 m arena, 2-9 discs, "
            "0-3 boxes, random start, goal and heading, and half of the time a disc that "
            f"appears on the planned path. Replanning is `{args.replan}`; *unreachable, "
            "confirmed* counts runs that ended `unreachable` where planning with every "
            "obstacle known (the surprises included) finds no path either. Failing scenarios "
            "are written as TOML to `soak-failures/`.",
            machine_note(("numpy", "scipy", "osqp")),
            table,
            status_table,
        ]
    )
    Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
