"""Fingerprints of the closed loop: a hash of every run's states and controls, and its median
step time, for two source trees side by side (a refactor must not change a single bit).

Each tree runs in its own process (``PYTHONPATH=TREE``), the trees alternating run by run, so
that both see the same machine load; the table gives, per run, whether the hashes match and
the ratio of the median step times (new over old).

    python benchmarks/fingerprint.py --old ../base --new . [--solvers osqp,piqp]
        [--horizons 10,20] [--scenarios paper,uturn] [--repeats 3] [--out FILE.md]

With ``--repeats R`` each run is made R times per tree, alternating, and the step times are
the median of the R runs' medians (the hashes must agree across repeats too).

With ``--old`` alone it prints the fingerprints of that tree as JSON lines.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

_WORKER = "--worker"
NOTES = "## Notes"  # the page keeps what is written by hand from this heading on


def fingerprint(scenario: str, solver: str, horizon: int) -> dict[str, object]:
    """Run one scenario with the public API of whatever linmpc is on the path."""
    import numpy as np

    import linmpc

    planned = linmpc.plan(linmpc.load_scenario(scenario))
    run = linmpc.simulate(planned, linmpc.make_tracker(planned, solver=solver, horizon=horizon))
    digest = hashlib.sha256()
    for array in (run.states, run.controls):
        digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    steps = [rec.step_time_s for rec in run.records]
    return {
        "scenario": scenario,
        "solver": solver,
        "horizon": horizon,
        "hash": digest.hexdigest()[:16],
        "steps": len(steps),
        "step_median_ms": 1e3 * float(np.median(steps)),
        "collisions": int(run.collisions),
        "reached": bool(run.reached_goal),
        "tree": str(Path(linmpc.__file__).resolve().parents[1]),
    }


def _in_tree(tree: str, scenario: str, solver: str, horizon: int) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve())}
    out = subprocess.run(
        [sys.executable, __file__, _WORKER, scenario, solver, str(horizon)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(tree).resolve(),
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == _WORKER:
        # This folder holds a planners.py that would shadow the package (see _common).
        here = Path(__file__).resolve().parent
        sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]
        print(json.dumps(fingerprint(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the tree to compare against")
    parser.add_argument("--new", default=None, help="the tree under test")
    parser.add_argument("--solvers", default="osqp,piqp")
    parser.add_argument("--horizons", default="10,20")
    parser.add_argument("--scenarios", default=None, help="names; default: the shipped suite")
    parser.add_argument("--repeats", type=int, default=1, help="runs per tree, alternating")
    parser.add_argument("--out", default=None, help="also write the table here (markdown)")
    args = parser.parse_args()
    suite = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
    names = (
        args.scenarios.split(",")
        if args.scenarios
        else sorted(p.stem for p in suite.glob("*.toml"))
    )
    runs = [
        (name, solver, int(h))
        for name in names
        for solver in args.solvers.split(",")
        for h in args.horizons.split(",")
    ]
    if args.new is None:
        for run in runs:
            print(json.dumps(_in_tree(args.old, *run)), flush=True)
        return
    import numpy as np

    rows, ratios, same = [], [], 0
    for run in runs:
        olds, news = [], []
        for _ in range(args.repeats):
            olds.append(_in_tree(args.old, *run))
            news.append(_in_tree(args.new, *run))
        old, new = olds[0], news[0]
        old["step_median_ms"] = float(np.median([o["step_median_ms"] for o in olds]))
        new["step_median_ms"] = float(np.median([o["step_median_ms"] for o in news]))
        match = len({o["hash"] for o in olds + news}) == 1
        same += match
        ratio = float(new["step_median_ms"]) / float(old["step_median_ms"])  # type: ignore[arg-type]
        ratios.append(ratio)
        rows.append(
            f"| {run[0]} | {run[1]} | {run[2]} | {old['hash']} "
            f"| {'same' if match else new['hash']} "
            f"| {old['step_median_ms']:.3f} | {new['step_median_ms']:.3f} | {ratio:.2f} |"
        )
        print(rows[-1], flush=True)
    head = [
        "| scenario | solver | N | old hash | new hash | old step ms | new step ms | new / old |",
        "|---|---|---|---|---|---|---|---|",
    ]
    tail = (
        f"\n{same} of {len(runs)} runs bit-identical; step time new / old: median "
        f"{np.median(ratios):.3f}, range {min(ratios):.2f} to {max(ratios):.2f}."
    )
    text = "\n".join(head + rows) + "\n" + tail
    print(tail)
    if args.out:
        from _common import machine_note, write_page

        command = " ".join(["python benchmarks/fingerprint.py", *sys.argv[1:]])
        head = [
            "# Refactors: the closed loop, bit for bit",
            "",
            f"`{command}` (old tree {args.old}, new tree {args.new or '-'}).",
            "",
            machine_note(("numpy", "scipy", "osqp", "piqp")),
            "",
            "Each run's plant states and controls are hashed (SHA-256 of their float64 bytes);",
            "the step time is the median of the run's steps, the median over the repeats.",
            "",
        ]
        write_page(args.out, "\n".join(head) + "\n" + text, keep_from=NOTES)


if __name__ == "__main__":
    main()
