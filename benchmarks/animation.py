"""Animation: how long ``linmpc run SCENARIO --animate FILE.gif`` takes, side by side with
another tree (fresh processes, the trees alternating, medians of ``--repeats``), and the run
alone, so that the animation's own share shows.

    python benchmarks/animation.py --old <tree> [--scenario paper] [--repeats 3]
        [--out docs/benchmarks/animation.md]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _common import (  # first: see _common
    CLI,
    machine_note,
    markdown_table,
    scratch,
    timed,
    write_page,
)

HERE = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the tree to compare against")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="docs/benchmarks/animation.md")
    args = parser.parse_args()
    folder = scratch("animation")
    run = [sys.executable, "-c", CLI, "run", args.scenario, "--no-plots"]
    cases = {
        "the run alone": run,
        "the run and a GIF, 1024 px (the default)": [*run, "--animate", "a.gif"],
        "the run and a GIF, 520 px at 100 dpi": [
            *run,
            "--animate",
            "b.gif",
            "--animate-width",
            "520",
            "--animate-dpi",
            "100",
        ],
    }
    trees = {"old": Path(args.old).resolve(), "new": HERE}
    medians: dict[str, dict[str, float]] = {}
    for label, cmd in cases.items():
        times: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(args.repeats):
            for name, tree in trees.items():
                times[name].append(timed(tree, cmd, folder))
        medians[label] = {k: float(np.median(v)) for k, v in times.items()}
        print(label, medians[label], flush=True)
    alone = medians["the run alone"]
    rows = [
        [
            label,
            f"{m['old']:.1f}",
            f"{m['new']:.1f}",
            f"{m['new'] / m['old']:.2f}",
            "" if label == "the run alone" else f"{m['new'] - alone['new']:.1f}",
        ]
        for label, m in medians.items()
    ]
    text = "\n".join(
        [
            "# Animation",
            "",
            f"`python benchmarks/animation.py --old <tree> --scenario {args.scenario} --repeats "
            f"{args.repeats}`: wall time of a fresh process, median of the repeats, the two trees "
            "alternating. The last column is the new tree's time beyond the run alone: what the "
            "animation costs. Target: a GIF of `paper` in at most 20 s, its run included.",
            "",
            machine_note(("numpy", "matplotlib", "pillow")),
            "",
            markdown_table(
                ["command", "old s", "new s", "new / old", "new, the animation's share s"], rows
            ),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
