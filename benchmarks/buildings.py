"""Live and smooth in real buildings: surprises placed on the path in aisles, corridors and doors
of two real SLAM maps (``benchmarks/maps``, see its SOURCES.md) and of generated buildings
(:func:`planners.generate.slam_map`), for each controller, reference and replanning setting:
reached, ``unreachable`` where the way is truly sealed (the planner finds no path on the map with
the surprise), collisions (at fault), calmness (runs that chatter, steps backwards), time to goal.

    python benchmarks/buildings.py [--cases 100] [--seed 0] [--generated 2]
        [--controllers ltv:osqp,ltv:piqp,nmpc:ipopt] [--references time,progress]
        [--replans off,blocked] [--nmpc-cases 20] [--workers 2] [--rows FILE] [--before ROWS]
        [--out docs/benchmarks/buildings.md]

The NMPC runs the first ``--nmpc-cases`` cases only (its step is ten times the LTV's).
``--before`` takes the rows (``--rows``) of the same command on the tree before a change.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import tempfile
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
from scipy import ndimage

from planners import OccupancyGrid
from planners.generate import connected_queries, slam_map
from planners.maps import write_ros_map

MAPS = Path(__file__).resolve().parent / "maps"
REAL = ("aws_bookstore", "aws_small_house")
ROBOT = {"radius": 0.2, "v_max": 1.0, "w_max": 1.5}
SPEED = 0.5  # m/s, the reference's cruise speed
NOTES = "## Notes"
PACKAGES = ("numpy", "scipy", "osqp", "piqp", "casadi")  # the versions a page names
CHATTER = 3  # sign changes of w in a second: linmpc.sim.metrics.CHATTER
KEEP = (
    "reached_goal",
    "termination",
    "time_to_goal_s",
    "collisions",
    "collisions_at_fault",
    "min_clearance_m",
    "w_sign_changes_max",
    "reversals",
    "replans",
    "step_time_ms.median",
    "error",
)


def building_maps(folder: Path, generated: int, seed: int) -> dict[str, Path]:
    """The real maps and ``generated`` buildings of 20 x 20 m at 0.05 m, by name."""
    out = {name: MAPS / name / "map.yaml" for name in REAL}
    for k in range(generated):
        occ, unknown = slam_map((400, 400), np.random.default_rng([seed, k]), mapped=0.8, room=60)
        out[f"generated_{k}"] = write_ros_map(
            folder / f"generated_{k}.yaml", occ, 0.05, (0.0, 0.0), unknown=unknown, bits=8
        )
    return out


def place(width: float) -> str:
    """The kind of place a surprise stands in, by the free width there (metres)."""
    return "door" if width < 1.2 else "corridor" if width < 2.4 else "room"


def cases(count: int, seed: int, maps: dict[str, Path]) -> list[dict[str, Any]]:
    """``count`` scenarios, round the maps in turn: a start and a goal at least 6 m apart in one
    free region, a surprise of 0.2 to 0.8 m on the planned path (30 to 70 % along it, seen from
    the start), each with where it stands (its place and the free width there) and whether the
    way is truly sealed (no path on the map with the surprise as a known disc)."""
    from linmpc.errors import PlanningError
    from linmpc.scenarios.files import parse_scenario
    from linmpc.scenarios.planning import plan

    rng = np.random.default_rng(seed)
    names = list(maps)
    grids = {name: OccupancyGrid.from_ros_yaml(path) for name, path in maps.items()}
    free = {  # metres from each cell to the nearest blocked one
        name: ndimage.distance_transform_edt(~grid.occupied) * grid.resolution
        for name, grid in grids.items()
    }
    out: list[dict[str, Any]] = []
    attempts = 0
    while len(out) < count and attempts < 20 * count:
        attempts += 1
        name = names[len(out) % len(names)]
        grid = grids[name]
        fits = grid.inflate(ROBOT["radius"] + 0.15, border=True)
        pair = connected_queries(fits.occupied, 1, rng, 6.0 / grid.resolution)
        if not pair:
            continue
        (sx, sy), (gx, gy) = grid.centers(list(pair[0]))
        heading = float(np.arctan2(gy - sy, gx - sx))
        radius, along = float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.3, 0.7))
        scenario: dict[str, Any] = {
            "name": f"{name}_{len(out):03d}",
            "arena": {"map": str(maps[name])},
            "robot": dict(ROBOT),
            "start": {"x": float(sx), "y": float(sy), "theta": heading},
            "goal": {"x": float(gx), "y": float(gy)},
            "mpc": {"reference_speed": SPEED},
            "surprises": [{"on_path": along, "radius": radius, "appear_at": 0.0}],
        }
        try:
            planned = plan(parse_scenario(scenario, source=scenario["name"]))
        except Exception:  # a start or goal the scenario's own checks refuse: draw again
            continue
        disc = planned.surprises[0]
        length = planned.path_length
        scenario["sim"] = {"max_time": round(30.0 + 3.0 * length / SPEED, 1)}
        row, col = grid.cell_of(disc.x, disc.y)
        width = 2.0 * float(free[name][row, col])
        disc_row = {"x": disc.x, "y": disc.y, "radius": radius}
        known = dict(scenario, surprises=[], obstacles=[disc_row])
        try:
            plan(parse_scenario(known, source=scenario["name"]))
            sealed = False
        except PlanningError:
            sealed = True
        except Exception:  # the disc over the start or the goal: not a case of this page
            continue
        out.append(
            {
                "scenario": scenario,
                "map": name,
                "radius": radius,
                "width": width,
                "place": place(width),
                "sealed": sealed,
                "length": length,
            }
        )
    return out


def tasks(args: argparse.Namespace, found: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every run: each case with each controller, reference and replanning setting (the NMPC
    on the first ``--nmpc-cases``)."""
    out = []
    for k, case in enumerate(found):
        for controller in args.controllers.split(","):
            if controller.startswith("nmpc") and k >= args.nmpc_cases:
                continue
            for reference in args.references.split(","):
                for replan in args.replans.split(","):
                    out.append(
                        {
                            "key": f"{case['scenario']['name']}|{controller}|{reference}|{replan}",
                            "scenario": case["scenario"],
                            "controller": controller,
                            "settings": {"mpc.reference": reference, "navigation.replan": replan},
                        }
                    )
    return out


def run(task: dict[str, Any]) -> dict[str, Any]:
    """One task's row."""
    from linmpc.experiments.tasks import Task, run_row

    row = run_row(
        Task(
            task["key"],
            task["scenario"],
            task["controller"],
            None,
            task["settings"],
            time_limit=900.0,
        )
    )
    return {"key": task["key"], **{k: row.get(k) for k in KEEP}}


def _groups(rows: dict[str, dict[str, Any]]) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for key, row in rows.items():
        name, controller, reference, replan = key.split("|")
        groups.setdefault((controller, reference, replan), []).append(dict(row, name=name))
    return groups


def _outcomes(runs: list[dict[str, Any]], sealed: dict[str, bool]) -> dict[str, Any]:
    """What a group of runs did: reached, rightly and wrongly unreachable, the rest not
    reached, collisions, calmness."""
    right = sum(1 for r in runs if r.get("termination") == "unreachable" and sealed[r["name"]])
    wrong = sum(1 for r in runs if r.get("termination") == "unreachable" and not sealed[r["name"]])
    reached = sum(1 for r in runs if r.get("reached_goal"))
    return {
        "reached": reached,
        "right": right,
        "wrong": wrong,
        "stuck": len(runs) - reached - right - wrong,
        "hit": sum(1 for r in runs if (r.get("collisions") or 0) > 0),
        "samples": sum(int(r.get("collisions") or 0) for r in runs),
        "fault": sum(int(r.get("collisions_at_fault") or 0) for r in runs),
        "shaky": sum(1 for r in runs if (r.get("w_sign_changes_max") or 0) >= CHATTER),
        "flips": max((int(r.get("w_sign_changes_max") or 0) for r in runs), default=0),
        "back": sum(int(r.get("reversals") or 0) for r in runs),
    }


def page(
    rows: dict[str, dict[str, Any]],
    found: list[dict[str, Any]],
    args: argparse.Namespace,
    minutes: float,
    before: dict[str, dict[str, Any]] | None = None,
) -> str:
    """The markdown page of the rows (and of the tree before's, beside them)."""
    sealed = {c["scenario"]["name"]: c["sealed"] for c in found}
    length = {c["scenario"]["name"]: c["length"] for c in found}
    earlier = _groups(before or {})
    table = []
    for (controller, reference, replan), runs in sorted(_groups(rows).items()):
        got = _outcomes(runs, sealed)
        ratios = [
            r["time_to_goal_s"] / (length[r["name"]] / SPEED)
            for r in runs
            if r.get("reached_goal") and r.get("time_to_goal_s")
        ]
        was = "-"
        if (controller, reference, replan) in earlier:
            then = _outcomes(earlier[(controller, reference, replan)], sealed)
            was = f"{then['reached'] + then['right']}, {then['hit']}, {then['shaky']}"
        table.append(
            [
                controller,
                reference,
                replan,
                str(len(runs)),
                f"{got['reached']} + {got['right']}",
                str(got["wrong"]),
                str(got["stuck"]),
                f"{got['hit']} ({got['samples']}, {got['fault']})",
                f"{got['shaky']} (up to {got['flips']})",
                str(got["back"]),
                f"{np.median(ratios):.2f}" if ratios else "-",
                was,
            ]
        )
    head = [
        "controller",
        "reference",
        "replan",
        "runs",
        "reached + rightly unreachable",
        "unreachable, way open",
        "not reached",
        "runs with a collision (samples, at fault)",
        "runs that chatter (most flips a second)",
        "steps backwards",
        "time to goal / planned, median",
        "before: right, with a collision, chatter",
    ]
    places: dict[str, int] = {}
    for case in found:
        places[case["place"]] = places.get(case["place"], 0) + 1
    text = [
        *page_head(
            "Real buildings: surprises in aisles, corridors and doors",
            "buildings.py",
            minutes,
            PACKAGES,
        ),
        f"{len(found)} cases on the maps {', '.join(sorted({c['map'] for c in found}))}: a "
        f"robot of {ROBOT['radius']} m radius ({ROBOT['v_max']} m/s, {ROBOT['w_max']} rad/s, "
        f"reference speed {SPEED} m/s) from a start to a goal at least 6 m apart, a surprise of "
        "0.2 to 0.8 m on the planned path, 30 to 70 % along it, seen from the start; by the free "
        "width where it stands, "
        + ", ".join(f"{n} in a {k}" for k, n in sorted(places.items()))
        + f" (a door under 1.2 m, a corridor under 2.4 m); {sum(c['sealed'] for c in found)} "
        "truly sealed (the planner finds no path on the map with the surprise as a known disc). "
        "*Rightly unreachable*: a run that ends `unreachable` where the way is sealed; a run "
        "*chatters* where w changes sign 3 or more times within one second. The NMPC runs the "
        f"first {args.nmpc_cases} cases.",
        "",
        markdown_table(head, table),
    ]
    return "\n".join(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--generated", type=int, default=2)
    parser.add_argument("--controllers", default="ltv:osqp,ltv:piqp,nmpc:ipopt")
    parser.add_argument("--references", default="time,progress")
    parser.add_argument("--replans", default="off,blocked")
    parser.add_argument("--nmpc-cases", type=int, default=20)
    add_run_options(parser)
    args = parser.parse_args()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        found = cases(args.cases, args.seed, building_maps(Path(folder), args.generated, args.seed))
        todo = tasks(args, found)
        rows = run_all(run, todo, args.workers)
    if args.rows:
        Path(args.rows).write_text(json.dumps({"cases": found, "rows": rows}, indent=1))
    before = json.loads(Path(args.before).read_text())["rows"] if args.before else None
    text = page(rows, found, args, (time.perf_counter() - started) / 60.0, before)
    print(text)
    if args.out:
        write_page(args.out, text, keep_from=NOTES)


if __name__ == "__main__":
    main()
