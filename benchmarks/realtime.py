"""Real-time behaviour of the LTV tracker on the whole suite: step-time tails, deadlines, quality.

Every scenario of ``examples/scenarios`` runs in closed loop at each horizon N with each native
solver and ``qpsolvers:<same solver>``, OSQP's tracker also on its numpy step (the compiled
kernels off, ``ltv:osqp (numpy)``), and with the CasADi/Ipopt NMPC (tuned, and with Ipopt's
default barrier settings for comparison), one after another in the same process, so that the
ratios compare runs made under the same conditions. At N = 20 the OSQP tracker also runs on a
clock with jitter (each step's time off by up to 10 us, then 2 ms). The first step of a run
(the solver's set-up) is left out of the timings. Writes ``docs/benchmarks/realtime.md``.

    python benchmarks/realtime.py                      # N in {10, 20, 40, 80}
    python benchmarks/realtime.py --horizons 20 --quick
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see benchmarks/solvers.py
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
from collections import defaultdict
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page  # first: see _common

import linmpc
from linmpc.compiled import kernels
from linmpc.control.nonlinear import NMPC
from linmpc.errors import ConfigError, ScenarioError
from linmpc.experiments.tasks import Deadline, OutOfTime
from linmpc.obstacles import Box
from linmpc.scenarios.factory import make_tracker, mpc_config
from linmpc.scenarios.files import load_scenario, scenario_dir
from linmpc.scenarios.planning import Plan, plan
from linmpc.sim.metrics import tracking_errors
from linmpc.sim.run import simulate

IPOPT_DEFAULTS = {
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 0.1,
    "ipopt.warm_start_bound_push": 1e-3,
    "ipopt.warm_start_mult_bound_push": 1e-3,
    "ipopt.warm_start_slack_bound_push": 1e-3,
}
"""Ipopt's own values of the settings the NMPC tunes: the "before" of the NMPC's speed-up."""
NMPC_TUNED, NMPC_DEFAULTS = "nmpc:ipopt", "nmpc:ipopt (Ipopt defaults)"
NUMPY = "ltv:osqp (numpy)"
"""OSQP's tracker with its compiled kernels off."""
JITTER = {"ltv:osqp (clock ±10 us)": 10e-6, "ltv:osqp (clock ±2 ms)": 2e-3}
PROGRESS, PROGRESS_NUMPY = "ltv:osqp (progress reference)", "ltv:osqp (progress reference, numpy)"
"""OSQP's tracker with the reference that waits (``reference = "progress"``), both ways."""
"""OSQP's tracker on a clock off by up to this many seconds at each step (uniform)."""
REFUSED: dict[tuple[str, int], str] = {}
"""Controllers that refused a horizon, and why."""


def controller(p: Plan, label: str, N: int) -> Any:
    """The controller called ``label`` for a planned scenario at horizon N."""
    boxes = any(isinstance(ob, Box) for ob in p.known)
    if label == NMPC_TUNED:
        return NMPC(p.reference, mpc_config(p.scenario, horizon=N), boxes=boxes)
    if label == NMPC_DEFAULTS:
        cfg = mpc_config(p.scenario, horizon=N, solver_options=IPOPT_DEFAULTS)
        return NMPC(p.reference, cfg, boxes=boxes)
    if label == NUMPY:
        with kernels.disabled():  # a tracker built here keeps its numpy step
            return make_tracker(p, solver="osqp", horizon=N)
    if label in JITTER:
        return Jittered(make_tracker(p, solver="osqp", horizon=N), JITTER[label])
    if label == PROGRESS_NUMPY:
        with kernels.disabled():
            return make_tracker(p, solver="osqp", horizon=N, reference="progress")
    if label == PROGRESS:
        return make_tracker(p, solver="osqp", horizon=N, reference="progress")
    tracker = make_tracker(p, solver=label.removeprefix("ltv:"), horizon=N)
    assert tracker.compiled or not kernels.enabled()
    return tracker


class Jittered:
    """A controller on a clock that is off by up to ``amplitude`` seconds at each step, as a
    wall clock read at each period is (the same seed for every run)."""

    def __init__(self, inner: Any, amplitude: float) -> None:
        self.inner, self.amplitude = inner, amplitude
        self._rng = np.random.default_rng(0)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def step(self, state: Any, t: float, obstacles: Any = ()) -> Any:
        """The inner controller's step at ``t`` plus the jitter."""
        return self.inner.step(
            state, t + self._rng.uniform(-self.amplitude, self.amplitude), obstacles
        )


def run(p: Plan, label: str, N: int, budget_s: float) -> dict[str, Any] | None:
    """One closed-loop run: per-step arrays (first step left out) and the run's quality; None
    when the controller refuses the horizon."""
    try:
        inner = controller(p, label, N)
    except (ConfigError, ScenarioError) as exc:  # make_tracker names the scenario's file
        REFUSED[(label, N)] = str(exc).split(": [mpc] ")[-1]
        return None
    ctrl = Deadline(inner, budget_s)
    complete = True
    try:
        sim = simulate(p, ctrl)
        quality = {
            "reached": bool(sim.reached_goal),
            "collisions": int(sim.collisions),
            "clearance": float(sim.min_clearance_m),
            "rmse": float(np.sqrt(np.mean(tracking_errors(sim) ** 2))),
            "energy": float(np.sum(sim.controls[:, 0] ** 2) * p.reference.dt),
        }
    except OutOfTime:
        complete = False
        quality = {"reached": False, "collisions": -1, "clearance": np.nan, "rmse": np.nan}
        quality["energy"] = np.nan
    rec = ctrl.records[1:]
    ms = 1e3
    return {
        "complete": complete,
        **quality,
        "step": np.array([r.step_time_s for r in rec]) * ms,
        "fill": np.array([r.fill_time_s for r in rec]) * ms,
        "solve": np.array([r.solve_time_s for r in rec]) * ms,
        "iterations": np.array([r.iterations or 0 for r in rec], dtype=float),
        "warm": np.array([bool(r.warm_started) for r in rec]),
        "status": [r.status for r in rec],
        "errors": sum(r.error is not None for r in rec),
        "dt_ms": p.reference.dt * ms,
    }


def pooled(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The suite's steps of one controller and horizon, pooled, with their summary numbers."""
    step = np.concatenate([r["step"] for r in runs])
    status = [s for r in runs for s in r["status"]]
    n = max(len(status), 1)
    return {
        "median": float(np.median(step)),
        "p95": float(np.percentile(step, 95)),
        "p99": float(np.percentile(step, 99)),
        "max": float(step.max()),
        "fill": float(np.median(np.concatenate([r["fill"] for r in runs]))),
        "solve": float(np.median(np.concatenate([r["solve"] for r in runs]))),
        "iterations": float(np.median(np.concatenate([r["iterations"] for r in runs]))),
        "mean_iterations": float(np.mean(np.concatenate([r["iterations"] for r in runs]))),
        "warm": float(np.mean(np.concatenate([r["warm"] for r in runs]))),
        "ratio": float(
            np.median(np.concatenate([r["step"] for r in runs]))
            / np.median(np.concatenate([r["solve"] for r in runs]))
        ),
        "inaccurate": 100.0 * status.count("inaccurate") / n,
        "failed": 100.0 * sum(s in ("failed", "infeasible") for s in status) / n,
        "misses": int(sum(int((r["step"] > r["dt_ms"]).sum()) for r in runs)),
        "reached": sum(r["reached"] for r in runs),
        "collisions": sum(max(r["collisions"], 0) for r in runs),
        "complete": all(r["complete"] for r in runs),
        "steps": len(status),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizons", default="10,20,40,80")
    parser.add_argument("--solvers", default="osqp,piqp,proxsuite")
    parser.add_argument("--budget", type=float, default=60.0, help="wall seconds per run")
    parser.add_argument("--quick", action="store_true", help="no qpsolvers paths, no NMPC defaults")
    parser.add_argument("--scenarios", default="", help="comma-separated names (default: all)")
    parser.add_argument("--out", default="docs/benchmarks/realtime.md")
    args = parser.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    natives = [s for s in args.solvers.split(",") if s in linmpc.available_solvers()]
    labels = [f"ltv:{s}" for s in natives]
    if "osqp" in natives:
        labels.insert(1, NUMPY)
    if not args.quick:
        labels += [f"ltv:qpsolvers:{s}" for s in natives]
    labels += [NMPC_TUNED] + ([] if args.quick else [NMPC_DEFAULTS])
    if "osqp" in natives:
        labels += [*JITTER, PROGRESS, PROGRESS_NUMPY]
    kernels.load()  # before any run: no step pays for it
    scenarios = sorted(scenario_dir().glob("*.toml"))
    if args.scenarios:
        scenarios = [f for f in scenarios if f.stem in args.scenarios.split(",")]
    plans = {f.stem: plan(load_scenario(f)) for f in scenarios}
    runs: dict[tuple[str, int], dict[str, dict[str, Any]]] = defaultdict(dict)
    for N in horizons:
        for name, p in plans.items():
            for label in labels:  # one after another: the ratios compare like conditions
                if label in (NMPC_DEFAULTS, *JITTER, PROGRESS, PROGRESS_NUMPY) and N != 20:
                    continue  # the NMPC's before-and-after is measured at the default horizon
                r = run(p, label, N, args.budget)
                if r is None:
                    print(f"N={N} {label}: refused", flush=True)
                    continue
                runs[(label, N)][name] = r
                print(
                    f"N={N} {name} {label}: median {np.median(r['step']):.3f} ms, "
                    f"max {r['step'].max():.2f} ms, reached {r['reached']}",
                    flush=True,
                )
    text = report(runs, labels, horizons, list(plans), natives, args)
    out = write_page(args.out, text, keep_from="## Notes")
    print(f"wrote {out}")


def report(
    runs: dict[tuple[str, int], dict[str, dict[str, Any]]],
    labels: list[str],
    horizons: list[int],
    names: list[str],
    natives: list[str],
    args: argparse.Namespace,
) -> str:
    """The markdown page."""
    summary = {key: pooled(list(by.values())) for key, by in runs.items()}
    nmpc = {N: runs[(NMPC_TUNED, N)] for N in horizons}

    def speedups(label: str, N: int) -> list[float]:
        return [
            float(np.median(nmpc[N][n]["step"]) / np.median(runs[(label, N)][n]["step"]))
            for n in names
        ]

    rows = []
    for N in horizons:
        for label in labels:
            if (label, N) not in summary:
                continue
            s = summary[(label, N)]
            sp = speedups(label, N) if label.startswith("ltv") else []
            rows.append(
                [
                    N,
                    label,
                    s["median"],
                    s["p95"],
                    s["p99"],
                    s["max"],
                    s["fill"],
                    s["solve"],
                    s["iterations"],
                    f"{s['inaccurate']:.2f}",
                    f"{s['failed']:.2f}",
                    s["misses"],
                    f"{min(sp):.1f}x / {np.median(sp):.1f}x" if sp else "",
                    f"{s['reached']}/{len(names)}",
                    s["collisions"],
                ]
            )
    quality = []
    for n in names:
        for label in labels:
            if n not in runs.get((label, 20), {}):
                continue
            r = runs[(label, 20)][n]
            quality.append(
                [
                    n,
                    label,
                    "yes" if r["reached"] else "no",
                    r["collisions"],
                    f"{r['clearance']:.3f}",
                    f"{r['rmse']:.3f}",
                    f"{r['energy']:.1f}",
                    sum(s in ("failed", "infeasible") for s in r["status"]),
                ]
            )
    targets = target_rows(summary, runs, speedups, horizons, natives, names)
    compiled_rows, scenario_rows, jitter_rows = kernel_rows(summary, runs, horizons, names)
    return (
        "\n\n".join(
            [
                "# Real-time behaviour of the LTV tracker",
                "Generated by `python benchmarks/realtime.py`. Every scenario of "
                "`examples/scenarios` in closed loop, each controller after the other in one "
                "process; the first step of a run (the solver's set-up) is left out. Step "
                "times in ms, pooled over the suite's steps. *fill* is the controller's work "
                "before the solver is called (linearise, cut, fill the values); *solve* is the "
                "solver's own reported time; *iters* the median iterations; *inacc.* and "
                "*failed* are % of steps; *misses* are steps longer than dt (100 ms); "
                "*vs NMPC* is the tuned NMPC's median step over the controller's, per scenario "
                "at the same N: the smallest and the median over the suite. The NMPC with "
                "Ipopt's default barrier settings runs at N = 20 only.",
                machine_note(
                    ("numpy", "scipy", "osqp", "piqp", "proxsuite", "qpsolvers", "casadi")
                ),
                "## Targets",
                markdown_table(["target", "measured", "met"], targets),
                "## The compiled step and the numpy step",
                "OSQP's tracker with its kernels (`linmpc.compiled.kernels`, numba) and on its "
                "numpy step (`ltv:osqp (numpy)`), which gives the same QP to the last bit, so the "
                "same closed loop. Pooled medians over the suite's steps, ms; *step / solve* is "
                "the step's median over OSQP's own (update and solve) median. The last row: the "
                'reference that waits for the robot (`reference = "progress"`), both ways.',
                markdown_table(
                    [
                        "N",
                        "fill, compiled",
                        "fill, numpy",
                        "numpy / compiled",
                        "step, compiled",
                        "step, numpy",
                        "solve",
                        "step / solve, compiled",
                        "step / solve, numpy",
                    ],
                    compiled_rows,
                ),
                "Per scenario at N = 20 (medians over the run's steps):",
                markdown_table(
                    [
                        "scenario",
                        "fill, compiled",
                        "fill, numpy",
                        "step / solve, compiled",
                        "step / solve, numpy",
                        "NMPC / LTV step, compiled",
                        "NMPC / LTV step, numpy",
                    ],
                    scenario_rows,
                ),
                "## A clock with jitter",
                "The OSQP tracker at N = 20 with each step's time off by a uniform jitter (the "
                "warm start is kept when a step is the last one's plus dt within dt / 2).",
                markdown_table(
                    ["clock", "median iters", "mean iters", "warm-started %", "reached"],
                    jitter_rows,
                ),
                "## Every controller and horizon",
                markdown_table(
                    [
                        "N",
                        "controller",
                        "median",
                        "p95",
                        "p99",
                        "max",
                        "fill",
                        "solve",
                        "iters",
                        "inacc. %",
                        "failed %",
                        "misses",
                        "vs NMPC (min / median)",
                        "reached",
                        "collisions",
                    ],
                    rows,
                ),
                "## Closed-loop quality at N = 20",
                "Collisions are plant samples overlapping an obstacle; *failed* counts failed "
                "or infeasible steps (each served by the fallback).",
                markdown_table(
                    [
                        "scenario",
                        "controller",
                        "reached",
                        "collisions",
                        "min clearance m",
                        "RMSE m",
                        "energy",
                        "failed steps",
                    ],
                    quality,
                ),
                "Refused: "
                + (
                    "; ".join(f"{lab} at N = {N} ({why})" for (lab, N), why in REFUSED.items())
                    if REFUSED
                    else "none."
                ),
                f"Budget: a run taking more than {args.budget:g} s of wall time is stopped; "
                + (
                    "none was."
                    if all(s["complete"] for s in summary.values())
                    else "those stopped: "
                    + ", ".join(
                        f"{lab} at N = {N}" for (lab, N), s in summary.items() if not s["complete"]
                    )
                    + "."
                ),
            ]
        )
        + "\n"
    )


def kernel_rows(
    summary: dict[tuple[str, int], dict[str, Any]],
    runs: dict[tuple[str, int], dict[str, dict[str, Any]]],
    horizons: list[int],
    names: list[str],
) -> tuple[list[list[object]], list[list[object]], list[list[object]]]:
    """The compiled step against the numpy one per N and per scenario, and the jittered clocks."""
    per_n = []
    pairs = [(N, "ltv:osqp", NUMPY) for N in horizons] + [(20, PROGRESS, PROGRESS_NUMPY)]
    for N, compiled, plain in pairs:
        fast, slow = summary.get((compiled, N)), summary.get((plain, N))
        if fast is None or slow is None:
            continue
        per_n.append(
            [
                f"{N}" if compiled == "ltv:osqp" else f"{N}, progress reference",
                fast["fill"],
                slow["fill"],
                f"{slow['fill'] / fast['fill']:.2f}",
                fast["median"],
                slow["median"],
                fast["solve"],
                f"{fast['ratio']:.2f}",
                f"{slow['ratio']:.2f}",
            ]
        )
    per_scenario = []
    fast_runs, slow_runs = runs.get(("ltv:osqp", 20), {}), runs.get((NUMPY, 20), {})
    nmpc = runs.get((NMPC_TUNED, 20), {})
    for n in names:
        if n not in fast_runs or n not in slow_runs:
            continue
        f, w = fast_runs[n], slow_runs[n]

        def ratio(r: dict[str, Any]) -> str:
            return f"{np.median(r['step']) / np.median(r['solve']):.2f}"

        def versus(r: dict[str, Any], name: str = n) -> str:
            if name not in nmpc:
                return ""
            return f"{np.median(nmpc[name]['step']) / np.median(r['step']):.1f}x"

        per_scenario.append(
            [
                n,
                float(np.median(f["fill"])),
                float(np.median(w["fill"])),
                ratio(f),
                ratio(w),
                versus(f),
                versus(w),
            ]
        )
    jitter = []
    for label in ["ltv:osqp", *JITTER]:
        s = summary.get((label, 20))
        if s is not None:
            clock = "exact" if label == "ltv:osqp" else label.split("(clock ")[1].rstrip(")")
            jitter.append(
                [
                    clock,
                    s["iterations"],
                    f"{s['mean_iterations']:.1f}",
                    f"{100 * s['warm']:.1f}",
                    f"{s['reached']}/{len(names)}",
                ]
            )
    return per_n, per_scenario, jitter


def target_rows(
    summary: dict[tuple[str, int], dict[str, Any]],
    runs: dict[tuple[str, int], dict[str, dict[str, Any]]],
    speedups: Any,
    horizons: list[int],
    natives: list[str],
    names: list[str],
) -> list[list[object]]:
    """The issue's targets, each with the value measured in this run."""
    rows: list[list[object]] = []

    def add(target: str, measured: str, met: bool) -> None:
        rows.append([target, measured, "yes" if met else "**no**"])

    if 20 in horizons and "osqp" in natives:
        s = summary[("ltv:osqp", 20)]
        add(
            "step / OSQP's own time, with the kernels <= 1.5",
            f"{s['ratio']:.2f}",
            s["ratio"] <= 1.5,
        )
        if (NUMPY, 20) in summary:
            r = summary[(NUMPY, 20)]["ratio"]
            add("the same without numba <= 2.5", f"{r:.2f}", r <= 2.5)
        sp = speedups("ltv:osqp", 20)
        add(
            "LTV (osqp) over the NMPC, every scenario >= 20x",
            f"smallest {min(sp):.1f}x",
            min(sp) >= 20,
        )
        add(
            "p99 / max step <= 1.5 ms / <= 10 ms",
            f"{s['p99']:.2f} / {s['max']:.2f} ms",
            s["p99"] <= 1.5 and s["max"] <= 10.0,
        )
        for label, amplitude in JITTER.items():
            if (label, 20) in summary:
                g = summary[(label, 20)]["iterations"] / max(s["iterations"], 1.0)
                add(
                    f"median iterations, a clock off by up to {amplitude * 1e3:g} ms, "
                    "over exact <= 1.2",
                    f"{g:.2f} ({summary[(label, 20)]['iterations']:g} against {s['iterations']:g})",
                    g <= 1.2,
                )
        add(
            "step median at N = 20 <= 0.15 ms (informative)",
            f"{s['median']:.3f} ms",
            s["median"] <= 0.15,
        )
        add("osqp N = 20: median <= 0.25 ms", f"{s['median']:.3f} ms", s["median"] <= 0.25)
        add("osqp N = 20: p99 <= 1.5 ms", f"{s['p99']:.2f} ms", s["p99"] <= 1.5)
        add("osqp N = 20: max <= 10 ms", f"{s['max']:.2f} ms", s["max"] <= 10.0)
        add("osqp N = 20: inaccurate <= 1 %", f"{s['inaccurate']:.2f} %", s["inaccurate"] <= 1)
        ratio = s["median"] / s["solve"]
        add("osqp N = 20: step / solver time <= 2", f"{ratio:.2f}", ratio <= 2.0)
        sp = speedups("ltv:osqp", 20)
        add("osqp vs NMPC, every scenario >= 15x", f"smallest {min(sp):.1f}x", min(sp) >= 15)
        if ("ltv:qpsolvers:osqp", 20) in summary:
            g = summary[("ltv:qpsolvers:osqp", 20)]["median"] / s["median"]
            add("native osqp vs qpsolvers:osqp >= 5x", f"{g:.1f}x", g >= 5)
        if (NMPC_DEFAULTS, 20) in summary:
            t, d = summary[(NMPC_TUNED, 20)]["median"], summary[(NMPC_DEFAULTS, 20)]["median"]
            add("NMPC N = 20 at about 2 ms", f"{t:.2f} ms (Ipopt defaults: {d:.2f} ms)", t <= 2.2)
    if 20 in horizons and "piqp" in natives:
        s = summary[("ltv:piqp", 20)]
        add("piqp N = 20: median <= 0.5 ms", f"{s['median']:.3f} ms", s["median"] <= 0.5)
    if 80 in horizons and 20 in horizons:
        long = [n for n in natives if (f"ltv:{n}", 80) in summary]
        best = min(long, key=lambda n: summary[(f"ltv:{n}", 80)]["median"])
        m80, m20 = summary[(f"ltv:{best}", 80)]["median"], summary[(f"ltv:{best}", 20)]["median"]
        add(
            "best native at N = 80: median <= 1.5 ms, about linear in N",
            f"{best}: {m80:.3f} ms, {m80 / m20:.1f}x its N = 20 median (linear: 4x)",
            m80 <= 1.5 and m80 / m20 <= 5.0,
        )
    return rows


if __name__ == "__main__":
    main()
