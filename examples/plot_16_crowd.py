"""
Among people: a robot in a crowd
================================

People cross a robot's way, come at it, overtake it from behind faster than it can drive, and
stand in its way. :func:`linmpc.generate.random_crowd` makes such a crowd, seeded so that a run
can be repeated: a straight 34 m walk through 4 to 16 moving discs the planner does not know.
The tracker predicts each person at constant velocity, grows the prediction with its lead time
(``prediction_growth``), and passes each one in its own frame, on the edge of its velocity
obstacle: in front of it, behind it, or stepping aside (see :doc:`/concepts/people`). A contact
the robot cannot avoid (boxed in, hit from behind) finds it at rest or moving away; the result
counts those apart from the ones at fault (``collisions_at_fault``)."""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt
import numpy as np

import linmpc
from linmpc.scenarios.files import parse_scenario
from linmpc.sim.metrics import result
from linmpc.viz.animation import animation

crowd = linmpc.generate.random_crowd(np.random.default_rng([0, 1]))
scenario = parse_scenario(crowd, source="crowd [0, 1]")
print(f"{len(scenario.surprises)} people, the robot's top speed {scenario.v_max} m/s")
for person in scenario.surprises:
    speed = float(np.hypot(*person.velocity))
    print(f"  radius {person.radius:.2f} m at {speed:.2f} m/s")

# %%
# The walk with its people, and the same walk alone. This walk has no contact, but the summary
# warns that it chatters: squeezed between a person it passes and one closing from the side at
# 28 s, the plan's turn rate flips from one bound to the other at every step.
# :doc:`/benchmarks/people` counts such runs beside the collisions; it is a known limit of the
# tracker among people, not of this example.
planned = linmpc.plan(scenario)
run = linmpc.simulate(planned)
print(run.summary())
alone = linmpc.simulate(linmpc.plan(parse_scenario({**crowd, "surprises": []})))
res = result(run)
print(
    f"collisions {res['collisions']} ({res['collisions_at_fault']} at fault), least clearance "
    f"{res['min_clearance_m']:.3f} m, time {run.time_to_goal_s:.1f} s against "
    f"{alone.time_to_goal_s:.1f} s alone, most sign changes of w in a second "
    f"{res['w_sign_changes_max']}"
)

# %%
# The robot's speed through the crowd: it slows to let people by and speeds up to pass in
# front of them, and it steps aside for the ones from behind.
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(run.times[:-1], run.velocities[:, 0], label="with the crowd")
ax.plot(alone.times[:-1], alone.velocities[:, 0], "--", label="alone")
ax.set_xlabel("t (s)")
ax.set_ylabel("v (m/s)")
ax.legend()
plt.show()

# %%
# The whole walk, one frame a second: the people move, and the predicted horizon bends round
# each one where it will be.
fig, anim = animation(run, stride=10, width=640, dpi=64)
plt.show()
