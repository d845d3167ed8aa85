"""
Planning on a ROS map
=====================

Read a ROS map_server map (a YAML file and a PGM image), inflate it by the robot radius, and
plan on it: 8-connected A*, A* shortcut by line of sight, Lazy Theta*, and A* on a costmap that
keeps away from the shelves. The warehouse map ships with the benchmark scenarios.
"""

# %%
# Load the map
# ------------
# ``from_ros_yaml`` follows map_server: the image path is relative to the YAML, the origin is
# the lower-left pixel, and the thresholds decide free, occupied and unknown (blocked by default).
import matplotlib.pyplot as plt
import numpy as np

import linmpc
import planners
from linmpc.scenarios.files import scenario_dir

yaml_path = scenario_dir() / "maps" / "warehouse.yaml"
print(yaml_path.read_text())
grid = planners.OccupancyGrid.from_ros_yaml(yaml_path)
print(f"{grid.shape[1]} x {grid.shape[0]} cells of {grid.resolution} m, origin {grid.origin}")

# %%
# Inflate and search
# ------------------
# Inflation blocks every cell within the robot radius (plus half a cell) of an obstacle, so the
# search can treat the robot as a point.
robot_radius = 0.3
inflated = grid.inflate(robot_radius + 0.5 * np.sqrt(2) * grid.resolution, border=True)
start = inflated.cell_of(-0.5, 0.5)
goal = inflated.cell_of(20.0, 13.5)
astar = planners.astar(inflated, start, goal)
short = planners.shortcut(inflated, astar.cells)
theta = planners.theta_star(inflated, start, goal)
costs = planners.inflation_costs(inflated, weight=4.0, decay=2.0)
kept = planners.astar(inflated, start, goal, costs=costs)
kept_short = planners.shortcut(inflated, kept.cells, costs)


def length(cells: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum()) * grid.resolution


print(f"8-connected A*      {astar.length:6.2f} m, {len(astar.cells)} cells")
print(f"A* + shortcut       {length(short):6.2f} m, {len(short)} waypoints")
print(f"Lazy Theta*         {theta.length:6.2f} m, {len(theta.cells)} waypoints")
print(f"costmap A* + cut    {length(kept_short):6.2f} m, {len(kept_short)} waypoints")

# %%
# The paths
# ---------
x0, y0 = grid.origin
extent = (x0, x0 + grid.shape[1] * grid.resolution, y0, y0 + grid.shape[0] * grid.resolution)
fig, ax = plt.subplots(figsize=(10, 7))
ax.imshow(costs, origin="lower", extent=extent, cmap="Oranges", vmin=1, vmax=5, alpha=0.5)
ax.imshow(grid.occupied, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.3, alpha=0.6)
for cells, style, label in (
    (astar.cells, "k:", "8-connected A*"),
    (short, "b-", "A* + shortcut"),
    (theta.cells, "g--", "Lazy Theta*"),
    (kept_short, "r-", "costmap A* + shortcut"),
):
    xy = inflated.centers(cells)
    ax.plot(xy[:, 0], xy[:, 1], style, lw=1.8, label=label)
ax.set_aspect("equal")
ax.legend(loc="upper left")
ax.set_xlabel("x [m]")
ax.set_ylabel("y [m]")
plt.show()

# %%
# From a scenario file
# --------------------
# A scenario names the map as ``[arena] map = "maps/warehouse.yaml"``; the map then sets the
# arena, and its blocked cells become boxes that the MPC's obstacle cuts and the collision check
# see too. ``linmpc run examples/scenarios/warehouse.toml`` runs it end to end.

scenario = linmpc.load_scenario("warehouse")
planned = linmpc.plan(scenario)
print(f"{len(scenario.map_boxes)} boxes stand for {int(grid.occupied.sum())} blocked cells")
