"""Start-up: how long the command takes before it does anything, side by side with another
tree (each command run in a fresh process, alternating the trees, medians of ``--repeats``).

    python benchmarks/startup.py --old <tree> [--repeats 7] [--out docs/benchmarks/startup.md]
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
TINY = (
    "[arena]\nwidth = 6.0\nheight = 4.0\n[start]\nx = 1.0\ny = 2.0\n[goal]\nx = 5.0\ny = 2.0\n"
    "[sim]\nmax_time = 10.0\n"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the tree to compare against")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", default="docs/benchmarks/startup.md")
    args = parser.parse_args()
    folder = scratch("startup")
    (folder / "tiny.toml").write_text(TINY)
    py = sys.executable
    cases = {
        "import linmpc": [py, "-c", "import linmpc"],
        "linmpc --version": [py, "-c", CLI, "--version"],
        "linmpc --help": [py, "-c", CLI, "--help"],
        "linmpc run (a tiny scenario, no obstacle)": [
            py,
            "-c",
            CLI,
            "run",
            "tiny.toml",
            "--no-plots",
        ],
        "linmpc bench (the same, ltv:osqp)": [
            py,
            "-c",
            CLI,
            "bench",
            "tiny.toml",
            "--controllers",
            "ltv:osqp",
            "--no-plots",
        ],
    }
    trees = {"old": Path(args.old).resolve(), "new": HERE}
    rows = []
    for label, cmd in cases.items():
        times: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(args.repeats):
            for name, tree in trees.items():
                times[name].append(timed(tree, cmd, folder))
        old, new = (float(np.median(times[k])) for k in ("old", "new"))
        rows.append([label, f"{old:.3f}", f"{new:.3f}", f"{new / old:.2f}"])
        print(rows[-1], flush=True)
    text = "\n".join(
        [
            "# Start-up",
            "",
            f"`python benchmarks/startup.py --old <tree> --repeats {args.repeats}`: wall time of a "
            "fresh process, median of the repeats, the two trees alternating.",
            "",
            machine_note(("numpy", "scipy", "osqp", "numba")),
            "",
            markdown_table(["command", "old s", "new s", "new / old"], rows),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
