"""Among people: generated crowds (:func:`linmpc.scenarios.generate.random_crowd`), the shipped
scenarios with moving discs, and the head-on, crossing and overtaking cases, for each
controller, horizon and reference; collisions (at fault and not), least clearance, time to goal
over the same walk without the crowd, runs that never arrive, and step times.

    python benchmarks/people.py [--crowds 200] [--seed 0] [--horizons 10,20,40]
        [--controllers ltv:osqp,ltv:piqp,nmpc:ipopt] [--references time,progress]
        [--workers 2] [--rows FILE] [--before ROWS] [--out docs/benchmarks/people.md]

``--before`` takes the rows (``--rows``) of the same command run on the tree before a change,
and puts its runs without a collision and colliding samples beside each row.

Reactive crowds (people who see the robot, from a crowd model) are benchmarks/reactive.py's.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import (  # first: see _common
    add_run_options,
    markdown_table,
    page_head,
    run_all,
    write_page,
)

NOTES = "## Notes"
PACKAGES = ("numpy", "scipy", "osqp", "piqp", "casadi")  # the versions a page names
CHATTER = 3  # sign changes of w in a second: linmpc.sim.metrics.CHATTER
CASES = ("crossing", "crossing_pair", "along_path")
HARD = ("head_on_5", "head_on_10", "head_on_offset", "crossing_45", "crossing_90", "crossing_two")
KEEP = (
    "reached_goal",
    "collisions",
    "collisions_at_fault",
    "min_clearance_m",
    "time_to_goal_s",
    "termination",
    "w_sign_changes_max",
    "reversals",
    "step_time_ms.median",
    "step_time_ms.max",
    "error",
)


def scenarios(count: int, seed: int) -> dict[str, dict[str, Any] | str]:
    """The crowds, the shipped moving scenarios and the hard moving cases, by name."""
    from cases import hard_cases, overtaking

    from linmpc.scenarios.generate import random_crowd

    out: dict[str, dict[str, Any] | str] = {}
    for k in range(count):
        crowd = random_crowd(np.random.default_rng([seed, k]))
        crowd["name"] = f"crowd_{k:03d}"
        out[crowd["name"]] = crowd
    out.update({name: name for name in CASES})
    hard = hard_cases()
    out.update({name: hard[name] for name in HARD})
    out["overtaking"] = overtaking()
    return out


def tasks(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every run: each scenario with each controller, horizon and reference, and each crowd
    once more without its people (the time it would take alone)."""
    out = []
    for name, source in scenarios(args.crowds, args.seed).items():
        for reference in args.references.split(","):
            settings = {"mpc.reference": reference}
            if isinstance(source, dict) and name.startswith("crowd"):
                alone = {**source, "surprises": [], "name": f"{name}_alone"}
                out.append(_task(f"{name}_alone", alone, "ltv:osqp", 20, settings))
            for controller in args.controllers.split(","):
                for horizon in (int(h) for h in args.horizons.split(",")):
                    out.append(_task(name, source, controller, horizon, settings))
    return out


def _task(
    name: str, source: Any, controller: str, horizon: int, settings: dict[str, Any]
) -> dict[str, Any]:
    return {
        "name": name,
        "scenario": source,
        "controller": controller,
        "horizon": horizon,
        "settings": settings,
    }


def run(task: dict[str, Any]) -> dict[str, Any]:
    """One task's row."""
    from linmpc.experiments.tasks import Task, run_row

    ref = task["settings"]["mpc.reference"]
    key = f"{task['name']}|{task['controller']}|{task['horizon']}|{ref}"
    row = run_row(
        Task(
            key,
            task["scenario"],
            task["controller"],
            task["horizon"],
            task["settings"],
            time_limit=600.0,
        )
    )
    return {"key": key, **{k: row.get(k) for k in KEEP}}


def page(
    rows: dict[str, dict[str, Any]],
    args: argparse.Namespace,
    minutes: float,
    before: dict[str, dict[str, Any]] | None = None,
) -> str:
    """The markdown page of the rows (and of the tree before's, beside them)."""
    alone = {}  # each crowd's walk without its people, by crowd and reference
    for key, row in rows.items():
        name, _, _, reference = key.split("|")
        if name.endswith("_alone"):
            alone[f"{name[: -len('_alone')]}|{reference}"] = row
    groups = _families(rows)
    earlier = _families(before or {})
    table = []
    for (family, controller, horizon, reference), runs in sorted(groups.items()):
        hit, samples, fault = _contacts(runs)
        clear = [r["min_clearance_m"] for r in runs if r.get("min_clearance_m") is not None]
        missed = sum(1 for r in runs if not r.get("reached_goal"))
        ratios = []
        for r in runs:
            base = alone.get(f"{r['name']}|{reference}")
            if base and base.get("time_to_goal_s") and r.get("time_to_goal_s"):
                ratios.append(r["time_to_goal_s"] / base["time_to_goal_s"])
        shaky = sum(1 for r in runs if (r.get("w_sign_changes_max") or 0) >= CHATTER)
        steps = [r["step_time_ms.median"] for r in runs if r.get("step_time_ms.median")]
        peak = [r["step_time_ms.max"] for r in runs if r.get("step_time_ms.max")]
        then = earlier.get((family, controller, horizon, reference))
        was = "-"
        if then:
            hit_then, samples_then, fault_then = _contacts(then)
            was = f"{len(then) - hit_then}/{len(then)}, {samples_then} ({fault_then})"
        table.append(
            [
                family,
                controller,
                horizon,
                reference,
                f"{len(runs) - hit}/{len(runs)}",
                f"{samples} ({fault})",
                was,
                f"{min(clear):+.3f}" if clear else "-",
                f"{np.median(ratios):.2f}" if ratios else "-",
                str(missed),
                str(shaky),
                f"{np.median(steps):.3f} / {max(peak):.1f}" if steps else "-",
            ]
        )
    head = [
        "case",
        "controller",
        "N",
        "reference",
        "runs without a collision",
        "colliding samples (at fault)",
        "before: runs without, samples (at fault)",
        "least clearance m",
        "time / alone, median",
        "not reached",
        "runs that chatter",
        "step median / max ms",
    ]
    text = [
        *page_head(
            "Among people: crowds, crossings, head-on and overtaking discs",
            "people.py",
            minutes,
            PACKAGES,
        ),
        f"*crowds*: {args.crowds} walks of 34 m through 4 to 16 people of "
        "`linmpc.scenarios.generate.random_crowd` (seeds `[seed, k]`): walkers crossing the "
        "robot's way about when it gets there, people coming at it, faster people from behind "
        "(up to 1.5 v_max), people standing on it; constant velocities, none of them known to "
        "the planner, replanning off. The shipped scenarios with moving discs, the hard "
        "moving cases of `benchmarks/cases.py` and `overtaking` (a disc at 3.5 m/s from "
        "behind, on the robot's line) beside them. A colliding sample is at fault where the "
        "robot moved towards what it touched (`collisions_at_fault`); *time / alone* is the "
        "time to goal over the same walk without its people (LTV, osqp, N = 20, the same "
        "reference); a run *chatters* where w changes sign 3 or more times within one second "
        "(`w_sign_changes_max`).",
        "",
        markdown_table(head, table),
    ]
    return "\n".join(text)


def _families(rows: dict[str, dict[str, Any]]) -> dict[tuple[str, str, str, str], list[Any]]:
    """The rows of each case (the crowds as one), controller, horizon and reference."""
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for key, row in rows.items():
        name, controller, horizon, reference = key.split("|")
        if name.endswith("_alone"):
            continue
        family = "crowds" if name.startswith("crowd") else name
        row = dict(row, name=name, reference=reference)
        groups.setdefault((family, controller, horizon, reference), []).append(row)
    return groups


def _contacts(runs: list[dict[str, Any]]) -> tuple[int, int, int]:
    """Runs with a collision, colliding samples, and samples at fault."""
    hit = sum(1 for r in runs if (r.get("collisions") or 0) > 0)
    samples = sum(int(r.get("collisions") or 0) for r in runs)
    fault = sum(int(r.get("collisions_at_fault") or 0) for r in runs)
    return hit, samples, fault


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crowds", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--horizons", default="10,20,40")
    parser.add_argument("--controllers", default="ltv:osqp,ltv:piqp,nmpc:ipopt")
    parser.add_argument("--references", default="time,progress")
    add_run_options(parser)
    args = parser.parse_args()
    todo = tasks(args)
    started = time.perf_counter()
    rows = run_all(run, todo, args.workers)
    if args.rows:
        Path(args.rows).write_text(json.dumps(rows, indent=1))
    before = json.loads(Path(args.before).read_text()) if args.before else None
    text = page(rows, args, (time.perf_counter() - started) / 60.0, before)
    print(text)
    if args.out:
        write_page(args.out, text, keep_from=NOTES)


if __name__ == "__main__":
    main()
