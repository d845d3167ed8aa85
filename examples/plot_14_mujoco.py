"""
Running the tracker on a MuJoCo robot
=====================================

A physics engine, not linmpc's kinematic plant: `MuJoCo <https://mujoco.org>`_ simulates a 2 kg
chassis on two velocity-controlled wheels and a caster ball (``examples/robots/diffbot.xml``),
at 500 Hz, with friction, inertia and wheel slip. The tracker runs at 10 Hz on the measured
pose; its (v, w) become wheel speeds with :func:`linmpc.wheel_speeds`. One run on a good floor,
one on a slippery one. Needs MuJoCo's bindings: the ``mujoco`` extra (``mujoco-core``).
"""

# %%
# The robot, its arena and the obstacles
# --------------------------------------
from pathlib import Path

import matplotlib.pyplot as plt
import mujoco
import numpy as np

import linmpc
from linmpc.sim.result import SimResult

# Beside this script (the gallery runs it from its folder, where it has no __file__).
HERE = Path(globals().get("__file__", "plot_14_mujoco.py")).resolve().parent
ROBOT = HERE / "robots" / "diffbot.xml"
TRACK, WHEEL = 0.4, 0.1  # metres: the MJCF's wheel track and wheel radius
PHYSICS_STEPS = 50  # 500 Hz physics under a 10 Hz tracker
known = [linmpc.Circle(6.0, 4.6, 0.7), linmpc.Box(10.0, 6.5, 11.0, 10.0)]
unseen = linmpc.Circle(13.5, 5.0, 0.5)  # not on the planner's map: the tracker must go round


def world(friction: float) -> tuple[mujoco.MjModel, list[int]]:
    """The robot with the obstacles as static geoms, on a floor of this friction."""
    spec = mujoco.MjSpec.from_file(str(ROBOT))
    floor = spec.geoms[0]
    floor.friction[0] = friction
    floor.priority = 1  # its friction, not the tyres' (MuJoCo takes the larger otherwise)
    for i, ob in enumerate([*known, unseen]):
        geom = spec.worldbody.add_geom(name=f"obstacle{i}")
        if isinstance(ob, linmpc.Circle):
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.size = [ob.radius, 0.3, 0]
            geom.pos = [ob.x, ob.y, 0.3]
        else:
            geom.type = mujoco.mjtGeom.mjGEOM_BOX
            geom.size = [(ob.x1 - ob.x0) / 2, (ob.y1 - ob.y0) / 2, 0.3]
            geom.pos = [(ob.x0 + ob.x1) / 2, (ob.y0 + ob.y1) / 2, 0.3]
    model = spec.compile()
    obstacle_geoms = [model.geom(f"obstacle{i}").id for i in range(len(known) + 1)]
    return model, obstacle_geoms


def pose(data: mujoco.MjData) -> np.ndarray:
    """The chassis's (x, y, yaw) from its free joint."""
    w, x, y, z = data.qpos[3:7]
    return np.array([*data.qpos[:2], np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])


planned = linmpc.plan_path(
    (1.0, 5.0, 0.0),
    (19.0, 5.0),
    known,
    arena=(0.0, 0.0, 20.0, 10.0),
    robot_radius=0.3,
    v_max=0.8,
    w_max=1.5,
    goal_tolerance=0.25,
    obstacle_margin=0.08,
)


# %%
# The loop: measure, step, command the wheels, let the physics run
# ----------------------------------------------------------------
def run(friction: float) -> tuple[SimResult, int]:
    model, obstacle_geoms = world(friction)
    data = mujoco.MjData(model)
    tracker = linmpc.make_tracker(planned)
    dt = planned.reference.dt
    times, states, controls, records = [0.0], [pose(data)], [], []
    samples, sample_times, contacts = [pose(data)], [0.0], 0
    for k in range(int(60.0 / dt)):
        u, record = tracker.step(states[-1], k * dt, [*known, unseen])
        left, right = linmpc.wheel_speeds(
            *tracker.model.velocity_command(states[-1], u, dt), TRACK, WHEEL
        )
        data.ctrl[:] = [left, right]
        for j in range(PHYSICS_STEPS):
            mujoco.mj_step(model, data)
            hits = {int(data.contact[i].geom1) for i in range(data.ncon)}
            hits |= {int(data.contact[i].geom2) for i in range(data.ncon)}
            contacts += bool(hits & set(obstacle_geoms))
            samples.append(pose(data))
            sample_times.append(k * dt + (j + 1) * model.opt.timestep)
        times.append((k + 1) * dt)
        states.append(pose(data))
        controls.append(u)
        records.append(record)
        if tracker.reached(states[-1]) and tracker.at_rest(states[-1], u):
            break
    result = linmpc.from_log(
        planned,
        times,
        states,
        controls,
        records=records,
        samples=samples,
        sample_times=sample_times,
        obstacles=[unseen],
        controller="ltv",
        solver=tracker.solver_name,
        horizon=tracker.config.horizon,
    )
    return result, contacts


runs = {friction: run(friction) for friction in (1.0, 0.05)}
for friction, (result, contacts) in runs.items():
    print(f"floor friction {friction}: MuJoCo contacts with obstacles in {contacts} physics steps")
    print(result.summary())

# %%
# The two runs
# ------------
fig, ax = plt.subplots(figsize=(9, 4.5))
for ob in [*known, unseen]:
    colour = "0.4" if ob in known else "tab:orange"
    ax.add_patch(plt.Polygon(ob.outline(), closed=True, color=colour, alpha=0.6))
ax.plot(*planned.path.T, "k--", lw=1, label="planned path")
for friction, (result, contacts) in runs.items():
    r = result.result()
    label = f"friction {friction}: reached {r['reached_goal']}, contacts {contacts}, "
    label += f"RMSE {r['tracking_rmse_m']:.3f} m"
    ax.plot(result.states[:, 0], result.states[:, 1], label=label)
ax.set_xlim(0, 20)
ax.set_ylim(0, 10)
ax.set_aspect("equal")
ax.legend(loc="upper left", fontsize=8)
ax.set_title("The tracker on a MuJoCo robot")
plt.show()
