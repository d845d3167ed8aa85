"""
Writing and registering your own solver
=======================================

A solver is a name that maps to a backend factory. The quickest plugin is a plain function;
the durable one is a package with an entry point, which linmpc finds by itself. The step times
drawn below are measured while this page is built, on the machine that builds it, which may be
busy; :doc:`/benchmarks/solvers` compares the solvers side by side.
"""

# %%
# Step 1: a function
# ------------------
# ``solve(P, q, A, l, u, x0)`` gets the step's QP, ``min 1/2 x'Px + q'x s.t. l <= Ax <= u``, as
# scipy CSC matrices and returns x (or None). Here it calls OSQP's one-shot interface, set up
# from scratch at every step, to show the price of not keeping a workspace.
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib.pyplot as plt
import numpy as np
import osqp

import linmpc
from linmpc.solvers import available_solvers, from_function, register


def osqp_from_scratch(P, q, A, l, u, x0):
    model = osqp.OSQP()
    model.setup(P, q, A, l, u, verbose=False, eps_abs=1e-5, eps_rel=1e-5, polishing=True)
    if x0 is not None:
        model.warm_start(x=x0)
    res = model.solve(raise_error=False)
    return res.x if res.info.status_val in (1, 2) else None  # solved, or solved inaccurately


register("osqp-from-scratch", from_function(osqp_from_scratch), overwrite=True)

# %%
# Step 2: use it by name
# ----------------------
# Whatever the function returns is screened like any backend's result: an exception, a NaN or a
# wrong shape becomes the "failed" status and the tracker falls back to its previous plan.
planned = linmpc.plan(linmpc.load_scenario("uturn"))
times = {}
for name in ("osqp-from-scratch", "osqp"):
    sim = linmpc.simulate(planned, linmpc.make_tracker(planned, solver=name, horizon=20))
    r = sim.result()
    times[name] = [rec.step_time_s * 1e3 for rec in sim.records]
    print(f"{name:18s} reached={r['reached_goal']} energy={r['energy']:.1f}")

fig, ax = plt.subplots(figsize=(7, 3.5))
for name, ts in times.items():
    ax.plot(np.sort(ts), np.linspace(0, 1, len(ts)), label=name)
ax.set_xscale("log")
ax.set_xlabel("step time [ms]")
ax.set_ylabel("fraction of steps")
ax.set_title("The native backend keeps its workspace; the function rebuilds it")
ax.legend()
plt.show()

# %%
# Step 3: an entry point
# ----------------------
# To ship the solver as a package, expose a factory ``factory(P, A, **options) -> QPBackend``
# in the entry-point group ``linmpc.solvers``: a ``QPBackend`` subclass is one (its
# ``_solve(problem)`` gets a :class:`linmpc.solvers.problem.Problem`), and so is what
# ``from_function(fn)`` returns:
#
# .. code-block:: toml
#
#     # pyproject.toml of your package
#     [project.entry-points."linmpc.solvers"]
#     mysolver = "mypackage.linmpc_plugin:MySolverBackend"
#
# After ``pip install``, ``solver="mysolver"`` works everywhere, the command line included
# (``linmpc run s.toml --solver mysolver``). The tests of linmpc install such a package,
# ``tests/plugin``; when it is installed its name shows up here:
print("testplugin" in available_solvers())
