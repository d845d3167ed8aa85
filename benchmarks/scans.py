"""A laser scan as the tracker's only obstacles: a corridor (walls at y = +-1.5 m) with a pillar
on the way, seen by an n-beam scan cast from the robot at every step. For each tree, side by
side in fresh processes: the step's CPU time (median, p99, max) with the scan as a
``LaserScan`` (new tree) or as (n, 3) discs of no size (either tree), and with no obstacles at
all, compiled and numpy; whether the robot arrived, and its least clearance from the true walls
and pillar (the scan's source, not the scan).

    python benchmarks/scans.py --old <tree> [--out docs/benchmarks/scans.md]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _common import machine_note, markdown_table, scratch, tree_env, write_page

HERE = Path(__file__).resolve().parents[1]

# Run with python -c in a scratch folder, so that the tree on PYTHONPATH is the linmpc imported.
WORKER = """
import json, sys, time
import numpy as np
import linmpc
from linmpc import LTVTracker, Reference, exact_step

beams, form, compiled = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "compiled"


def cast(state):
    a = state[2] + np.linspace(-np.pi, np.pi, beams, endpoint=False)
    d = np.column_stack([np.cos(a), np.sin(a)])
    r = np.full(beams, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for wall in (-1.5, 1.5):
            t = (wall - state[1]) / d[:, 1]
            r = np.where((t > 0) & (t < r), t, r)
        f = state[:2] - [15.0, 0.9]
        b, c = d @ f, f @ f - 0.09
        t = -b - np.sqrt(b * b - c)
        r = np.where((b * b > c) & (t > 0) & (t < r), t, r)
    return a, r


def obstacles(state):
    if form == "none":
        return None
    a, r = cast(state)
    if form == "scan":
        return linmpc.LaserScan(r, -np.pi, 2 * np.pi / beams, range_max=8.0, pose=tuple(state))
    hit = r < 8.0
    xy = state[:2] + np.column_stack([np.cos(a), np.sin(a)])[hit] * r[hit, None]
    return np.column_stack([xy, np.zeros(len(xy))])


ref = Reference.from_path(np.array([[0.0, -0.3], [29.0, 0.6]]), dt=0.1, start_heading=0.0)
tracker = LTVTracker(ref, arena=(-1.0, -2.0, 31.0, 2.0), compiled=compiled)
pillar, radius = np.array([15.0, 0.9]), tracker.config.robot_radius
state, cpu, least = np.array([0.0, -0.3, 0.0]), [], np.inf
for k in range(450):
    seen = obstacles(state)
    started = time.process_time()
    u, _ = tracker.step(state, 0.1 * k, seen)
    if k >= 20:
        cpu.append(time.process_time() - started)
    state = exact_step(state, u, 0.1)
    gap = min(np.hypot(*(state[:2] - pillar)) - 0.3, 1.5 - abs(state[1])) - radius
    least = min(least, gap)
    if tracker.reached(state):
        break
cpu = np.array(cpu) * 1e3
print(json.dumps({"median": float(np.median(cpu)), "p99": float(np.percentile(cpu, 99)),
                  "max": float(cpu.max()), "reached": bool(tracker.reached(state)),
                  "time": 0.1 * (k + 1), "least": float(least)}))
"""


def measure(tree: Path, beams: int, form: str, compiled: bool, cwd: Path) -> dict[str, float]:
    mode = "compiled" if compiled else "numpy"
    args = [sys.executable, "-c", WORKER, str(beams), form, mode]
    out = subprocess.run(
        args, env=tree_env(tree), cwd=cwd, capture_output=True, text=True, check=True
    )
    return dict(json.loads(out.stdout))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the tree to compare against")
    parser.add_argument("--out", default="docs/benchmarks/scans.md")
    args = parser.parse_args()
    folder = scratch("scans")
    trees = {"old": Path(args.old).resolve(), "new": HERE}
    rows = []
    for compiled in (True, False):
        for name, tree in trees.items():
            free = measure(tree, 360, "none", compiled, folder)
            cases = [(0, "none", free)]
            for beams in (36, 360, 1080):
                forms = ("discs", "scan") if name == "new" else ("discs",)
                cases += [
                    (beams, form, measure(tree, beams, form, compiled, folder)) for form in forms
                ]
            for beams, form, m in cases:
                rows.append(
                    [
                        "compiled" if compiled else "numpy",
                        name,
                        {"none": "no obstacles", "discs": "(n, 3) discs", "scan": "LaserScan"}[form]
                        + (f", {beams} beams" if beams else ""),
                        f"{m['median']:.3f}",
                        f"{m['p99']:.3f}",
                        f"{m['max']:.2f}",
                        f"{m['median'] / free['median']:.1f}",
                        f"{m['time']:.1f} s" if m["reached"] else f"no ({m['time']:.0f} s)",
                        f"{m['least']:.3f}",
                    ]
                )
                print(rows[-1], flush=True)
    text = "\n".join(
        [
            "# A laser scan as the obstacles",
            "",
            "`python benchmarks/scans.py --old <tree>`: the LTV tracker (osqp, N = 20, the "
            "defaults) along a 29 m corridor, its walls at y = +-1.5 m, a 0.3 m pillar at "
            "(15, 0.9) beside the reference, which runs through the pillar's grown disc; the "
            "tracker sees only a scan cast from the robot at every step (8 m range, no noise). "
            "CPU time of a step after a 20-step warm-up, 'x free' the median over the same "
            "tree's step with no obstacles (compiled or numpy alike); 'least clearance' is from "
            "the true walls and pillar. Targets (issue 'On a real robot'): a 1,080-beam scan "
            "within 2x the obstacle-free step; a 360-beam scan within 0.5 ms.",
            "",
            machine_note(("numpy", "scipy", "osqp", "numba")),
            "",
            markdown_table(
                [
                    "step",
                    "tree",
                    "obstacles",
                    "median ms",
                    "p99 ms",
                    "max ms",
                    "x free",
                    "arrived",
                    "least clearance m",
                ],
                rows,
            ),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
