"""Obstacles as a sensor gives them: arrays new at every step (the same discs, jittered by a
millimetre), against the same array handed again. For each tree, side by side in fresh
processes: the step's CPU time (median, p99, max, max over median) with the collector on, and
the objects a step leaves in reference cycles (counted with the collector off).

    python benchmarks/sensor_arrays.py --old <tree> [--steps 1000]
        [--out docs/benchmarks/sensor_arrays.md]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _common import (  # first: see _common
    machine_note,
    markdown_table,
    scratch,
    tree_env,
    write_page,
)

HERE = Path(__file__).resolve().parents[1]

# Run with python -c in a scratch folder, so that the tree on PYTHONPATH is the linmpc imported.
WORKER = """
import gc, json, sys, time
import numpy as np
from linmpc import LTVTracker, Reference, exact_step

laps, steps, fresh = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "fresh"
lap = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 5.0], [0.0, 5.0]])
ref = Reference.from_path(np.vstack([lap] * laps + [lap[:1]]), dt=0.1, start_heading=0.0)
discs = np.array([[4.0, 2.5, 0.4], [9.5, 6.5, 0.3]])


def run(collector):
    tracker = LTVTracker(ref, arena=(-3.0, -3.0, 11.0, 8.0))
    rng = np.random.default_rng(0)
    state, cpu = np.zeros(3), []
    for k in range(50):
        u, _ = tracker.step(state, 0.1 * k, discs)
        state = exact_step(state, u, 0.1)
    gc.collect()
    if not collector:
        gc.disable()
    for k in range(50, 50 + steps):
        obstacles = discs + rng.normal(0.0, 1e-3, discs.shape) if fresh else discs
        started = time.process_time()
        u, _ = tracker.step(state, 0.1 * k, obstacles)
        cpu.append(time.process_time() - started)
        state = exact_step(state, u, 0.1)
    cycles = gc.collect()
    gc.enable()
    return np.array(cpu) * 1e3, cycles


cpu, _ = run(True)
_, cycles = run(False)
print(json.dumps({
    "median": float(np.median(cpu)), "p99": float(np.percentile(cpu, 99)),
    "max": float(cpu.max()), "cycles_per_step": cycles / steps,
    "path_m": float(np.hypot(*np.diff(ref.states[:, :2], axis=0).T).sum()),
}))
"""


def measure(tree: Path, laps: int, steps: int, fresh: bool, cwd: Path) -> dict[str, float]:
    args = [sys.executable, "-c", WORKER, str(laps), str(steps), "fresh" if fresh else "same"]
    out = subprocess.run(
        args, env=tree_env(tree), cwd=cwd, capture_output=True, text=True, check=True
    )
    return dict(json.loads(out.stdout))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the tree to compare against")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--out", default="docs/benchmarks/sensor_arrays.md")
    args = parser.parse_args()
    folder = scratch("sensor-arrays")
    trees = {"old": Path(args.old).resolve(), "new": HERE}
    rows = []
    for laps in (1, 4):
        for fresh in (False, True):
            for name, tree in trees.items():
                m = measure(tree, laps, args.steps, fresh, folder)
                rows.append(
                    [
                        f"{m['path_m']:.0f} m",
                        "new every step" if fresh else "the same array",
                        name,
                        f"{m['median']:.3f}",
                        f"{m['p99']:.3f}",
                        f"{m['max']:.3f}",
                        f"{m['max'] / m['median']:.1f}",
                        f"{m['cycles_per_step']:.1f}",
                    ]
                )
                print(rows[-1], flush=True)
    text = "\n".join(
        [
            "# Obstacles from a sensor",
            "",
            f"`python benchmarks/sensor_arrays.py --old <tree> --steps {args.steps}`: the LTV "
            "tracker (osqp, N = 20, the defaults) on a rectangular lap path driven 1 or 4 times, "
            "two static discs beside it given as an (n, 3) array at every step: the same array, "
            "or a new one with the discs moved by a millimetre (what a sensor gives). CPU time "
            "of the step after a 50-step warm-up, the garbage collector on; the last column "
            "counts, with the collector off, the objects left in reference cycles per step. "
            "Targets (issue 'On a real robot'): no object left in a cycle; the max step within "
            "5x the median.",
            "",
            machine_note(("numpy", "scipy", "osqp")),
            "",
            markdown_table(
                [
                    "path",
                    "obstacles",
                    "tree",
                    "step median ms",
                    "p99 ms",
                    "max ms",
                    "max / median",
                    "objects in cycles a step",
                ],
                rows,
            ),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
