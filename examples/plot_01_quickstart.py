"""
Quickstart: the paper's scenario
================================

Plan the paper's experiment with A*, track it with the LTV MPC, and plot what happened: a 50 m
arena, known discs that the planner goes round, and a disc that appears on the planned path after
planning, which only the controller sees.
"""

# %%
# Load, plan, track
# -----------------
# The scenario file ships with the package. ``plan`` rasterises and inflates the known obstacles,
# runs A* and smooths the path into a time-stamped reference; ``simulate`` builds the LTV tracker
# with the scenario's limits and ``[mpc]`` settings and closes the loop on the exact unicycle.
# One import is enough.
# The times printed here are measured while this page is built, on the machine that builds
# it, which may be busy: read them as this build's, and the side-by-side ratios of
# :doc:`/benchmarks/realtime` as the measurement.
import matplotlib.pyplot as plt

import linmpc
from linmpc.viz.plots import draw_map

scenario = linmpc.load_scenario("paper")
planned = linmpc.plan(scenario)
run = linmpc.simulate(planned)
print(run.summary())
summary = run.to_json()  # the result JSON object; run.to_json("result.json") also writes it
print(f"energy {summary['energy']:.1f}, tracking RMSE {summary['tracking_rmse_m']:.3f} m")

# %%
# The trajectory
# --------------
# The dashed line is the planned path; the blue disc is the surprise the MPC steps round.
fig, ax = plt.subplots(figsize=(6, 6))
draw_map(ax, planned)
ax.plot(*planned.path.T, "k--", lw=1, label="planned path")
ax.plot(run.states[:, 0], run.states[:, 1], "r", lw=2, label="LTV MPC")
ax.legend(loc="upper left")
plt.show()

# %%
# Speed and turn rate stay within the limits
# ------------------------------------------
fig, (ax_v, ax_w) = plt.subplots(2, 1, sharex=True, figsize=(7, 4))
t = run.times[:-1]
ax_v.plot(t, run.controls[:, 0])
ax_v.axhline(scenario.v_max, color="0.5", ls=":")
ax_v.set_ylabel("v [m/s]")
ax_w.plot(t, run.controls[:, 1])
ax_w.axhline(scenario.w_max, color="0.5", ls=":")
ax_w.axhline(-scenario.w_max, color="0.5", ls=":")
ax_w.set_ylabel("w [rad/s]")
ax_w.set_xlabel("t [s]")
plt.show()
