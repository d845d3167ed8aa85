"""
Tuning Q, R and the energy weight
=================================

The tracker's cost weighs three things per stage: the tracking error (Q, on x, y and heading),
the inputs against the reference inputs (R), and the kinetic energy, a weight on v squared. This
tutorial sweeps the energy weight and the input weight on one scenario and plots tracking error
against energy: the trade-off the paper is about.
"""

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt

import linmpc

planned = linmpc.plan(linmpc.load_scenario("uturn"))


def evaluate(**weights: object) -> dict:
    sim = linmpc.simulate(planned, linmpc.make_tracker(planned, horizon=15, **weights))
    return sim.result()


# %%
# Sweep the energy weight
# -----------------------
# A heavier energy weight slows the robot below the reference speed: less energy, more lag
# behind the reference, so a larger tracking error (and a later arrival).
energy_weights = [0.0, 0.1, 0.5, 2.0, 8.0]
sweep = [evaluate(energy_weight=w) for w in energy_weights]
for w, r in zip(energy_weights, sweep, strict=True):
    print(
        f"energy_weight={w:4}: energy {r['energy']:6.1f}, RMSE {r['tracking_rmse_m']:.3f} m, "
        f"reached {r['reached_goal']} at {r['time_to_goal_s']:.1f} s"
    )

# %%
# And the input weight R
# ----------------------
input_scales = [0.2, 1.0, 5.0]
r_sweep = [evaluate(input_weights=(0.1 * s, 0.1 * s)) for s in input_scales]

# %%
# The trade-off
# -------------
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(
    [r["energy"] for r in sweep], [r["tracking_rmse_m"] for r in sweep], "o-", label="energy weight"
)
for w, r in zip(energy_weights, sweep, strict=True):
    ax.annotate(
        f"{w}", (r["energy"], r["tracking_rmse_m"]), textcoords="offset points", xytext=(4, 4)
    )
ax.plot(
    [r["energy"] for r in r_sweep],
    [r["tracking_rmse_m"] for r in r_sweep],
    "s--",
    label="input weight R (x 0.2, 1, 5)",
)
ax.set_xlabel("energy, sum of v^2 dt x mass / 2")
ax.set_ylabel("tracking RMSE [m]")
ax.legend()
plt.show()
