"""
Replanning when a surprise seals the gap
========================================

The planner's path goes through the nearest gap in a wall. A surprise the planner did not know
about fills that gap when the robot is about 5 m from it. Tracking alone cannot help: the
tracker keeps the robot off the surprise, and the robot parks in front of it until the time runs
out. With ``replan = "blocked"`` in the
scenario's ``[navigation]`` table (see :doc:`/concepts/navigation`), the Navigator marks the
surprise on its map as soon as it sees it across the path, plans again from where the robot is,
and the tracker follows the new reference through the far gap.
"""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses

import matplotlib.pyplot as plt

import linmpc
from linmpc.viz.plots import draw_map

scenario = linmpc.load_scenario("sealed_gap")  # [navigation] replan = "blocked"
runs = {}
for mode in ("off", "blocked"):
    settings = dataclasses.replace(scenario.navigation, replan=mode)
    planned = linmpc.plan(dataclasses.replace(scenario, navigation=settings))
    runs[mode] = linmpc.simulate(planned, linmpc.make_tracker(planned))
for mode, sim in runs.items():
    r = sim.result()
    print(
        f"replan={mode:8s} {r['termination']:8s} replans={r['replans']} "
        f"time={sim.times[-1]:.1f} s collisions={r['collisions']} energy={r['energy']:.1f}"
    )

# %%
# The old path runs through the sealed gap; the new one, planned from where the robot was when
# it saw the surprise, goes round through the far gap. Without replanning the robot waits in
# front of the surprise.
fig, ax = plt.subplots(figsize=(8, 5.5))
sim = runs["blocked"]
draw_map(ax, sim.plan)
old = sim.plan.path
ax.plot(*old.T, "k--", lw=1.2, label="first plan")
for t0, ref in sim.references[1:]:
    ax.plot(*ref.states[:, :2].T, "b:", lw=2.5, zorder=5, label=f"replanned at t = {t0:.1f} s")
ax.plot(sim.states[:, 0], sim.states[:, 1], "r-", lw=1.8, label="with replanning")
parked = runs["off"]
ax.plot(parked.states[:, 0], parked.states[:, 1], color="tab:orange", lw=1.8, label="without")
ax.legend(loc="upper left", fontsize=8)
ax.set_title("A sealed gap: the first plan, the new one, and both runs")
plt.show()
