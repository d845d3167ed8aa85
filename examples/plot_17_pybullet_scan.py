"""
A Husky in PyBullet that sees through a laser scan
==================================================

A skid-steer robot in a physics engine, seen only through its own sensor: PyBullet's Clearpath
Husky (``husky/husky.urdf`` of ``pybullet_data``, four wheels on velocity motors, 240 Hz) in a
room whose walls the planner knows, with a crate on the way that it does not. The tracker is
given, at every step, a 360-beam :class:`linmpc.LaserScan` cast with ``rayTestBatch`` from the
laser on the robot's top plate (:doc:`/concepts/sensors`): no obstacle list at all. A
skid-steer turns less than its wheels say (they slide sideways), so its effective track width
is measured first, by a spin on the spot. Needs PyBullet: the ``pybullet`` extra.
"""

# %%
# The room, the robot, and the track width that makes it turn as told
# --------------------------------------------------------------------
import matplotlib.pyplot as plt
import numpy as np
import pybullet as pb
import pybullet_data

import linmpc

WHEELS, WHEEL_RADIUS, URDF_TRACK = (2, 3, 4, 5), 0.1651, 0.571  # the URDF's joints and sizes
PHYSICS = 24  # 240 Hz physics under a 10 Hz tracker
walls = [
    linmpc.Box(0.0, 0.0, 14.0, 0.2),
    linmpc.Box(0.0, 7.8, 14.0, 8.0),
    linmpc.Box(0.0, 0.0, 0.2, 8.0),
    linmpc.Box(13.8, 0.0, 14.0, 8.0),
    linmpc.Box(6.0, 0.0, 6.6, 4.6),  # a wall across half the room
]
crate = linmpc.Box(9.6, 4.2, 10.4, 5.0)  # not on the planner's map


def world() -> int:
    """A fresh physics world with the room and the crate; returns the Husky's body."""
    pb.resetSimulation()
    pb.setAdditionalSearchPath(pybullet_data.getDataPath())
    pb.setGravity(0, 0, -9.81)
    pb.loadURDF("plane.urdf")
    for box in [*walls, crate]:
        half = [(box.x1 - box.x0) / 2, (box.y1 - box.y0) / 2, 0.5]
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
        centre = [(box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2, 0.5]
        pb.createMultiBody(0, shape, basePosition=centre)
    return pb.loadURDF("husky/husky.urdf", [1.5, 1.5, 0.2])


def pose(husky: int) -> np.ndarray:
    (x, y, _), q = pb.getBasePositionAndOrientation(husky)
    return np.array([x, y, pb.getEulerFromQuaternion(q)[2]])


def drive(husky: int, left: float, right: float) -> None:
    speeds = [left, right, left, right]  # front left, front right, rear left, rear right
    pb.setJointMotorControlArray(
        husky, WHEELS, pb.VELOCITY_CONTROL, targetVelocities=speeds, forces=[60.0] * 4
    )


pb.connect(pb.DIRECT)
husky = world()
drive(husky, -4.0, 4.0)  # spin on the spot: the wheels say r (wR - wL) / track
for _ in range(240 * 3):
    pb.stepSimulation()
start = pose(husky)[2]
for _ in range(240 * 2):
    pb.stepSimulation()
turned = (pose(husky)[2] - start + np.pi) % (2 * np.pi) - np.pi  # (under half a turn in 2 s)
track = WHEEL_RADIUS * 8.0 / (turned / 2.0)
print(f"effective track width {track:.3f} m (the URDF's wheels are {URDF_TRACK} m apart)")

# %%
# The loop: a scan from the top plate, a step, wheel speeds
# ---------------------------------------------------------
planned = linmpc.plan_path(
    (1.5, 1.5, 0.0),
    (12.0, 2.0),
    walls,
    arena=(0.0, 0.0, 14.0, 8.0),
    robot_radius=0.62,  # the Husky's 0.99 x 0.67 m outline, as a disc
    v_max=0.8,
    w_max=1.2,
    goal_tolerance=0.3,
)
BEAMS = 360
angles = np.linspace(-np.pi, np.pi, BEAMS, endpoint=False)


def scan(state: np.ndarray) -> linmpc.LaserScan:
    """360 beams of 8 m from the laser 0.48 m high on the robot's centre line."""
    x, y, theta = state
    a = theta + angles
    origins = np.column_stack([np.full(BEAMS, x), np.full(BEAMS, y), np.full(BEAMS, 0.48)])
    ends = origins + 8.0 * np.column_stack([np.cos(a), np.sin(a), np.zeros(BEAMS)])
    hits = pb.rayTestBatch(origins.tolist(), ends.tolist())
    ranges = np.array([8.0 * h[2] if h[0] not in (-1, husky) else np.inf for h in hits])
    return linmpc.LaserScan(ranges, -np.pi, 2 * np.pi / BEAMS, range_max=8.0, pose=(x, y, theta))


husky = world()
tracker = linmpc.make_tracker(planned)
recorder = linmpc.Recorder()
dt, state, contacts = planned.reference.dt, pose(husky), 0
for k in range(int(60.0 / dt)):
    seen = scan(state)
    u, record = tracker.step(state, k * dt, seen)
    recorder.add(k * dt, state, u, seen, record)
    left, right = linmpc.wheel_speeds(u[0], u[1], track, WHEEL_RADIUS)
    drive(husky, left, right)
    for _ in range(PHYSICS):
        pb.stepSimulation()
        contacts += any(c[2] != 0 for c in pb.getContactPoints(bodyA=husky))  # not the floor
    state = pose(husky)
    if tracker.reached(state) and tracker.at_rest(state, u):
        break
recorder.end((k + 1) * dt, state)
run = recorder.score(
    planned, controller="ltv", solver=tracker.solver_name, horizon=tracker.config.horizon
)
print(f"PyBullet contacts with walls or the crate in {contacts} physics steps")
print(run.summary())

# %%
# The run, and the hits the robot saw
# -----------------------------------
fig, ax = plt.subplots(figsize=(9, 5.5))
for box in walls:
    ax.add_patch(plt.Polygon(box.outline(), closed=True, color="0.4", alpha=0.6))
ax.add_patch(plt.Polygon(crate.outline(), closed=True, color="tab:orange", alpha=0.6))
for seen in recorder.obstacles[::10]:
    hits = seen.points().xy
    ax.plot(hits[:, 0], hits[:, 1], ".", ms=1, color="tab:red", alpha=0.3)
ax.plot(*planned.path.T, "k--", lw=1, label="planned path (walls only)")
r = run.result()
ax.plot(*run.states[:, :2].T, label=f"Husky: reached {r['reached_goal']}, contacts {contacts}")
ax.set_xlim(0, 14)
ax.set_ylim(0, 8)
ax.set_aspect("equal")
ax.legend(loc="upper right", fontsize=8)
ax.set_title("A Husky on scans alone")
plt.show()
pb.disconnect()
