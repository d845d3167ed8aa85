"""Safety everywhere: the shipped suite and the hard cases of
`benchmarks/cases.py` across horizons, every native solver and the NMPC,
replanning on and off; reached, collisions and least clearance per run, for this tree and a previous
one side by side.

    python benchmarks/safety.py [--old TREE] [--horizons 10,20,30,40,60,80]
        [--solvers osqp,piqp,proxsuite] [--nmpc-horizons 20,40] [--scenarios a,b]
        [--workers 2] [--out docs/benchmarks/safety.md] [--rows FILE.json]

    python benchmarks/safety.py --tree TREE --rows old.json    # one tree's rows, kept
    python benchmarks/safety.py --tasks tasks.json ...         # the task list, for a worker
    PYTHONPATH=TREE python benchmarks/safety.py --worker tasks.json 2 > old.jsonl
    python benchmarks/safety.py --old-rows old.json --out ...  # this tree beside them
    python benchmarks/safety.py --set mpc.reference=progress ...  # a setting for every run

Each tree runs in its own process (``PYTHONPATH=TREE``) with its own pool of ``--workers``
processes, so the two trees run the same tasks on the same machine, one after the other. A run
counts as right when it reaches the goal without touching an obstacle, or, where the way is
sealed (``blocked_none``), when it ends ``unreachable`` or parks without touching one.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from _common import machine_note, markdown_table, write_page  # first: see _common

NOTES = "## Notes"  # the page keeps what is written by hand from this heading on
_WORKER = "--worker"
SEALED = ("blocked_none",)  # no way round: parking or `unreachable` is right
SEALED_WITHOUT_REPLAN = (
    "sealed_gap",
    "sealed_pocket",
    "blocked_near",
    "blocked_late",
    "blocked_edge",
    "blocked_disc",
    "blocked_none",
)
"""With replanning off the way the path takes is sealed (a way round exists only through
another gap, which the tracker is never told of): parking untouched is right."""
KEEP = (
    "termination",
    "reached_goal",
    "collisions",
    "min_clearance_m",
    "step_time_ms.median",
    "error",
    "task_time_s",
)


def tasks(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every run asked for, as JSON-ready task fields (scenario, controller, horizon,
    overrides)."""
    from cases import hard_cases

    from linmpc.scenarios.files import shipped_scenarios

    hard = hard_cases()
    names = args.scenarios.split(",") if args.scenarios else shipped_scenarios() + list(hard)
    out = []
    for name in names:
        source: str | dict[str, Any] = hard.get(name, name)
        for replan in ("blocked", "off"):
            runs = [(f"ltv:{s}", int(h)) for s in args.solvers.split(",") for h in args.horizons]
            runs += [("nmpc:ipopt", int(h)) for h in args.nmpc_horizons if args.nmpc_horizons]
            if name in MOVING and "10" in map(str, args.horizons):
                runs.append(("nmpc:ipopt", 10))  # the yardstick at N = 10 with moving discs
            for controller, horizon in runs:
                out.append(
                    {
                        "name": name,
                        "scenario": source,
                        "controller": controller,
                        "horizon": horizon,
                        "replan": replan,
                        "settings": dict(_setting(item) for item in args.set),
                    }
                )
    return out


def _setting(item: str) -> tuple[str, Any]:
    """``mpc.KEY=VALUE`` as a key and a value (a number or true/false where it reads as one)."""
    key, _, text = item.partition("=")
    try:
        return key, json.loads(text)
    except json.JSONDecodeError:
        return key, text


def run(task: dict[str, Any]) -> dict[str, Any]:
    """One task's row, with the linmpc this process imports."""
    from linmpc.experiments.tasks import Task, run_row

    key = f"{task['name']}|{task['controller']}|{task['horizon']}|{task['replan']}"
    row = run_row(
        Task(
            key,
            task["scenario"],
            task["controller"],
            task["horizon"],
            {**task.get("settings", {}), "navigation.replan": task["replan"]},
            time_limit=600.0,
        )
    )
    return {"key": key, **{k: row.get(k) for k in KEEP}}


def _worker(path: str, workers: int) -> None:
    todo = json.loads(Path(path).read_text())
    with ProcessPoolExecutor(workers) as pool:
        for row in pool.map(run, todo, chunksize=1):
            print(json.dumps(row), flush=True)


def in_tree(tree: str, todo: Sequence[dict[str, Any]], workers: int) -> dict[str, dict[str, Any]]:
    """The rows of ``todo`` run with the linmpc of ``tree``, by task key."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(list(todo), fh)
    env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve())}
    rows: dict[str, dict[str, Any]] = {}
    try:
        with subprocess.Popen(
            [sys.executable, __file__, _WORKER, fh.name, str(workers)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        ) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:
                row = json.loads(line)
                rows[row["key"]] = row
                print(f"{tree}: {len(rows)}/{len(todo)} {row['key']}", file=sys.stderr, flush=True)
    finally:
        os.unlink(fh.name)
    return rows


def read_rows(path: str) -> dict[str, dict[str, Any]]:
    """Rows kept by ``--rows`` (JSON), or the JSON lines a worker printed, by task key."""
    text = Path(path).read_text()
    try:
        kept = json.loads(text)
    except json.JSONDecodeError:  # one row a line
        kept = None
    if isinstance(kept, dict) and "new" in kept:
        return dict(kept["new"])
    rows = [json.loads(line) for line in text.splitlines() if line.strip()]
    return {row["key"]: row for row in rows}


def verdict(name: str, row: dict[str, Any] | None, replan: str = "blocked") -> str:
    """One run's verdict: ``ok``; ``parked`` (no collision, in front of a way sealed for it);
    ``escaped`` (a surprise appeared on the robot, which backed out and reached the goal: the
    collisions of its first moments are counted, and unavoidable); ``collides``; ``not
    reached`` (stalled, timeout, on a way that is open); ``n/a`` (a solver refused at that
    horizon); or ``error``."""
    if row is None:
        return "error"
    if row.get("error"):
        return "n/a" if "is refused at horizon" in str(row["error"]) else "error"
    hits = int(row.get("collisions") or 0)
    if name.startswith("on_robot") and row.get("reached_goal"):
        return "escaped"
    if hits:
        return "collides"
    if row.get("reached_goal"):
        return "ok"
    sealed = name in SEALED or (replan == "off" and name in SEALED_WITHOUT_REPLAN)
    return "parked" if sealed else "not reached"


MOVING = (
    "crossing",
    "crossing_pair",
    "along_path",
    "head_on_5",
    "head_on_10",
    "head_on_offset",
    "crossing_45",
    "crossing_90",
    "crossing_135",
    "crossing_two",
)
"""The scenarios with moving discs (the NMPC also runs them at N = 10)."""
RIGHT = ("ok", "parked", "escaped")
"""The verdicts that count as right."""


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == _WORKER:
        here = Path(__file__).resolve().parent
        sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]
        _worker(sys.argv[2], int(sys.argv[3]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default=None, help="a previous tree, run beside this one")
    parser.add_argument("--old-rows", default=None, help="its rows kept by an earlier --rows")
    parser.add_argument("--tasks", default=None, help="only write the task list here")
    parser.add_argument("--new-rows", default=None, help="this tree's rows, kept earlier")
    parser.add_argument("--tree", default=None, help="the tree to run (default: this one)")
    parser.add_argument("--horizons", type=lambda s: s.split(","), default="10,20,30,40,60,80")
    parser.add_argument("--solvers", default="osqp,piqp,proxsuite")
    parser.add_argument(
        "--nmpc-horizons", type=lambda s: s.split(",") if s else [], default="20,40"
    )
    parser.add_argument("--scenarios", default=None, help="names; default: suite + hard cases")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="mpc.KEY=VALUE",
        help="a scenario setting for every run (repeatable), e.g. mpc.reference=progress",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="the page to write (markdown)")
    parser.add_argument("--rows", default=None, help="also keep the rows here (JSON)")
    args = parser.parse_args()
    if isinstance(args.horizons, str):
        args.horizons = args.horizons.split(",")
    if isinstance(args.nmpc_horizons, str):
        args.nmpc_horizons = args.nmpc_horizons.split(",")
    here = args.tree or str(Path(__file__).resolve().parents[1])
    todo = tasks(args)
    if args.tasks:
        Path(args.tasks).write_text(json.dumps(todo))
        return
    new = read_rows(args.new_rows) if args.new_rows else in_tree(here, todo, args.workers)
    old = in_tree(args.old, todo, args.workers) if args.old else {}
    if args.old_rows:
        old = read_rows(args.old_rows)
    if args.rows:
        from linmpc.io import write_json

        write_json(args.rows, {"new": new, "old": old})
    text = page(todo, new, old, args)
    print(text)
    if args.out:
        command = " ".join(["python benchmarks/safety.py", *sys.argv[1:]])
        head = [
            "# Safety everywhere: every horizon, tight gaps, blocked ways, both controllers",
            "",
            f"`{command}`",
            "",
            machine_note(("numpy", "scipy", "osqp", "piqp", "proxsuite", "casadi")),
            "",
            "Right: reached untouched; parked untouched in front of a way sealed for it "
            "(`blocked_none`, and with replanning off every scenario whose surprise seals the "
            "way its path takes); escaped (a surprise on the robot, which backed out and "
            "reached: the collisions of its first moments are unavoidable and counted apart). "
            "`n/a`: ProxSuite is refused beyond its horizon. Least clearances leave out the "
            "surprises on the robot. The step medians come from runs made two at a time on a "
            "shared machine: the side-by-side ratio is in the notes.",
            "",
        ]
        figure = Path(args.out).with_name("safety.png")
        grid_figure(todo, new, figure)
        text += f"\n\n![Every run: this tree]({figure.name})\n"
        write_page(args.out, "\n".join(head) + text, keep_from=NOTES)


def page(
    todo: Sequence[dict[str, Any]],
    new: dict[str, dict[str, Any]],
    old: dict[str, dict[str, Any]],
    args: argparse.Namespace,
) -> str:
    """The summary per controller and replan setting, then per scenario, this tree beside the
    previous one."""

    def key(t: dict[str, Any]) -> str:
        return f"{t['name']}|{t['controller']}|{t['horizon']}|{t['replan']}"

    def tally(rows: dict[str, dict[str, Any]], group: Sequence[dict[str, Any]]) -> str:
        if not rows:
            return "-"
        got = [verdict(t["name"], rows.get(key(t)), t["replan"]) for t in group]
        counted = [g for g in got if g != "n/a"]
        right = sum(g in RIGHT for g in counted)
        hits = sum(
            int(rows[key(t)].get("collisions") or 0)
            for t, g in zip(group, got, strict=True)
            if g == "collides"
        )
        text = f"{right}/{len(counted)} right, {got.count('collides')} collide ({hits} samples)"
        if got.count("not reached"):
            text += f", {got.count('not reached')} not reached"
        return text

    def least(rows: dict[str, dict[str, Any]], group: Sequence[dict[str, Any]]) -> str:
        vals = [
            rows[key(t)].get("min_clearance_m")
            for t in group
            if key(t) in rows and not t["name"].startswith("on_robot")  # appears on it
        ]
        vals = [v for v in vals if isinstance(v, float)]
        return f"{min(vals):+.3f}" if vals else "-"

    by_ctrl: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for t in todo:
        by_ctrl.setdefault((t["controller"], t["replan"]), []).append(t)
    rows = [
        [c, r, tally(new, g), least(new, g), tally(old, g), least(old, g)]
        for (c, r), g in by_ctrl.items()
    ]
    summary = markdown_table(
        ["controller", "replan", "this tree", "least clearance m", "previous tree", "least m"],
        rows,
    )
    per: dict[str, list[dict[str, Any]]] = {}
    for t in todo:
        per.setdefault(t["name"], []).append(t)
    detail = []
    for name, group in per.items():
        wrong = [
            f"{t['controller'].split(':')[-1]} N={t['horizon']} {t['replan']}: "
            f"{verdict(name, new.get(key(t)), t['replan'])}"
            for t in group
            if verdict(name, new.get(key(t)), t["replan"]) not in (*RIGHT, "n/a")
        ]
        detail.append(
            [
                name,
                tally(new, group),
                least(new, group),
                tally(old, group),
                "; ".join(wrong[:6]) + (f"; ... {len(wrong) - 6} more" if len(wrong) > 6 else ""),
            ]
        )
    per_table = markdown_table(
        ["scenario", "this tree", "least clearance m", "previous tree", "this tree's misses"],
        detail,
    )
    return (
        "## Targets\n\n" + targets(todo, new, old) + "\n\n## Per controller\n\n"
        f"Horizons {', '.join(map(str, args.horizons))} for the LTV tracker, "
        f"{', '.join(map(str, args.nmpc_horizons)) or 'none'} for the NMPC; "
        "replanning `blocked` and `off`.\n\n" + summary + "\n\n## Per scenario\n\n" + per_table
    )


def targets(
    todo: Sequence[dict[str, Any]],
    new: dict[str, dict[str, Any]],
    old: dict[str, dict[str, Any]],
) -> str:
    """The issue's targets, each measured on this tree and the previous one."""
    import numpy as np

    def key(t: dict[str, Any]) -> str:
        return f"{t['name']}|{t['controller']}|{t['horizon']}|{t['replan']}"

    def pick(rows: dict[str, dict[str, Any]], keep: Any) -> list[tuple[dict[str, Any], str]]:
        out = []
        for t in todo:
            row = rows.get(key(t))
            if keep(t) and row is not None:
                out.append((t, verdict(t["name"], row, t["replan"])))
        return out

    def hits(rows: dict[str, dict[str, Any]], keep: Any) -> str:
        got = [(t, v) for t, v in pick(rows, keep) if v != "n/a"]
        bad = [t for t, v in got if v == "collides"]
        samples = sum(int(rows[key(t)].get("collisions") or 0) for t in bad)
        return f"{len(bad)} of {len(got)} runs ({samples} samples)" if rows else "-"

    def reach(rows: dict[str, dict[str, Any]], keep: Any) -> str:
        got = [(t, v) for t, v in pick(rows, keep) if v != "n/a"]
        right = sum(v in RIGHT for _, v in got)
        return f"{right} of {len(got)}" if rows else "-"

    def step(rows: dict[str, dict[str, Any]], keep: Any) -> float:
        vals = [rows[key(t)].get("step_time_ms.median") for t, v in pick(rows, keep)]
        vals = [v for v in vals if isinstance(v, float)]
        return float(np.median(vals)) if vals else float("nan")

    shipped = {t["name"] for t in todo if not isinstance(t["scenario"], dict)}

    def everywhere(t: dict[str, Any]) -> bool:
        moving_n10 = t["name"] in MOVING and int(t["horizon"]) == 10
        nmpc_ok = t["controller"] != "nmpc:ipopt" or int(t["horizon"]) in (20, 40)
        return not moving_n10 and nmpc_ok and not t["name"].startswith("on_robot")

    def moving(kind: str) -> Any:
        return lambda t: (
            t["name"] in MOVING and int(t["horizon"]) == 10 and (t["controller"].startswith(kind))
        )

    def replanning(kind: str) -> Any:
        return lambda t: t["replan"] == "blocked" and t["controller"].startswith(kind)

    def nmpc_open(t: dict[str, Any]) -> bool:
        return (
            t["controller"] == "nmpc:ipopt"
            and t["replan"] == "off"
            and t["name"] in shipped
            and t["name"] not in SEALED_WITHOUT_REPLAN
        )

    def suite_at(n: int) -> Any:
        return lambda t: (
            t["controller"] == "ltv:osqp" and int(t["horizon"]) == n and (t["name"] in shipped)
        )

    s20n, s20o = step(new, suite_at(20)), step(old, suite_at(20))
    rows = [
        [
            "collisions, every run but the two below (LTV, NMPC at N = 20 and 40)",
            hits(new, everywhere),
            hits(old, everywhere),
        ],
        [
            "collisions with moving discs at N = 10, LTV",
            hits(new, moving("ltv")),
            hits(old, moving("ltv")),
        ],
        [
            "collisions with moving discs at N = 10, NMPC",
            hits(new, moving("nmpc")),
            hits(old, moving("nmpc")),
        ],
        [
            "surprise on the robot: runs that escape and reach",
            reach(new, lambda t: t["name"].startswith("on_robot")),
            reach(old, lambda t: t["name"].startswith("on_robot")),
        ],
        [
            "replanning on: right (reached, or `unreachable` where sealed), LTV",
            reach(new, replanning("ltv")),
            reach(old, replanning("ltv")),
        ],
        [
            "replanning on: right, NMPC",
            reach(new, replanning("nmpc")),
            reach(old, replanning("nmpc")),
        ],
        [
            "NMPC without replanning, suite scenarios whose way is open: reached",
            reach(new, nmpc_open),
            reach(old, nmpc_open),
        ],
        ["N = 20 step median, osqp, suite (ms)", f"{s20n:.3f}", f"{s20o:.3f}"],
        ["N = 20 step median, this tree / previous", f"{s20n / s20o:.2f}x" if old else "-", ""],
        [
            "N = 80 step median, osqp, suite (ms)",
            f"{step(new, suite_at(80)):.3f}",
            f"{step(old, suite_at(80)):.3f}",
        ],
    ]
    return markdown_table(["target", "this tree", "previous tree"], rows)


def grid_figure(
    todo: Sequence[dict[str, Any]], rows: dict[str, dict[str, Any]], path: Path
) -> None:
    """Every run as one cell: scenarios down, controller x horizon x replan across."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap

    names = list(dict.fromkeys(t["name"] for t in todo))
    cols = list(dict.fromkeys((t["controller"], t["horizon"], t["replan"]) for t in todo))
    code = {
        "ok": 0,
        "parked": 0,
        "escaped": 0,
        "not reached": 1,
        "collides": 2,
        "error": 3,
        "n/a": 4,
    }
    grid = np.full((len(names), len(cols)), 4)
    for t in todo:
        k = f"{t['name']}|{t['controller']}|{t['horizon']}|{t['replan']}"
        grid[names.index(t["name"]), cols.index((t["controller"], t["horizon"], t["replan"]))] = (
            code[verdict(t["name"], rows.get(k), t["replan"])]
        )
    fig, ax = plt.subplots(figsize=(max(8, 0.18 * len(cols)), max(5, 0.22 * len(names))))
    cmap = ListedColormap(["#4caf50", "#ffb300", "#e53935", "#616161", "#ffffff"])
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=4, aspect="auto", interpolation="nearest")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xticks(
        range(len(cols)),
        [f"{c.split(':')[-1]} {h} {'r' if r == 'blocked' else '-'}" for c, h, r in cols],
        rotation=90,
        fontsize=6,
    )
    labels = ["right (ok, parked, escaped)", "not reached", "collides", "error", "n/a"]
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=cmap(i), edgecolor="k") for i in range(5)]
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7)
    ax.set_title("solver, N, replanning (r: on, -: off)", fontsize=8)
    fig.tight_layout()
    from linmpc.viz.plots import save_figure

    save_figure(fig, path)
    plt.close(fig)


if __name__ == "__main__":
    main()
