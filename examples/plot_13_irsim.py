"""
Running the tracker in IR-SIM
=============================

`IR-SIM <https://github.com/hanruihua/ir-sim>`_ is a Python navigation simulator that no one on
the linmpc team wrote: a differential-drive robot, a disc on the way and a disc that drives
across it, with IR-SIM's own kinematics and collision check. linmpc plans with
:func:`linmpc.plan_path` (no scenario file), tracks with the plan's tracker, reads the
simulator's obstacles as an array each step (moving discs included), and scores the run with
:func:`linmpc.from_log`, as it scores its own. Needs ``pip install ir-sim`` (the ``irsim``
extra).
"""

# %%
# The world, in IR-SIM's own YAML
# -------------------------------
import contextlib
import io
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import linmpc

with contextlib.redirect_stdout(io.StringIO()):  # IR-SIM prints each GUI backend it cannot load
    import irsim

WORLD = """
world:
  height: 10
  width: 20
  step_time: 0.1
  sample_time: 0.1
  collision_mode: 'stop'
robot:
  - kinematics: {name: 'diff'}
    shape: {name: 'circle', radius: 0.3}
    state: [1, 5, 0]
    goal: [19, 5, 0]
    vel_min: [-1.0, -1.0]
    vel_max: [1.0, 1.0]
obstacle:
  - shape: {name: 'circle', radius: 0.8}
    state: [8, 5.2, 0]
  - shape: {name: 'circle', radius: 0.5}
    kinematics: {name: 'omni'}
    state: [13, 1.0, 0]
    goal: [13, 9.2, 0]
    behavior: {name: 'dash'}
    vel_min: [-0.25, -0.25]
    vel_max: [0.25, 0.25]
"""
folder = Path(tempfile.mkdtemp())
(folder / "world.yaml").write_text(WORLD)
env = irsim.make(
    str(folder / "world.yaml"), display=False, disable_all_plot=True, log_level="ERROR"
)
robot = env.robot
dt = env.step_time


def discs() -> np.ndarray:
    """IR-SIM's obstacles as linmpc's (n, 5) rows: x, y, r, vx, vy, positions now."""
    rows = []
    for ob in env.obstacle_list:
        velocity = np.asarray(ob.velocity, dtype=float).ravel()
        moving = np.zeros(2) if ob.static else velocity[:2]  # an omni obstacle's (vx, vy)
        rows.append([*np.asarray(ob.state, dtype=float).ravel()[:2], ob.radius, *moving])
    return np.array(rows)


static = np.array([ob.static for ob in env.obstacle_list])


# %%
# Plan round what is known, track what is seen
# --------------------------------------------
# The static disc is known to the planner; the moving one only to the tracker, as IR-SIM
# reports it at every step. The robot's limits are IR-SIM's; the margin is raised from the
# default 3 cm, since this plant is not the model linmpc predicts with.
rows = discs()
known = [linmpc.Circle(x, y, r) for x, y, r, _, _ in rows[static]]
planned = linmpc.plan_path(
    np.asarray(robot.state, dtype=float).ravel()[:3],
    (19.0, 5.0),
    known,
    arena=(0.0, 0.0, 20.0, 10.0),
    robot_radius=0.3,
    v_max=1.0,
    w_max=1.0,
    goal_tolerance=0.2,
    obstacle_margin=0.08,
    dt=dt,
)
tracker = linmpc.make_tracker(planned)

times, states, controls, records, tracks = [0.0], [], [], [], []
contacts = 0
for k in range(int(40.0 / dt)):
    state = np.asarray(robot.state, dtype=float).ravel()[:3]
    states.append(state)
    tracks.append(discs()[:, :2])
    u, record = tracker.step(state, k * dt, discs())
    env.step(u.reshape(2, 1))  # IR-SIM's diff drive takes (v, w) as a column
    controls.append(u)
    records.append(record)
    times.append((k + 1) * dt)
    contacts += bool(robot.collision)
    if tracker.reached(np.asarray(robot.state).ravel()) and tracker.at_rest(state, u):
        break
states.append(np.asarray(robot.state, dtype=float).ravel()[:3])

run = linmpc.from_log(
    planned, times, states, controls, records=records, controller="ltv", solver="osqp", horizon=20
)
result = run.result()
print(run.summary())
# from_log checked the known disc; the moving one is measured here, from its logged track.
gap = np.hypot(*(run.states[:-1, None, :2] - np.array(tracks)).transpose(2, 0, 1))
moving_clear = float((gap - rows[:, 2] - 0.3)[:, ~static].min())
print(f"least clearance to the moving disc: {moving_clear:.3f} m")
print(f"IR-SIM's own collision check: {contacts} colliding steps")

# %%
# The run
# -------
fig, ax = plt.subplots(figsize=(9, 4.5))
track = np.array(tracks)
for j, (x, y, r, _, _) in enumerate(rows):
    ax.add_patch(plt.Circle((x, y), r, color="0.4" if static[j] else "tab:orange", alpha=0.5))
    if not static[j]:
        ax.plot(
            track[:, j, 0], track[:, j, 1], ":", color="tab:orange", label="moving disc's track"
        )
ax.plot(*planned.path.T, "k--", lw=1, label="planned path")
ax.plot(run.states[:, 0], run.states[:, 1], color="tab:blue", label="robot in IR-SIM")
ax.set_xlim(0, 20)
ax.set_ylim(0, 10)
ax.set_aspect("equal")
ax.legend(loc="upper left", fontsize=8)
ax.set_title(
    f"reached: {result['reached_goal']}, IR-SIM collisions: {contacts}, "
    f"RMSE {result['tracking_rmse_m']:.3f} m"
)
plt.show()
