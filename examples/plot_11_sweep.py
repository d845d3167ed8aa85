"""
Sweeping settings on a Dask cluster
===================================

A sweep runs the product of scenarios, controllers, horizons and setting overrides, one task per
run (see :doc:`/sweeps`). Here two settings of the tracker, the horizon and the energy weight,
are swept over generated scenarios on a Dask ``LocalCluster`` of two workers on this machine.
The same tasks run in-process when ``workers`` is left out, with the same results. The step
times drawn are this build's, on the machine that builds these docs; :doc:`/benchmarks/sweep`
holds the measured ones.
"""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from linmpc.experiments.report import sweep_report
from linmpc.experiments.sweep import run_sweep, tasks_from

tasks = tasks_from(
    {
        "sweep": {"generated": {"count": 6, "seed": 3}, "controllers": ["ltv:osqp"]},
        "grid": {"mpc.horizon": [8, 16], "mpc.energy_weight": [0.02, 0.5]},
    }
)
print(f"{len(tasks)} runs")
if __name__ == "__main__":  # the workers are processes: they import this file as a module
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_sweep(tasks, Path(tmp) / "results.csv", workers=2)
    print(sweep_report(rows))

    # %%
    # Each run is a point: how fast its steps were against how well it tracked, and how much
    # energy it used against how long it took. A longer horizon costs step time; a heavier
    # energy weight trades time to goal for energy.
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for n in (8, 16):
        for w, marker in ((0.02, "o"), (0.5, "^")):
            mine = [r for r in rows if r["mpc.horizon"] == n and r["mpc.energy_weight"] == w]
            label = f"N = {n}, energy weight {w}"
            axes[0].scatter(
                [r["step_time_ms.median"] for r in mine],
                [r["tracking_rmse_m"] for r in mine],
                marker=marker,
                label=label,
            )
            done = [r for r in mine if r["time_to_goal_s"] is not None]
            axes[1].scatter(
                [r["time_to_goal_s"] for r in done], [r["energy"] for r in done], marker=marker
            )
    axes[0].set_xlabel("median step time [ms]")
    axes[0].set_ylabel("tracking RMSE [m]")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("time to goal [s]")
    axes[1].set_ylabel("energy (sum of v^2 dt)")
    fig.suptitle("A sweep of the horizon and the energy weight")
    fig.tight_layout()
    plt.show()
