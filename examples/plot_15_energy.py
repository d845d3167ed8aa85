"""
Energy: a reference that waits for the robot
============================================

The paper's cost keeps the kinetic energy v^2 low, but a reference indexed by time pins the
robot's speed to the reference's: the energy weight hardly matters. With
``[mpc] reference = "progress"`` the progress along the path is predicted, and the energy
weight trades v^2 against progress (see the concepts page on progress). Here both references on
the paper's scenario, side by side.
"""

# %%
# The energy weight's front
# -------------------------
# One run per weight and reference. Energy is the paper's kE = v^2 summed over time, in m^2/s.
import matplotlib.pyplot as plt

import linmpc
from linmpc.scenarios.files import override

scenario = linmpc.load_scenario("paper")
weights = (0.01, 0.1, 1.0)
front: dict[str, list[tuple[float, float]]] = {"time": [], "progress": []}
runs = {}
for reference in front:
    for weight in weights:
        changed = override(scenario, {"mpc.reference": reference, "mpc.energy_weight": weight})
        run = linmpc.simulate(linmpc.plan(changed), max_time=300)
        res = run.to_json()
        print(
            f"{reference:8s} energy_weight {weight:5g}: reached {res['reached_goal']}, "
            f"{res['time_to_goal_s']:.1f} s, energy {res['energy']:.1f} m^2/s, "
            f"distance to the path {res['contour_rmse_m']:.2f} m"
        )
        front[reference].append((res["time_to_goal_s"], res["energy"]))
        runs[reference, weight] = run

fig, ax = plt.subplots(figsize=(6, 4))
for reference, points in front.items():
    ax.plot(*zip(*points, strict=True), "o-", label=f'reference = "{reference}"')
    for (t, e), w in zip(points, weights, strict=True):
        ax.annotate(f"{w:g}", (t, e), fontsize=8)
ax.set_xlabel("time to goal [s]")
ax.set_ylabel("energy, sum of v^2 dt [m^2/s]")
ax.set_title("paper: the energy weight's front (labels: energy_weight)")
ax.legend()
plt.show()

# %%
# The speed, before and after
# ---------------------------
# At the default weight (0.1). By the clock, the robot sprints after the surprise to catch up
# with a reference that ran on; waiting, it cruises at
# ``reference_speed * progress_weight / (progress_weight + energy_weight)`` all the way.
fig, ax = plt.subplots(figsize=(7, 3))
for reference, style in (("time", "--"), ("progress", "-")):
    run = runs[reference, 0.1]
    ax.plot(run.times[:-1], run.velocities[:, 0], style, label=f'reference = "{reference}"')
ax.set_xlabel("t [s]")
ax.set_ylabel("v [m/s]")
ax.legend()
plt.show()
