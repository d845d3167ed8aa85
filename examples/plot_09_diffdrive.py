"""
An acceleration-limited robot: wheel speeds against their limits
================================================================

The paper's unicycle takes its speeds as inputs, so it may change them at once. A real
differential-drive robot cannot: its motors bound the accelerations, and each wheel's rim speed is
bounded, so at full speed it cannot turn as fast as at rest. The ``diffdrive`` model (see
:doc:`/concepts/models`) makes the speeds ``(v, w)`` states and the accelerations ``(a, alpha)``
inputs, with those limits as rows of the same fixed-pattern QP.

Here the same planned scenario runs with each model, and the acceleration-limited robot's wheel
speeds and accelerations are drawn against their limits.
"""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

import linmpc
from linmpc import DiffDrive
from linmpc.viz.plots import draw_map

scenario = linmpc.load_scenario("paper")
robot = DiffDrive(wheel_base=0.8, wheel_speed_max=1.6, accel_max=0.8, angular_accel_max=1.5)
runs = {}
for label, model in (("unicycle", scenario.model), ("diffdrive", robot)):
    # In a scenario file this is [robot] model = "diffdrive" with the same four parameters.
    planned = linmpc.plan(dataclasses.replace(scenario, model=model))
    runs[label] = linmpc.simulate(planned, linmpc.make_tracker(planned))
for label, sim in runs.items():
    r = sim.result()
    print(
        f"{label:9s} reached={r['reached_goal']} time={r['time_to_goal_s']:.1f} s "
        f"collisions={r['collisions']} energy={r['energy']:.1f} "
        f"RMSE={r['tracking_rmse_m']:.3f} m limit_violation={r['limit_violation']:.1e}"
    )

# %%
# The two trajectories: the acceleration-limited robot rounds the corners more widely, because
# it cannot slow down or start turning at once.
fig, ax = plt.subplots(figsize=(6, 6))
draw_map(ax, runs["unicycle"].plan)
for label, sim in runs.items():
    ax.plot(sim.states[:, 0], sim.states[:, 1], lw=1.5, label=label)
ax.legend(loc="upper left")
ax.set_title("Same path, two robot models")
plt.show()

# %%
# Wheel speeds and accelerations of the ``diffdrive`` run against their limits. The wheel limit
# (1.6 m/s) is below the top speed of 2 m/s, so the outer wheel saturates in the turns and the
# robot slows down to turn.
sim = runs["diffdrive"]
wheels = robot.wheel_speeds(sim.states)
t = sim.times
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
axes[0].plot(t, wheels[:, 0], label="left wheel")
axes[0].plot(t, wheels[:, 1], label="right wheel")
for sign in (1, -1):
    axes[0].axhline(sign * robot.wheel_speed_max, color="k", ls="--", lw=0.8)
axes[0].set_ylabel("rim speed [m/s]")
axes[0].legend(loc="lower right")
axes[1].step(t[:-1], sim.controls[:, 0], where="post", label="a [m/s²]")
axes[1].step(t[:-1], sim.controls[:, 1], where="post", label="alpha [rad/s²]")
for limit in (robot.accel_max, robot.angular_accel_max):
    for sign in (1, -1):
        axes[1].axhline(sign * limit, color="k", ls=":", lw=0.8)
axes[1].set_ylabel("acceleration")
axes[1].set_xlabel("t [s]")
axes[1].legend(loc="lower right")
print(f"largest rim speed {np.abs(wheels).max():.3f} m/s (limit {robot.wheel_speed_max} m/s)")
plt.show()
