"""
LTV MPC against the paper's CasADi/Ipopt NMPC
=============================================

The paper solves a nonlinear MPC with CasADi and Ipopt at every step. linmpc keeps that method as a
reference (``linmpc.control.nonlinear.NMPC``, with the same cost, limits and obstacles) and tracks
with a linear time-varying QP instead. Here both run the same scenario, side by side. The step
times printed are measured while this page is built, on the machine that builds it, which may be
busy; :doc:`/benchmarks/vs_nmpc` measures the ratio over the whole suite."""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt
import numpy as np

import linmpc
from linmpc.control.nonlinear import NMPC
from linmpc.scenarios.factory import mpc_config
from linmpc.viz.plots import draw_map

planned = linmpc.plan(linmpc.load_scenario("uturn"))
N = 15
controllers = {
    "LTV (osqp)": linmpc.make_tracker(planned, horizon=N),
    "NMPC (ipopt)": NMPC(planned.reference, mpc_config(planned.scenario, horizon=N)),
}
runs = {name: linmpc.simulate(planned, c) for name, c in controllers.items()}
for name, sim in runs.items():
    r = sim.result()
    print(
        f"{name:13s} reached={r['reached_goal']} time={r['time_to_goal_s']:.1f} s "
        f"energy={r['energy']:.1f} RMSE={r['tracking_rmse_m']:.3f} m "
        f"step median={r['step_time_ms']['median']:.1f} ms"
    )

# %%
# Trajectories and step times
# ---------------------------
fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(11, 4.5))
draw_map(ax, planned)
for name, sim in runs.items():
    ax.plot(sim.states[:, 0], sim.states[:, 1], label=name)
ax.legend(loc="lower right")
for name, sim in runs.items():
    ms = np.array([rec.step_time_s for rec in sim.records]) * 1e3
    ax_t.hist(ms, bins=np.geomspace(0.3, 300, 40), alpha=0.6, label=name)
ax_t.set_xscale("log")
ax_t.set_xlabel("step time [ms]")
ax_t.set_ylabel("steps")
ax_t.legend()
fig.tight_layout()
plt.show()

ratio = np.median([r.step_time_s for r in runs["NMPC (ipopt)"].records]) / np.median(
    [r.step_time_s for r in runs["LTV (osqp)"].records]
)
print(f"median step: the LTV tracker is {ratio:.1f}x faster than the NMPC here")
