"""
Obstacles and surprises: the half-plane cuts
============================================

The QP stays convex because every obstacle becomes, at every stage of the horizon, one linear
inequality: a half-plane tangent to the obstacle grown by the robot radius and a margin,
``n' p_k >= b`` (softened by a slack that costs far more than any detour). This tutorial freezes
one step of the corridor scenario, where a disc appears against the wall, and draws the cuts.
"""

# %%
# Run until the surprise is in view
# ---------------------------------
import matplotlib.pyplot as plt
import numpy as np

import linmpc
from linmpc import ObstacleSet
from linmpc.constraints.cuts import stage_cuts
from linmpc.sim.loop import visible_obstacles
from linmpc.viz.plots import draw_map

planned = linmpc.plan(linmpc.load_scenario("corridor_surprise"))
tracker = linmpc.make_tracker(planned, horizon=20)
run = linmpc.simulate(planned, tracker)
surprise = planned.surprises[0]
# The step at which the robot is closest to the surprise, where the cuts matter most.
gap = np.hypot(run.states[:-1, 0] - surprise.x, run.states[:-1, 1] - surprise.y)
k = int(np.argmin(gap)) - 8
record, state, t = run.records[k], run.states[k], run.times[k]
print(f"step {k} at t = {t:.1f} s, status {record.status}, max slack {record.max_slack:.3g} m")

# %%
# Rebuild that step's cuts
# ------------------------
# The tracker linearises around its previous plan shifted by one stage; the plan it returned at
# this step is a close stand-in. ``linmpc.constraints.cuts.stage_cuts`` gives a normal and an
# offset per stage and obstacle; the tracker keeps the nearest few (``obstacle_slots``) within
# reach.
cfg = tracker.config
stages = record.states[1:]
times = t + cfg.dt * np.arange(1, cfg.horizon + 1)
obstacles = ObstacleSet(visible_obstacles(planned, t))
near = obstacles.near(stages[:, :2], times, cfg.reach)
normal, offset, clearance = stage_cuts(
    near,
    stages[:, :2],
    stages[:, 2],
    times,
    state[:2],
    cfg.robot_radius + cfg.obstacle_margin,
    cfg.arena,
)
print(f"{len(near)} obstacles in reach, cuts array {normal.shape}")

# %%
# The cuts over the horizon
# -------------------------
# Each line is one stage's boundary for one obstacle, drawn near that stage; the allowed side is
# away from the obstacle. Every predicted position (dots) satisfies its own stage's cuts.
fig, ax = plt.subplots(figsize=(8, 5))
draw_map(ax, planned)
colors = plt.cm.viridis(np.linspace(0, 1, cfg.horizon))
for j in range(cfg.horizon):
    p = stages[j, :2]
    for i in range(normal.shape[1]):
        if clearance[j, i] > cfg.reach:
            continue
        n, b = normal[j, i], offset[j, i]
        foot = p - (n @ p - b) * n  # the point of the boundary nearest the stage
        along = np.array([-n[1], n[0]])
        seg = foot + np.outer([-0.6, 0.6], along)
        ax.plot(*seg.T, color=colors[j], lw=1)
    ax.plot(*p, "o", color=colors[j], ms=3)
ax.plot(*state[:2], "ks", label="robot now")
ax.set_xlim(state[0] - 4, state[0] + 6)
ax.set_ylim(state[1] - 3, state[1] + 3)
ax.legend(loc="upper left")
ax.set_title("Half-plane cuts, stage 1 (purple) to stage N (yellow)")
plt.show()

# %%
# Do the predicted stages keep to their cuts?
# -------------------------------------------
margin = np.einsum("pnd,pd->pn", normal, stages[:, :2]) - offset
active = clearance < cfg.reach
print("smallest margin over the active cuts:", float(margin[active].min()), "m")
