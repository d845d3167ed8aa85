"""The safety filter on the input a receding-horizon controller returns (:class:`SafetyFilter`):
the plan's first input, or the previous plan shifted by a step when a solve fails, or braking
after too many failures in a row; always clipped to the model's limits, and kept to the step's
hard stage-1 cuts (:func:`safe_input`), so that no input takes the robot nearer an obstacle
than they allow, and a robot that cannot keep them moves away as far as its limits allow."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from linmpc.constraints.rows import Limits, escape_inputs, wall_cuts

if TYPE_CHECKING:
    from linmpc.models import Model

Array = NDArray[np.float64]
Plan = tuple[Array, Array]

FALLBACK_SHIFTED = "shifted"
"""The fallback that serves the previous plan shifted by one step."""
FALLBACK_BRAKE = "brake"
"""The fallback that stops the robot."""
SAFE_TOLERANCE = 1e-4
"""Metres by which an input may break a stage-1 cut before it is replaced (solver round-off)."""
SAFE_STEPS = 12
"""Bisection steps for the share of the input that keeps the stage-1 cuts."""


class SafetyFilter:
    """What a controller returns of a step: never NaN, never over its limits, never into a hard
    cut.

    Parameters
    ----------
    model : Model
        The robot model (its limits, its braking input and its step).
    dt : float
        The control step, seconds.
    v_max, w_max : float
        Speed (m/s) and turn-rate (rad/s) limits.
    max_fallbacks : int
        Failed solves in a row served from the shifted previous plan before braking.
    arena : ((xmin, ymin, xmax, ymax), radius), optional
        The arena the robot's centre keeps ``radius`` metres inside, whatever else the input
        must keep (:func:`~linmpc.constraints.rows.wall_cuts`).

    Attributes
    ----------
    failures : int
        Failed solves in a row.
    """

    def __init__(
        self,
        model: Model,
        dt: float,
        v_max: float,
        w_max: float,
        max_fallbacks: int,
        arena: tuple[tuple[float, float, float, float], float] | None = None,
    ) -> None:
        self.model, self.dt = model, dt
        self.max_fallbacks = max_fallbacks
        self.limits = Limits.of(model, dt, v_max, w_max)
        self.arena = arena
        self.failures = 0

    def reset(self) -> None:
        """Forget the failures."""
        self.failures = 0

    def fall_back(self, plan: Plan | None) -> tuple[Plan | None, str]:
        """The plan to serve after a failed solve and the fallback's name: the previous
        ``plan`` shifted by one step, or, without one or after more than ``max_fallbacks``
        failures in a row, ``plan`` itself and :data:`FALLBACK_BRAKE`.

        Parameters
        ----------
        plan : (states (N + 1, nx), inputs (N, nu)) or None
            The plan in use.
        """
        self.failures += 1
        if plan is None or self.failures > self.max_fallbacks:
            return plan, FALLBACK_BRAKE
        prev_s, prev_u = plan
        shifted = (
            np.vstack([prev_s[1:], prev_s[-1:]]),
            np.vstack([prev_u[1:], np.zeros((1, self.model.nu))]),
        )
        return shifted, FALLBACK_SHIFTED

    def control(self, s: Array, planned: Array | None, applied: Array, hard: Plan | None) -> Array:
        """The input to apply in state ``s``: ``planned`` (the plan's first input; None brakes)
        clipped to the limits (:meth:`Model.clip`), then, with ``hard`` cuts, the blend of it
        and the hardest braking input nearest it that keeps them (:func:`safe_input`), and
        last the same for the arena's walls alone (:attr:`arena`).

        Parameters
        ----------
        s : array (nx,)
            The measured state.
        planned : array (nu,) or None
            The plan's first input, or None to brake.
        applied : array (nu,)
            The input applied at the step before (for the rate limits).
        hard : (normals (k, 2), offsets (k,)) or None
            The step's hard stage-1 cuts ``n' p_1 >= b``, or None when the controller has none.
        """
        model, dt, limits = self.model, self.dt, self.limits
        u = limits.clip(s, model.brake(s, dt) if planned is None else planned, applied)
        if hard is None and self.arena is None:
            return u
        brake = limits.clip(s, model.brake(s, dt), applied)

        def escapes() -> list[Array]:
            return escape_inputs(s, limits, applied)

        if hard is not None:
            u = safe_input(model, dt, hard, s, u, brake, escapes)
        if self.arena is not None:  # last, and alone: the arena holds whatever else asks
            walls = wall_cuts(self.arena[0], s, self.arena[1], limits, applied)
            u = safe_input(model, dt, walls, s, u, brake, escapes)
        return u


def safe_input(
    model: Model,
    dt: float,
    hard: tuple[Array, Array],
    s: Array,
    u: Array,
    brake: Array,
    escapes: Callable[[], list[Array]] = list,
) -> Array:
    """``u``, or the blend of ``u`` and a safe input nearest ``u`` that keeps the hard stage-1
    cuts ``hard``, found by bisection: a solver's tolerance, or the shifted plan served after a
    failed solve, must not take the robot nearer an obstacle. The safe input is braking, which
    keeps a static obstacle's cuts (they were moved back to where it takes the robot); where
    braking does not (a moving disc that comes on, a robot that must back out), the one of the
    ``escapes`` that comes nearest to keeping them.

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
    escapes : callable
        Gives the inputs within the limits to escape by (:func:`escape_inputs`); called only
        where braking breaks a cut.
    """
    normals, offsets = hard

    def shortfall(v: Array) -> float:
        x1 = model.step(s, v, dt)[:2]
        return float((offsets - (normals[:, 0] * x1[0] + normals[:, 1] * x1[1])).max())

    def keeps(v: Array, tolerance: float) -> bool:
        return shortfall(v) <= tolerance

    if not len(offsets) or keeps(u, SAFE_TOLERANCE):
        return u
    safe = brake
    if not keeps(brake, SAFE_TOLERANCE):
        # A moving disc that comes on, or the leave rule (a robot overlapping an obstacle backs
        # out), asks for a motion that braking does not make. (Braking always, a robot that
        # started inside a surprise stayed there, and one that a disc walked into stood still.)
        options = [brake, *escapes()]
        safe = min(options, key=shortfall)
        if not keeps(safe, SAFE_TOLERANCE):
            # None keeps them (boxed in): the one that comes nearest of those that move
            # towards nothing the robot already breaks a cut of, so that a contact it cannot
            # avoid never finds it driving into what it touches.
            here = normals[:, 0] * s[0] + normals[:, 1] * s[1]
            broken = offsets - here > SAFE_TOLERANCE

            def away(v: Array) -> bool:
                step = model.step(s, v, dt)[:2] - s[:2]
                drift = normals[broken, 0] * step[0] + normals[broken, 1] * step[1]
                return bool((drift >= -SAFE_TOLERANCE).all())

            allowed = [v for v in (u, *options) if away(v)] or [brake]
            return min(allowed, key=shortfall)
    lo, hi = 0.0, 1.0  # the share of u: lo keeps the cuts, hi does not
    for _ in range(SAFE_STEPS):
        mid = 0.5 * (lo + hi)
        if keeps(safe + mid * (u - safe), 0.0):
            lo = mid
        else:
            hi = mid
    return np.asarray(safe + lo * (u - safe))
