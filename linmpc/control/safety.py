"""The safety filter on the input a controller returns: within the model's limits, and keeping
the hard stage-1 cuts of the step (:func:`safe_input`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from linmpc.models import Model

Array = NDArray[np.float64]

SAFE_TOLERANCE = 1e-4
"""Metres by which an input may break a stage-1 cut before it is replaced (solver round-off)."""


SAFE_STEPS = 12
"""Bisection steps for the share of the input that keeps the stage-1 cuts."""


def safe_input(
    model: Model, dt: float, hard: tuple[Array, Array], s: Array, u: Array, brake: Array
) -> Array:
    """``u``, or the blend of ``u`` and ``brake`` nearest ``u`` that keeps the hard stage-1 cuts
    ``hard``, found by bisection: a solver's tolerance, or the shifted plan served after a
    failed solve, must not take the robot nearer an obstacle. Braking itself keeps them (they
    were moved back to where it takes the robot).

    Parameters
    ----------
    model : Model
        The robot model (its step predicts where an input takes the robot).
    dt : float
        Seconds.
    hard : (normals (k, 2), offsets (k,))
        The cuts of :func:`first_stage_rows`.
    s : array (nx,)
        The measured state.
    u, brake : array (nu,)
        The input to check and the hardest braking input, both within the limits.
    """
    normals, offsets = hard

    def shortfall(v: Array) -> float:
        x1 = model.step(s, v, dt)[:2]
        return float((offsets - (normals[:, 0] * x1[0] + normals[:, 1] * x1[1])).max())

    def keeps(v: Array, tolerance: float) -> bool:
        return shortfall(v) <= tolerance

    if not len(offsets) or keeps(u, SAFE_TOLERANCE):
        return u
    if not keeps(brake, SAFE_TOLERANCE):
        # The leave rule (a robot overlapping an obstacle backs out) asks for a motion that
        # braking does not make: of the two, the one that comes nearer to the cuts. (Braking
        # always, a robot that started inside a surprise stayed there: on_robot_start.)
        return u if shortfall(u) <= shortfall(brake) else brake
    lo, hi = 0.0, 1.0  # the share of u: lo keeps the cuts, hi does not
    for _ in range(SAFE_STEPS):
        mid = 0.5 * (lo + hi)
        if keeps(brake + mid * (u - brake), 0.0):
            lo = mid
        else:
            hi = mid
    return np.asarray(brake + lo * (u - brake))
