"""
Embedding the tracker in your own control loop
==============================================

No ``linmpc.sim.loop``: your plant, your timer. The tracker is an object with one method,
``step(state, t, obstacles) -> (u, record)``, that always returns an input within its limits.
Here the "robot" is a unicycle whose wheels lag the command and whose odometry is noisy, run by a
fixed-rate loop.
"""

# %%
# A reference and a tracker
# -------------------------
import time

import matplotlib.pyplot as plt
import numpy as np

from linmpc import Circle, LTVTracker, Reference, exact_step

dt = 0.1
ref = Reference.from_path([[0, 0], [8, 0], [8, 6], [2, 6]], dt=dt, speed=0.8, start_heading=0.0)
tracker = LTVTracker(ref, solver="osqp", horizon=20, v_max=1.0, w_max=1.2, robot_radius=0.3)
obstacles = [Circle(8.1, 3.0, 0.5)]  # on the path; the reference knows nothing of it


# %%
# Your plant: first-order actuator lag and noisy measurements
# -----------------------------------------------------------
class LaggyRobot:
    def __init__(self, lag: float = 0.3, noise: float = 0.01, seed: int = 1) -> None:
        self.x = np.zeros(3)
        self.applied = np.zeros(2)
        self.lag, self.noise = lag, noise
        self.rng = np.random.default_rng(seed)

    def apply(self, u: np.ndarray, dt: float) -> None:
        self.applied += (dt / self.lag) * (u - self.applied)
        self.x = exact_step(self.x, self.applied, dt)

    def measure(self) -> np.ndarray:
        return self.x + self.rng.normal(0.0, self.noise, 3)


robot = LaggyRobot()

# %%
# The loop
# --------
# A real loop would sleep until the next tick; the budget check shows where to look. The
# tracker's ``reached`` and ``at_rest`` say when the robot has arrived: within a tolerance of the
# reference's last point, and slower than 5 cm/s.
# The times printed here are measured while this page is built, on the machine that builds
# it, which may be busy: read them as this build's, and the side-by-side ratios of
# :doc:`/benchmarks/realtime` as the measurement.
log = []
t = 0.0
while t < ref.duration + 5.0:
    tick = time.perf_counter()
    state = robot.measure()
    u, record = tracker.step(state, t, obstacles)
    robot.apply(u, dt)
    log.append((t, *robot.x, *u, *robot.applied, record.step_time_s))
    if record.step_time_s > dt:
        print(f"t={t:.1f}: step took {record.step_time_s:.3f} s, over the {dt} s budget")
    t += dt
    if tracker.reached(state, tolerance=0.1) and tracker.at_rest(state, robot.applied):
        print(f"arrived at t = {t:.1f} s")
        break
log = np.array(log)
print("final position", np.round(robot.x[:2], 2), "goal", ref.states[-1, :2])
print(f"slowest step {1e3 * log[:, -1].max():.2f} ms of the {1e3 * dt:.0f} ms budget")

# %%
# What happened
# -------------
fig, (ax, ax_v) = plt.subplots(1, 2, figsize=(10, 4))
ax.plot(*ref.states[:, :2].T, "k--", lw=1, label="reference")
ax.plot(log[:, 1], log[:, 2], "r", label="robot")
ax.add_patch(plt.Circle((8.1, 3.0), 0.5, color="tab:blue", alpha=0.6))
ax.set_aspect("equal")
ax.legend()
ax_v.plot(log[:, 0], log[:, 4], label="commanded v")
ax_v.plot(log[:, 0], log[:, 6], label="applied v (lagged)")
ax_v.set_xlabel("t [s]")
ax_v.set_ylabel("v [m/s]")
ax_v.legend()
fig.tight_layout()
plt.show()
