"""Energy: the progress reference (``[mpc] reference = "progress"``) against the time-indexed
one, for the LTV tracker and the NMPC, on the shipped suite; and the front of energy against
time to goal that the energy weight, the cruise speed and the arrival time move along.

    python benchmarks/energy.py [--scenarios a,b] [--workers 2]
        [--weights 0.01,0.03,0.1,0.3,1,3,10] [--out docs/benchmarks/energy.md]

Per run: the energy sum(v^2) dt in m^2/s against the least energy that covers the same distance L in
the same time T, L^2 / T (constant speed); the top speed against the cruise speed (the speed the
settings ask for: the reference's with "time", the steady speed of
:func:`linmpc.reference.progress.steady_speed` with "progress"); the most sign changes of the turn
rate within one second; the distance to the path; reached and collisions. Every run is listed,
whether it reached its goal or not."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from _common import machine_note, markdown_table, write_page  # first: see _common

NOTES = "## Notes"  # the page keeps what is written by hand from this heading on
CONTROLLERS = ("ltv:osqp", "nmpc:ipopt")
REFERENCES = ("time", "progress")
FRONT_SCENARIO = "paper"


def run(task: dict[str, Any]) -> dict[str, Any]:
    """One run: its scenario with the task's ``[mpc]`` settings, its controller."""
    import numpy as np
    from _common import energy_bound

    from linmpc import defaults
    from linmpc.reference.progress import steady_speed
    from linmpc.scenarios.factory import make_controller, parse_controllers
    from linmpc.scenarios.files import load_scenario, override
    from linmpc.scenarios.planning import plan
    from linmpc.sim.metrics import calmness, result
    from linmpc.sim.run import simulate

    sc = override(load_scenario(task["scenario"]), {f"mpc.{k}": v for k, v in task["mpc"].items()})
    planned = plan(sc)
    controller = make_controller(planned, parse_controllers(task["controller"])[0])
    sim = simulate(planned, controller, max_time=task.get("max_time"))
    res = result(sim)
    dt = planned.reference.dt
    v = np.abs(sim.velocities[:, 0])
    moving = np.flatnonzero(v > defaults.REST_SPEED)
    span = (moving[-1] + 1 - moving[0]) * dt if moving.size else 0.0
    distance = float(v.sum() * dt)
    cfg = controller.config
    ref_speed = float(planned.reference.inputs[:, 0].max(initial=0.0))
    if cfg.progress:
        target = cfg.cruise_speed or ref_speed
        cruise = (
            target
            if cfg.cruise_speed
            else steady_speed(target, cfg.progress_weight, cfg.energy_weight)
        )
    else:
        cruise = ref_speed
    backwards, flips = calmness(sim)
    return {
        **{k: task[k] for k in ("scenario", "controller", "label")},
        "reached": res["reached_goal"],
        "termination": res["termination"],
        "collisions": res["collisions"],
        "time": res["time_to_goal_s"],
        "energy": res["energy"],
        "bound": energy_bound(distance, span) if span > 0 else None,
        "top": float(v.max(initial=0.0)),
        "cruise": cruise if task["mpc"].get("arrival_time") is None else None,
        "flips": flips,
        "backwards": backwards,
        "contour": res["contour_rmse_m"],
        "rmse": res["tracking_rmse_m"],
        "step": res["step_time_ms"]["median"],
        "span": span,
        "v": v.tolist() if task.get("profile") else None,
    }


def tasks(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The suite runs, then the fronts on :data:`FRONT_SCENARIO` (LTV, both references)."""
    todo: list[dict[str, Any]] = []
    for name in args.scenarios:
        for ctrl in CONTROLLERS:
            for ref in REFERENCES:
                todo.append(
                    {
                        "scenario": name,
                        "controller": ctrl,
                        "mpc": {"reference": ref},
                        "label": f"suite:{ref}",
                        "profile": name == FRONT_SCENARIO and ctrl == CONTROLLERS[0],
                    }
                )
    for ref in REFERENCES:
        for w in args.weights:
            todo.append(
                {
                    "scenario": FRONT_SCENARIO,
                    "controller": CONTROLLERS[0],
                    "mpc": {"reference": ref, "energy_weight": w},
                    "label": f"weight:{ref}:{w:g}",
                    "max_time": 1500.0,
                }
            )
    for speed in (0.5, 0.75, 1.0, 1.25, 1.5):
        todo.append(
            {
                "scenario": FRONT_SCENARIO,
                "controller": CONTROLLERS[0],
                "mpc": {"reference": "progress", "cruise_speed": speed},
                "label": f"cruise:{speed:g}",
                "max_time": 300.0,
            }
        )
    for arrive in (50.0, 70.0, 90.0, 110.0):
        todo.append(
            {
                "scenario": FRONT_SCENARIO,
                "controller": CONTROLLERS[0],
                "mpc": {"reference": "progress", "arrival_time": arrive},
                "label": f"arrival:{arrive:g}",
                "max_time": 200.0,
            }
        )
    return todo


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None else format(x, fmt)


def _outcome(r: dict[str, Any]) -> str:
    reached = "yes" if r["reached"] else f"no ({r['termination']})"
    return reached + (f", {r['collisions']} collisions (!)" if r["collisions"] else "")


def _ratio(r: dict[str, Any]) -> float | None:
    return None if not r["bound"] else r["energy"] / r["bound"]


def suite_table(rows: list[dict[str, Any]]) -> str:
    header = [
        "scenario",
        "controller",
        "reference",
        "outcome",
        "time s",
        "energy m^2/s",
        "energy / (L^2/T)",
        "top speed / cruise",
        "w sign changes per s",
        "to path RMSE m",
        "step ms",
    ]
    body = []
    for r in rows:
        top = None if not r["cruise"] else r["top"] / r["cruise"]
        body.append(
            [
                r["scenario"],
                r["controller"],
                r["label"].split(":")[1],
                _outcome(r),
                _num(r["time"], ".1f"),
                _num(r["energy"], ".1f"),
                _num(_ratio(r), ".3f"),
                _num(top),
                str(r["flips"]),
                _num(r["contour"], ".3f"),
                _num(r["step"], ".3f"),
            ]
        )
    return markdown_table(header, body)


def front_table(rows: list[dict[str, Any]], what: str) -> str:
    header = [what, "reference", "outcome", "time to goal s", "energy m^2/s", "energy / (L^2/T)"]
    header += ["top speed m/s"]
    body = []
    for r in rows:
        parts = r["label"].split(":")
        body.append(
            [
                parts[-1],
                parts[1] if len(parts) == 3 else "progress",
                _outcome(r),
                _num(r["time"], ".1f"),
                _num(r["energy"], ".1f"),
                _num(_ratio(r), ".3f"),
                _num(r["top"]),
            ]
        )
    return markdown_table(header, body)


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    """The fronts (energy against time to goal) and the speed profiles on the front's scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    styles = {"weight:time": ("C0", "o--"), "weight:progress": ("C1", "o-")}
    styles |= {"cruise": ("C2", "s-"), "arrival": ("C3", "^-")}
    for key, (colour, style) in styles.items():
        pts = [r for r in rows if r["label"].startswith(key + ":") and r["reached"]]
        if not pts:
            continue
        ax.plot(
            [r["time"] for r in pts], [r["energy"] for r in pts], style, color=colour, label=key
        )
        for r in pts:
            ax.annotate(r["label"].split(":")[-1], (r["time"], r["energy"]), fontsize=7)
    ax.set_xlabel("time to goal [s]")
    ax.set_ylabel("energy, sum of v^2 dt [m^2/s]")
    ax.set_title(f"{FRONT_SCENARIO}: the fronts (LTV); labels: weight, cruise m/s, arrival s")
    ax.legend(fontsize=8)
    for r in rows:
        if r["v"] is not None:
            v = np.asarray(r["v"])
            style = "--" if r["label"].endswith("time") else "-"
            bx.plot(0.1 * np.arange(len(v)), v, style, label=f"reference {r['label'][6:]}")
    bx.set_xlabel("t [s]")
    bx.set_ylabel("v [m/s]")
    bx.set_title(f"{FRONT_SCENARIO}: speed, LTV at the default weights")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    from linmpc.scenarios.files import shipped_scenarios

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", type=lambda s: s.split(","), default=shipped_scenarios())
    p.add_argument("--weights", type=lambda s: [float(x) for x in s.split(",")])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="docs/benchmarks/energy.md")
    args = p.parse_args()
    if args.weights is None:
        args.weights = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0]
    todo = tasks(args)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run, todo, chunksize=1))
    suite = [r for r in rows if r["label"].startswith("suite:")]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure(rows, out.with_suffix(".png"))
    text = [
        "# Energy: a reference that waits for the robot",
        "",
        "Generated by `python benchmarks/energy.py` "
        f"({len(rows)} runs, every one listed). {machine_note(('numpy', 'osqp', 'casadi'))}",
        "",
        "Energy is the paper's kE = v^2 summed over time, sum(v^2) dt, in m^2/s. L^2/T is the "
        "least energy that covers the distance driven L in the time spent moving T (constant "
        "speed). The cruise speed is what the settings ask for: the reference's speed with "
        '`reference = "time"`, the steady speed `target * progress_weight / (progress_weight '
        '+ energy_weight)` with `reference = "progress"` (see the concepts page on progress).',
        "",
        "## The suite, both controllers, both references",
        "",
        suite_table(suite),
        "",
        f"## The energy weight's front on `{FRONT_SCENARIO}` (LTV, osqp)",
        "",
        front_table([r for r in rows if r["label"].startswith("weight:")], "energy_weight"),
        "",
        f"![fronts and speed profiles]({out.with_suffix('.png').name})",
        "",
        "## Cruise speed and arrival time (progress reference)",
        "",
        front_table([r for r in rows if r["label"].startswith("cruise:")], "cruise_speed m/s"),
        "",
        front_table([r for r in rows if r["label"].startswith("arrival:")], "arrival_time s"),
    ]
    write_page(out, "\n".join(text), keep_from=NOTES)
    print(out)


if __name__ == "__main__":
    main()
