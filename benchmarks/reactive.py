"""Among people who react: seeded crowds of the social force model
(:class:`linmpc.sim.crowd.SocialCrowd`) crossing a 14 m walk, people who see the robot and
people who do not, for each horizon and reference of the LTV tracker (osqp): runs with a
collision, colliding samples at fault and not, least clearance, arrivals, time to goal, runs that
chatter, step times.

    python benchmarks/reactive.py [--crowds 50] [--seed 0] [--horizons 10,20,40]
        [--references time,progress] [--workers 2] [--out docs/benchmarks/reactive.md]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import markdown_table, page_head, run_all, write_page

import linmpc
from linmpc.sim.crowd import SocialCrowd

HERE = Path(__file__).resolve().parents[1]
CHATTER = 3  # sign changes of w in a second: linmpc.sim.metrics.CHATTER


def crowd(seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    """4 to 12 people crossing the walk from either side, at 0.8-1.4 m/s, some walking along it."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 13))
    x = rng.uniform(2.0, 12.0, n)
    side = rng.choice([-1.0, 1.0], n)
    starts = np.column_stack([x, side * rng.uniform(2.5, 7.0, n)])
    goals = np.column_stack([x + rng.uniform(-3.0, 3.0, n), -side * rng.uniform(3.0, 6.0, n)])
    along = rng.random(n) < 0.25  # some walk along the robot's way, towards it or with it
    starts[along] = np.column_stack(
        [rng.uniform(0.0, 14.0, along.sum()), rng.uniform(-1, 1, along.sum())]
    )
    goals[along] = np.column_stack(
        [np.where(rng.random(along.sum()) < 0.5, -2.0, 16.0), starts[along, 1]]
    )
    return starts, goals, float(rng.uniform(0.8, 1.4))


def run(task: dict[str, Any]) -> dict[str, Any]:
    starts, goals, speed = crowd(task["seed"])
    people = SocialCrowd(starts, goals, speed=speed, sees_robot=task["sees"])
    planned = linmpc.plan_path((0.0, 0.0, 0.0), (14.0, 0.0), arena=(-2.0, -8.0, 16.0, 8.0))
    tracker = linmpc.make_tracker(planned, horizon=task["N"], reference=task["reference"])
    recorder = linmpc.Recorder()
    state, rows, steps = np.zeros(3), people.rows(), 0
    for k in range(600):
        u, record = tracker.step(state, 0.1 * k, rows)
        recorder.add(0.1 * k, state, u, rows, record)
        after = linmpc.exact_step(state, u, 0.1)
        rows = people.step(after, (after[:2] - state[:2]) / 0.1)
        state, steps = after, k + 1
        if tracker.reached(state) and tracker.at_rest(state, u):
            break
    recorder.end(0.1 * steps, state)
    r = recorder.score(planned, controller="ltv", solver="osqp", horizon=task["N"]).result()
    return {
        "key": f"{task['seed']}|{task['sees']}|{task['N']}|{task['reference']}",
        **task,
        "reached": r["reached_goal"],
        "time": r["time_to_goal_s"],
        "collisions": r["collisions"],
        "at_fault": r["collisions_at_fault"],
        "clearance": r["min_clearance_m"],
        "flips": r["w_sign_changes_max"],
        "step_median": r["step_time_ms"]["median"],
        "step_max": r["step_time_ms"]["max"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crowds", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--horizons", default="10,20,40")
    parser.add_argument("--references", default="time,progress")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="docs/benchmarks/reactive.md")
    args = parser.parse_args()
    started = time.perf_counter()
    todo = [
        {"seed": args.seed + i, "sees": sees, "N": int(n), "reference": ref}
        for i in range(args.crowds)
        for sees in (True, False)
        for n in args.horizons.split(",")
        for ref in args.references.split(",")
    ]
    rows = run_all(run, todo, args.workers)
    table = []
    for sees in (True, False):
        for ref in args.references.split(","):
            for n in args.horizons.split(","):
                got = [
                    r
                    for r in rows.values()
                    if (r["sees"], r["reference"], r["N"]) == (sees, ref, int(n))
                ]
                times = [r["time"] for r in got if r["reached"]]
                table.append(
                    [
                        "see the robot" if sees else "do not see it",
                        ref,
                        n,
                        f"{sum(r['collisions'] > 0 for r in got)} of {len(got)}",
                        str(sum(r["collisions"] for r in got)),
                        str(sum(r["at_fault"] for r in got)),
                        f"{min(r['clearance'] for r in got):.3f}",
                        f"{sum(r['reached'] for r in got)} of {len(got)}",
                        f"{np.median(times):.1f}" if times else "-",
                        str(sum(r["flips"] >= CHATTER for r in got)),
                        f"{np.median([r['step_median'] for r in got]):.2f}",
                        f"{max(r['step_max'] for r in got):.1f}",
                    ]
                )
    text = "\n".join(
        [
            *page_head(
                "Among people who react",
                "reactive.py",
                (time.perf_counter() - started) / 60,
                ("numpy", "scipy", "osqp", "pysocialforce"),
            ),
            f"{args.crowds} seeded crowds of the social force model "
            "(`linmpc.sim.crowd.SocialCrowd`, pysocialforce), 4 to 12 people at 0.8-1.4 m/s "
            "crossing a 14 m walk from either side, a quarter walking along it (towards the robot "
            "or with it); the LTV tracker (osqp, the defaults) fed the people as (n, 5) rows at "
            "every step, the people stepping with the robot as one of their agents ('see the "
            "robot') or without it. A person is a 0.3 m disc; the robot 0.5 m. Collisions are the "
            "robot's samples overlapping a person (from_log, per step); 'at fault' those taken "
            "moving towards them. The walk alone takes 15.1 s.",
            "",
            markdown_table(
                [
                    "people",
                    "reference",
                    "N",
                    "runs with a collision",
                    "colliding samples",
                    "at fault",
                    "least clearance m",
                    "arrived",
                    "time to goal s, median",
                    "runs that chatter",
                    "step ms, median",
                    "step ms, max",
                ],
                table,
            ),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
