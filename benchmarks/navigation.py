"""Replanning on the suite and on sealed gaps: replan = "off" against "blocked", LTV and NMPC.

Every scenario of ``examples/scenarios`` and every sealed-gap scenario of
``benchmarks/cases.py`` runs with each controller, once with replanning off and
once with ``replan = "blocked"``, in one process. Also times a replan on a 200 x 200 grid (the
``paper`` scenario, 50 m at 0.25 m) against the first plan. Writes
``docs/benchmarks/navigation.md``.

    python benchmarks/navigation.py [--controllers ltv:osqp,nmpc:ipopt]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import time

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common
from cases import SEALED_GAPS, sealed_gap

from linmpc.obstacles import Circle
from linmpc.scenarios.factory import make_controller, parse_controllers
from linmpc.scenarios.files import load_scenario, parse_scenario, scenario_dir
from linmpc.scenarios.planning import plan
from linmpc.sim.metrics import calmness, result
from linmpc.sim.run import simulate

MODES = ("off", "blocked")
NOTES = "## Large maps"  # hand-written, kept when the page is generated again
MOVING = ("crossing", "crossing_pair", "along_path")  # the calm-passing targets' scenarios


def replan_cost(repeats: int = 9) -> tuple[float, float, tuple[int, int]]:
    """Median wall time (ms) of the paper scenario's first plan and of a replan from halfway
    along its path with a disc on the path marked, and the grid's shape."""
    sc = load_scenario("paper")
    first = plan(sc)
    mid = first.path[len(first.path) // 2]
    block = Circle(float(mid[0]), float(mid[1]), 1.0)
    pose = first.reference.state_at(first.reference.duration / 2)
    again = dataclasses.replace(
        sc, start=(float(pose[0]), float(pose[1]), float(pose[2])), obstacles=(*sc.obstacles, block)
    )
    firsts, replans = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan(sc)
        firsts.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        plan(again, start_speed=1.0)
        replans.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(firsts)), 1e3 * float(np.median(replans)), first.grid.shape


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", default="ltv:osqp,nmpc:ipopt")
    parser.add_argument("--out", default="docs/benchmarks/navigation.md")
    args = parser.parse_args()
    specs = parse_controllers(args.controllers)
    scenarios = [load_scenario(p) for p in sorted(scenario_dir().glob("*.toml"))]
    scenarios += [parse_scenario(sealed_gap(v), source=f"sealed:{v}") for v in SEALED_GAPS]
    rows, summary = [], {}
    moving: dict[tuple[str, str], tuple[float, float, int, int, int]] = {}
    for sc in scenarios:
        for mode in MODES:
            here = dataclasses.replace(
                sc, navigation=dataclasses.replace(sc.navigation, replan=mode)
            )
            p = plan(here)
            for spec in specs:
                sim = simulate(p, make_controller(p, spec))
                r = result(sim)
                backwards, flips = calmness(sim)
                if sc.name in MOVING and mode == "off":
                    moving[(sc.name, spec.label)] = (
                        r["tracking_rmse_m"],
                        r["energy"],
                        backwards,
                        flips,
                        r["collisions"],
                    )
                t_goal = r["time_to_goal_s"]
                rows.append(
                    [
                        sc.name,
                        mode,
                        spec.label,
                        r["termination"],
                        "-" if t_goal is None else f"{t_goal:.1f}",
                        str(r["replans"]),
                        str(r["collisions"]),
                        f"{r['tracking_rmse_m']:.3f}",
                        f"{r['energy']:.1f}",
                        str(backwards),
                        str(flips),
                    ]
                )
                key = (mode, spec.label)
                s = summary.setdefault(key, {"reached": 0, "unreachable": 0, "collisions": 0})
                s["reached"] += int(r["reached_goal"])
                s["unreachable"] += int(r["termination"] == "unreachable")
                s["collisions"] += r["collisions"]
                print(*rows[-1], flush=True)
    first_ms, replan_ms, shape = replan_cost()
    calm_rows = []
    ltv = next((s.label for s in specs if s.kind == "ltv"), None)
    nmpc = next((s.label for s in specs if s.kind == "nmpc"), None)
    for name in MOVING:
        if ltv is None or nmpc is None or (name, ltv) not in moving or (name, nmpc) not in moving:
            continue
        a, b = moving[(name, ltv)], moving[(name, nmpc)]
        ok = a[0] <= 1.5 * b[0] and a[1] <= 1.1 * b[1] and a[3] <= 2 and a[4] == 0
        calm_rows.append(
            [
                name,
                f"{a[0]:.3f} / {b[0]:.3f} = {a[0] / b[0]:.2f}x",
                f"{a[1]:.1f} / {b[1]:.1f} = {a[1] / b[1]:.2f}x",
                f"{a[2]} / {b[2]}",
                f"{a[3]} / {b[3]}",
                str(a[4]),
                "yes" if ok and (a[2] == 0 or b[2] > 0) else "no",
            ]
        )
    n = len(scenarios)
    text = "\n\n".join(
        [
            "# Navigation: replanning off against blocked",
            "Generated by `python benchmarks/navigation.py`. The suite of `examples/scenarios` "
            f"and the {len(SEALED_GAPS)} sealed-gap scenarios of `benchmarks/cases.py` "
            "(a wall with two gaps, a surprise in the near one; `sealed_none` has both sealed "
            'and no way round), each with replanning off and with `replan = "blocked"` '
            "(sensor range infinite). Same settings otherwise; N = 20.",
            machine_note(("numpy", "scipy", "osqp", "casadi")),
            "## Summary",
            markdown_table(
                ["replan", "controller", f"reached (of {n})", "unreachable", "collisions"],
                [
                    [mode, label, str(s["reached"]), str(s["unreachable"]), str(s["collisions"])]
                    for (mode, label), s in summary.items()
                ],
            ),
            "## Calm passing of moving obstacles",
            f"{ltv} against {nmpc} on the scenarios with moving discs (replanning off). Targets: "
            "RMSE within 1.5x of the NMPC's, energy within 1.1x, at most 2 sign changes of w "
            "per second, 0 collisions, and no reversing unless the scenario forces it (the NMPC "
            "reverses too).",
            markdown_table(
                [
                    "scenario",
                    "RMSE m (LTV / NMPC)",
                    "energy (LTV / NMPC)",
                    "steps backwards (LTV / NMPC)",
                    "w sign changes in 1 s (LTV / NMPC)",
                    "collisions (LTV)",
                    "met",
                ],
                calm_rows,
            ),
            "## Replan cost",
            f"On the `paper` scenario's {shape[0]} x {shape[1]} grid (0.25 m cells): the first "
            f"plan takes {first_ms:.1f} ms (median of 9), a replan from halfway with a 1 m disc "
            f"on the path marked {replan_ms:.1f} ms. Both are the same exact rerun: rasterise, "
            "inflate (a distance transform), A*, shortcut, time-parameterise; the replan adds "
            "the lead-in for a robot under way.",
            "## Every run",
            "*steps backwards*: control steps with v < -0.05 m/s; *w sign changes*: the most "
            "changes of the sign of w (where |w| > 0.05 rad/s) within any one second.",
            markdown_table(
                [
                    "scenario",
                    "replan",
                    "controller",
                    "termination",
                    "time to goal s",
                    "replans",
                    "collisions",
                    "RMSE m",
                    "energy",
                    "steps backwards",
                    "w sign changes in 1 s (max)",
                ],
                rows,
            ),
        ]
    )
    write_page(args.out, text, keep_from=NOTES)
    print(text)


if __name__ == "__main__":
    main()
