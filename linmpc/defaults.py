"""Central defaults: the paper's limits and the tuned controller settings, in SI units.

Every default used by more than one module lives here, so a user can read (or patch) one place.
"""

from __future__ import annotations

import math

# The paper's robot and arena.
V_MAX = 2.0  # m/s
W_MAX = math.pi / 4  # rad/s
ROBOT_RADIUS = 0.5  # m
MASS = 2.0  # kg
ARENA_WIDTH = 50.0  # m
ARENA_HEIGHT = 50.0  # m
# The acceleration-limited differential drive (model "diffdrive").
WHEEL_BASE = 0.8  # m between the wheels
WHEEL_SPEED_MAX = 2.0  # m/s at either wheel's rim
ACCEL_MAX = 1.0  # m/s^2
ANGULAR_ACCEL_MAX = 2.0  # rad/s^2
GRID_RESOLUTION = 0.25  # m per planner cell
GOAL_TOLERANCE = 0.5  # m

# MPC.
HORIZON = 20  # steps
DT = 0.1  # s
ENERGY_WEIGHT = 0.1  # weight on v^2, the paper's kinetic energy with m = 2 kg
STATE_WEIGHTS = (10.0, 10.0, 1.0)  # Q on (x, y, theta)
INPUT_WEIGHTS = (1.0, 1.0)  # R on (v - v_ref, w - w_ref)
RATE_WEIGHTS = (1.0, 1.0)  # S on the change of (v, w) between stages
TERMINAL_FACTOR = 5.0  # P = TERMINAL_FACTOR * Q
OBSTACLE_SLOTS = 4  # obstacle rows per stage (the nearest obstacles fill them)
OBSTACLE_MARGIN = 0.03  # m, added to r_robot + r_obstacle in the cuts
PREDICTION_GROWTH = 0.1  # m per s of lead time a moving obstacle's predicted disc grows by
PREDICTION_GROWTH_MAX = 0.3  # m, the most it grows by
SLACK_L1 = 0.0  # exact (L1) penalty weight on each obstacle slack; 0: quadratic penalty only
SLACK_L2 = 3e4  # quadratic penalty weight on each obstacle slack, per m^2
FIRST_STAGE_WEIGHT = 10.0  # factor on the slack penalties at stage 1, halving down to 1
LINEARIZE = "previous"  # "previous" (shifted previous plan) or "reference"
JACOBIAN_MIN_SPEED = 0.5  # m/s, floor on |v| inside the Jacobians when moving
MAX_FALLBACKS = 5  # failed solves in a row before braking to a stop
SOLVER = "osqp"
CONTROLLERS = f"ltv:{SOLVER},nmpc:ipopt"  # what linmpc bench compares unless told
MODEL = "unicycle"
REFERENCE = "time"  # "progress" (the reference waits for the robot) or "time" (by the clock)
CONTOUR_WEIGHT = 10.0  # on the error sideways of the path, per m^2 (reference "progress")
LAG_WEIGHT = 10.0  # on the error along the path, per m^2 (reference "progress")
PROGRESS_WEIGHT = 1.0  # on the path speed's shortfall from the cruise speed, per (m/s)^2

# Reference.
REFERENCE_SPEED = 1.0  # m/s cruise speed
REFERENCE_TURN_RATE = 0.6  # rad/s, below W_MAX to leave room for corrections
REFERENCE_SPEED_SHARE = 0.9  # of v_max: the most a reference asks, room left to correct
REFERENCE_TURN_SHARE = 0.8  # of w_max, likewise
REFERENCE_ACCEL = 0.5  # m/s^2
MAX_CORNER_DEVIATION = 0.2  # m between a rounded corner and its vertex

# Simulation.
MAX_TIME = 120.0  # s
COLLISION_SUBSTEPS = 10  # plant samples per control step for collision checks
REST_SPEED = 0.05  # m/s; below this, at the goal, the robot counts as at rest

COSTMAP_DECAY = 2.0
"""Decay rate of the planner's inflation costmap, 1/m (a factor e per half metre)."""

GOAL_REAPPROACH = 0.1
"""Distance in metres from the reference's end beyond which a settled robot re-approaches it."""
SETTLE_TIME = 2.0
"""Seconds the reference rests at its end before the controller judges whether to re-approach."""

# Navigation (replanning, sensing).
REPLAN = "off"  # "off" | "blocked" | "always"
STALL_TIME = 3.0  # s without progress along the path (while the reference moves on) = blocked
STALL_DISTANCE = 0.2  # m of progress along the path that counts as moving on
STALL_LAG = 1.0  # m the reference must be ahead of the robot for a stall to count
REPLAN_INTERVAL = 1.0  # s, the least time between two replans
REPLAN_DELAY = 0.5  # s a replan beside the loop is taken to need, in a simulation
MAX_STALLED_REPLANS = 3  # replans for a stall, with no progress between them, before "stalled"

# Bounds on sizes that cost memory or time (see docs/scenario-format.md, "Limits").
MAX_HORIZON = 1000
MAX_INPUT_DELAY = 1.0  # s: a drive's delay the tracker predicts across (a second is 10 steps)
"""Largest horizon N: the QP grows linearly with N, and at N = 1000 a step takes tens of ms
(docs/benchmarks/tuning.md)."""
MAX_COORDINATE = 1e6
"""Metres: the largest coordinate or size of an obstacle (a 1e308 vertex overflowed)."""
MAX_POLYGON_VERTICES = 1000
"""Vertices of one convex polygon (each is a column of every distance it enters)."""
MAX_OBSTACLE_SLOTS = 256
"""Cut rows a stage may have (each is a row and a slack of every stage of the QP)."""
MAX_STEPS = 200_000
"""Control steps a run may take, ``sim.max_time / mpc.dt`` (each keeps its record and ten
plant samples)."""
MAX_SUBSTEPS = 1000
"""Plant samples per control step a run's collision check may take (each is a state of every
step, kept for the clearances)."""
MAX_REFERENCE_SAMPLES = 1_000_000
"""Samples of a reference, its duration over ``dt`` (each is a state and an input)."""


MAX_SWEEP_RUNS = 100_000
"""Runs a sweep may name (scenarios x controllers x horizons x settings, generated scenarios
among them): each is a row of the table and a task kept in memory."""

MAX_FIGURE_DPI = 600
"""Dots per inch of a figure or an animation frame: a figure of 11 inches at 600 dpi is 6600
pixels across (at 100 000 dpi drawing ran out of memory)."""

MAX_ANIMATION_WIDTH = 3840
"""Pixels across an animation frame: a 4K frame."""

MAX_STEP_OBSTACLES = 10_000
"""Obstacles one tracker step takes (discs, boxes and polygons together): each is ranked by
its distance at every stage before the nearest fill the slots."""
