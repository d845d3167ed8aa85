"""
Swapping QP solvers by name
===========================

The tracker builds one sparse QP per step with a fixed sparsity pattern and hands it to a solver
picked by name. This tutorial runs one scenario with every solver installed here and compares
the time per step and the result.
"""

# %%
# Which solvers are there?
# ------------------------
# ``available_solvers`` lists native backends first (persistent workspaces, warm starts), then
# plugins and every solver qpsolvers can reach.
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt
import numpy as np

import linmpc
from linmpc import available_solvers

print(available_solvers())

# %%
# One scenario, several solvers
# -----------------------------
# Only the name changes. ``qpsolvers:osqp`` is the same OSQP reached through the generic
# qpsolvers path (new matrices every step), the baseline the native backend is measured against.
# The times printed here are measured while this page is built, on the machine that builds
# it, which may be busy: read them as this build's, and the side-by-side ratios of
# :doc:`/benchmarks/solvers` as the measurement.
planned = linmpc.plan(linmpc.load_scenario("corridor_surprise"))
wanted = ["osqp", "piqp", "proxsuite", "clarabel", "qpsolvers:osqp"]
names = [n for n in wanted if n.removeprefix("qpsolvers:") in available_solvers()]
runs = {}
for name in names:
    sim = linmpc.simulate(planned, linmpc.make_tracker(planned, solver=name, horizon=20))
    runs[name] = sim.result()
    r = runs[name]
    print(
        f"{name:16s} reached={r['reached_goal']!s:5s} energy={r['energy']:6.1f} "
        f"rmse={r['tracking_rmse_m']:.3f} m  step median={r['step_time_ms']['median']:.2f} ms "
        f"p95={r['step_time_ms']['p95']:.2f} ms"
    )

# %%
# Time per step
# -------------
# Medians and 95th percentiles of the whole step (linearise, fill, solve), measured side by side
# on this machine. The tracking results agree: every solver solves the same QP.
fig, ax = plt.subplots(figsize=(7, 3.5))
x = np.arange(len(names))
ax.bar(x - 0.2, [runs[n]["step_time_ms"]["median"] for n in names], 0.4, label="median")
ax.bar(x + 0.2, [runs[n]["step_time_ms"]["p95"] for n in names], 0.4, label="95th percentile")
ax.set_xticks(x, names, rotation=20)
ax.set_ylabel("step time [ms]")
ax.legend()
fig.tight_layout()
plt.show()
