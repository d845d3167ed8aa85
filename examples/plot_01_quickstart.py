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
# runs A* and smooths the path into a time-stamped reference; ``make_tracker`` builds the LTV
# tracker with the scenario's limits and ``[mpc]`` settings; ``simulate`` closes the loop on the
# exact unicycle.
import matplotlib.pyplot as plt

from linmpc.metrics import result
from linmpc.pipeline import make_tracker, plan
from linmpc.plots import draw_map
from linmpc.scenario import load_scenario
from linmpc.sim import simulate

scenario = load_scenario("paper")
planned = plan(scenario)
run = simulate(planned, make_tracker(planned))
summary = result(run)
print(f"reached: {summary['reached_goal']} in {summary['time_to_goal_s']:.1f} s")
print(f"collisions: {summary['collisions']}, min clearance {summary['min_clearance_m']:.3f} m")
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
