"""
Watching the MPC: the predicted horizon, its cuts, and an animation
===================================================================

A trajectory shows where the robot went; the MPC's own view shows why. At every step the tracker
predicts its next ``N`` stages, and each obstacle within reach becomes a cut: a half-plane tangent
to the obstacle grown by the robot's radius and a margin (see :doc:`/concepts/qp`).
:func:`linmpc.viz.plots.horizon_figure` draws the prediction and its cuts at the steps where the
robot came nearest an obstacle, and :func:`linmpc.viz.animation.animation` plays the whole run: the
robot's footprint and heading, its trace, the reference point, the predicted horizon with its cuts,
and the disc crossing the path as it moves. ``linmpc run SCENARIO --animate run.gif`` writes the
same animation to a file."""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt

import linmpc
from linmpc.viz.animation import animation
from linmpc.viz.plots import horizon_figure

run = linmpc.simulate(linmpc.plan(linmpc.load_scenario("crossing")))
print(run.summary())

# %%
# Near the crossing disc the predicted stages (blue) lie along the cut (magenta): the cut is
# what bends the plan round the disc, at each stage against the disc's position at that
# stage's time.
fig = horizon_figure(run)
plt.show()

# %%
# The animation, one frame every half second of the run, 640 pixels wide. ``follow=4.0``
# would show an 8 m square that follows the robot; by default the view follows it only where
# the whole map would draw it under 20 pixels across (``--animate-follow`` on the command
# line).
fig, anim = animation(run, stride=5, width=640, dpi=64)
plt.show()
