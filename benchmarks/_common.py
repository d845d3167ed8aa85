"""Helpers shared by the benchmark scripts: the machine note, markdown tables (from
:mod:`linmpc.experiments.report`) and the page writer (the wall-clock budget is
:class:`linmpc.experiments.tasks.Deadline`).

Importing this module also moves the benchmarks folder to the end of ``sys.path``. Python puts
a script's own folder first, and ``benchmarks/planners.py`` would then shadow the ``planners``
package for every script here; so each script imports this module before linmpc and planners.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from collections.abc import Sequence
from datetime import date
from importlib import metadata
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE] + [str(_HERE)]

from linmpc.experiments.report import markdown_table
from linmpc.io import write_text

__all__ = [
    "CLI",
    "energy_bound",
    "machine_note",
    "markdown_table",
    "timed",
    "tree_env",
    "write_page",
]

CLI = "import sys; from linmpc.cli import main; sys.exit(main(sys.argv[1:]))"
"""``python -c CLI ARGS`` is ``linmpc ARGS`` with the linmpc that PYTHONPATH finds first."""


def tree_env(tree: Path) -> dict[str, str]:
    """The environment of a fresh process that imports ``tree``'s linmpc, on one BLAS thread."""
    return {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1"}


def timed(tree: Path, args: list[str], cwd: Path) -> float:
    """Seconds of one fresh process running ``args`` against ``tree``'s linmpc."""
    started = time.perf_counter()
    subprocess.run(args, env=tree_env(tree), cwd=cwd, capture_output=True, check=True)
    return time.perf_counter() - started


def machine_note(packages: Sequence[str] = ("numpy", "scipy", "osqp")) -> str:
    """One markdown paragraph naming the machine, the Python and the packages measured."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    versions = []
    for name in packages:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return (
        f"Measured on {date.today().isoformat()}: {cpu}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}, Python {sys.version.split()[0]}; "
        f"{', '.join(versions)}. The machine is shared, so compare ratios within this table, "
        f"not absolute times across runs."
    )


def scratch(name: str) -> Path:
    """A benchmark's scratch folder, ``linmpc-NAME`` under ``$TMPDIR`` (or /tmp), made if it is
    not there."""
    folder = Path(os.environ.get("TMPDIR", "/tmp")) / f"linmpc-{name}"
    folder.mkdir(exist_ok=True)
    return folder


def add_run_options(parser: Any) -> None:
    """The options of a benchmark that runs tasks in a pool and writes a page beside the rows
    of the tree before: ``--workers``, ``--rows``, ``--before`` and ``--out``."""
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rows", default=None, help="also keep the rows here (JSON)")
    parser.add_argument("--before", default=None, help="rows of the tree before (JSON)")
    parser.add_argument("--out", default=None, help="the page to write (markdown)")


def run_all(run: Any, todo: Sequence[dict[str, Any]], workers: int) -> dict[str, dict[str, Any]]:
    """Each task's row by its key, ``run`` in a pool of ``workers`` processes; a line per row
    as it comes."""
    from concurrent.futures import ProcessPoolExecutor

    rows: dict[str, dict[str, Any]] = {}
    with ProcessPoolExecutor(workers) as pool:
        for k, row in enumerate(pool.map(run, todo, chunksize=1)):
            rows[row["key"]] = row
            print(f"{k + 1}/{len(todo)} {row['key']}", flush=True)
    return rows


def page_head(title: str, script: str, minutes: float, packages: Sequence[str]) -> list[str]:
    """A page's first lines: its title, the command that wrote it (this process's arguments)
    with the minutes it took, and the machine note."""
    command = " ".join([f"python benchmarks/{script}", *sys.argv[1:]])
    return [f"# {title}", "", f"`{command}`, {minutes:.1f} min.", "", machine_note(packages), ""]


def write_page(path: str | Path, text: str, keep_from: str | None = None) -> Path:
    """Write a benchmark page atomically (:func:`linmpc.io.write_text`), ending in one newline,
    its folder created if needed; return its path.

    With ``keep_from`` (a heading line), the page already there keeps its text from that
    heading on: notes written by hand under the generated tables, to be read again against
    the new numbers.
    """
    out = Path(path)
    if keep_from is not None and out.exists():
        old = out.read_text()
        at = old.find(keep_from + "\n")
        if at >= 0:
            text = text.rstrip("\n") + "\n\n" + old[at:]
    write_text(out, text.rstrip("\n") + "\n")
    return out


def energy_bound(distance: float, duration: float) -> float:
    """The least ``energy`` (m^2/s) that covers ``distance`` metres in ``duration`` seconds:
    ``distance^2 / duration``, at constant speed (Cauchy-Schwarz on ``sum(v_k) dt``).

    Parameters
    ----------
    distance : float
        Metres driven.
    duration : float
        Seconds taken (> 0).
    """
    return float(distance) ** 2 / float(duration)
