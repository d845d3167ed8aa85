"""The unicycle, the paper's model: state ``(x, y, theta)``, input ``(v, w)``.

Speeds are inputs, so the robot can change them at once; optional limits on how fast they change
(``accel_max``, ``angular_accel_max``) become hard rows of the QP, ``|v_k - v_{k-1}| <=
accel_max dt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.errors import ConfigError
from linmpc.models.base import Model
from linmpc.models.weights import CostWeights, QPWeights

Array = NDArray[np.float64]


def euler_step(state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
    """One explicit Euler step of the unicycle, as in the paper.

    Raises
    ------
    ConfigError
        Inputs that are not finite numbers of these shapes (broadcast against each other).

    Parameters
    ----------
    state : array (..., 3)
        (x, y, theta) in m, m, rad.
    control : array (..., 2)
        (v, w) in m/s, rad/s.
    dt : float or array (...)
        Step in seconds.

    Returns
    -------
    ndarray (..., 3)
        The next state.
    """
    return _euler(*_motion(state, control, dt))


def _euler(s: Array, u: Array, dt: ArrayLike) -> Array:
    """:func:`euler_step` on arrays already checked (the models' own predictions)."""
    if s.shape == (3,) and u.shape == (2,) and np.ndim(dt) == 0:
        # One state, as every control step predicts it: the same operations on floats, with
        # the C library's cos and sin (numpy's, element by element), without some ten array
        # calls.
        h, angle, speed = float(np.asarray(dt)), float(s[2]), float(u[0])
        return np.array(
            [
                s[0] + h * (speed * math.cos(angle)),
                s[1] + h * (speed * math.sin(angle)),
                s[2] + h * float(u[1]),
            ]
        )
    th = s[..., 2]
    v, w = u[..., 0], u[..., 1]
    step = np.asarray(dt, dtype=float)[..., None]
    return np.asarray(s + step * np.stack([v * np.cos(th), v * np.sin(th), w], axis=-1))


def exact_step(state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
    """The exact unicycle motion under constant (v, w) for ``dt`` seconds.

    The robot moves on a circular arc of radius v / w (a straight line when w = 0).

    Raises
    ------
    ConfigError
        Inputs that are not finite numbers of these shapes (broadcast against each other).

    Parameters
    ----------
    state : array (..., 3)
        (x, y, theta) in m, m, rad.
    control : array (..., 2)
        (v, w) in m/s, rad/s.
    dt : float or array (...)
        Duration in seconds.

    Returns
    -------
    ndarray (..., 3)
        The state after ``dt``.
    """
    return _exact(*_motion(state, control, dt))


def _exact(s: Array, u: Array, dt: ArrayLike) -> Array:
    """:func:`exact_step` on arrays already checked (the plant of the closed loop)."""
    th = s[..., 2]
    v, w = u[..., 0], u[..., 1]
    dt = np.asarray(dt, dtype=float)
    dth = w * dt
    half = 0.5 * dth
    # sin(half)/half -> 1 as w -> 0; np.sinc(x) = sin(pi x)/(pi x) keeps this exact near 0.
    chord = v * dt * np.sinc(half / np.pi)
    mid = th + half
    return np.asarray(s + np.stack([chord * np.cos(mid), chord * np.sin(mid), dth], axis=-1))


def _motion(state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> tuple[Array, Array, Array]:
    """The state, control and step of a motion as float arrays, refused unless finite
    numbers with a last axis of 3 and 2 that broadcast against each other and ``dt``."""
    try:
        s, u = np.asarray(state, dtype=float), np.asarray(control, dtype=float)
        h = np.asarray(dt, dtype=float)
        np.broadcast_shapes(s.shape[:-1], u.shape[:-1], h.shape)
    except (TypeError, ValueError):
        raise ConfigError(
            f"a unicycle motion takes numbers: state (..., 3), control (..., 2) and dt that "
            f"broadcast together; got {state!r}, {control!r}, {dt!r}"
        ) from None
    if s.shape[-1:] != (3,) or u.shape[-1:] != (2,):
        raise ConfigError(
            f"state must be (..., 3) (x, y, theta) and control (..., 2) (v, w); got shapes "
            f"{s.shape} and {u.shape}"
        )
    if not (np.isfinite(s).all() and np.isfinite(u).all() and np.isfinite(h).all()):
        raise ConfigError("state, control and dt must be finite")
    return s, u, h


def linearise_loop(
    states: Array, inputs: Array, dt: float, min_speed: Array, A: Array, B: Array, c: Array
) -> None:
    """:meth:`Unicycle.linearise` as a loop over the stages, for numba
    (:attr:`~linmpc.models.Model.linearise_loop`); the same operations in the same order.

    Parameters
    ----------
    states, inputs, dt, min_speed, A, B, c
        As for :meth:`Unicycle.linearise`.
    """
    for k in range(states.shape[0]):
        th, v, floor = states[k, 2], inputs[k, 0], min_speed[k]
        vj = math.copysign(floor, v) if abs(v) < floor else v
        cos, sin = math.cos(th), math.sin(th)
        a02 = -dt * vj * sin
        a12 = dt * vj * cos
        A[k, 1] = a02
        A[k, 3] = a12
        B[k, 0] = dt * cos
        B[k, 1] = dt * sin
        c[k, 0] = -a02 * th
        c[k, 1] = -a12 * th
        c[k, 2] = 0.0


@dataclass(frozen=True)
class Unicycle(Model):
    """The paper's unicycle; the default model.

    Parameters
    ----------
    accel_max : float or None
        Largest change of v per second, m/s^2, a hard limit ``|v_k - v_{k-1}| <= accel_max dt``
        on the inputs (None: no limit).
    angular_accel_max : float or None
        The same for w, rad/s^2.
    """

    accel_max: float | None = None
    angular_accel_max: float | None = None

    name = "unicycle"
    state_names = ("x", "y", "theta")
    input_names = ("v", "w")
    # A = I plus the heading column; B has the heading's direction and dt.
    a_pattern = ((0, 0), (0, 2), (1, 1), (1, 2), (2, 2))
    b_pattern = ((0, 0), (1, 0), (2, 1))
    linearise_loop = linearise_loop

    def __post_init__(self) -> None:
        self._check_positive("accel_max", "angular_accel_max", optional=True)

    def step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """Explicit Euler (:func:`euler_step`).

        Parameters
        ----------
        state : array (..., 3)
            (x, y, theta).
        control : array (..., 2)
            (v, w).
        dt : float or array (...)
            Step in seconds.
        """
        return _euler(np.asarray(state, dtype=float), np.asarray(control, dtype=float), dt)

    def plant_step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """The exact arc (:func:`exact_step`).

        Parameters
        ----------
        state : array (..., 3)
            (x, y, theta).
        control : array (..., 2)
            (v, w).
        dt : float or array (...)
            Duration in seconds.
        """
        return _exact(np.asarray(state, dtype=float), np.asarray(control, dtype=float), dt)

    def casadi_step(self, ca: Any, x: Any, u: Any, dt: float) -> Any:
        """Euler as a CasADi expression.

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, u : casadi.SX
            State (3,) and input (2,).
        dt : float
            Step in seconds.
        """
        return x + dt * ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])

    def jacobian_constants(self, dt: float) -> tuple[Array, Array]:
        """The ones of A's diagonal and B's dt (see :meth:`Model.jacobian_constants`).

        Parameters
        ----------
        dt : float
            Step in seconds.
        """
        return np.array([1.0, 0.0, 1.0, 0.0, 1.0]), np.array([0.0, 0.0, dt])

    def linearise(
        self,
        states: Array,
        inputs: Array,
        dt: float,
        min_speed: Array,
        A: Array,
        B: Array,
        c: Array,
    ) -> None:
        """The heading column of A, B's direction and c (see :meth:`Model.linearise`).

        Parameters
        ----------
        states : array (N, 3)
            Linearisation states.
        inputs : array (N, 2)
            Linearisation inputs.
        dt : float
            Step in seconds.
        min_speed : array (N,)
            Floor on ``|v|`` in m/s.
        A, B, c : array
            Filled in place.
        """
        th = states[:, 2]
        v = inputs[:, 0]
        vj = np.where(np.abs(v) < min_speed, np.copysign(min_speed, v), v)
        cos, sin = np.cos(th), np.sin(th)
        a02 = -dt * vj * sin
        a12 = dt * vj * cos
        A[:, 1] = a02
        A[:, 3] = a12
        B[:, 0] = dt * cos
        B[:, 1] = dt * sin
        c[:, 0] = -a02 * th
        c[:, 1] = -a12 * th
        c[:, 2] = 0.0

    def input_bounds(self, v_max: float, w_max: float) -> Array:
        """``(v_max, w_max)``.

        Parameters
        ----------
        v_max, w_max : float
            Speed (m/s) and turn-rate (rad/s) limits.
        """
        return np.array([v_max, w_max])

    def rate_bounds(self, dt: float) -> Array | None:
        """``(accel_max dt, angular_accel_max dt)``, inf for a missing one; None if neither.

        Parameters
        ----------
        dt : float
            Step in seconds.
        """
        if self.accel_max is None and self.angular_accel_max is None:
            return None
        limits = [np.inf if a is None else a * dt for a in (self.accel_max, self.angular_accel_max)]
        return np.array(limits)

    def clip(
        self, state: Array, u: Array, u_prev: Array, dt: float, v_max: float, w_max: float
    ) -> Array:
        """``u`` within the speed and turn-rate limits (and the rate limits, if any); a
        non-finite component is 0.

        Parameters
        ----------
        state : array (3,)
            Unused.
        u : array (2,)
            The (v, w) the controller chose.
        u_prev : array (2,)
            The input applied at the step before.
        dt : float
            Step in seconds.
        v_max, w_max : float
            Speed and turn-rate limits.
        """
        if self.accel_max is not None or self.angular_accel_max is not None:
            return super().clip(state, u, u_prev, dt, v_max, w_max)
        # Plain floats: this runs at every step of every run.
        v, w = float(u[0]), float(u[1])
        v = min(max(v, -v_max), v_max) if math.isfinite(v) else 0.0
        w = min(max(w, -w_max), w_max) if math.isfinite(w) else 0.0
        return np.array([v, w])

    def velocities(self, states: Array, inputs: Array) -> Array:
        """The inputs themselves.

        Parameters
        ----------
        states : array (..., 3)
            Unused.
        inputs : array (..., 2)
            (v, w).
        """
        return np.asarray(inputs)

    def lift(self, poses: Array, velocities: Array, dt: float) -> tuple[Array, Array]:
        """The pose reference as it is.

        Parameters
        ----------
        poses : array (N + 1, 3)
            Reference poses.
        velocities : array (N, 2)
            Reference (v, w).
        dt : float
            Unused.
        """
        return poses, velocities

    def weights(self, cost: CostWeights) -> QPWeights:
        """Q on the pose, R on (v, w), S on their change, the energy weight on v^2.

        Parameters
        ----------
        cost : CostWeights
            The cost weights of the settings.
        """
        q = np.asarray(cost.state_weights, dtype=float)
        return QPWeights(
            state=q,
            terminal=q * cost.terminal_factor,
            input=np.asarray(cost.input_weights, dtype=float),
            rate=np.asarray(cost.rate_weights, dtype=float),
            energy_state=np.zeros(3),
            energy_input=np.array([cost.energy_weight, 0.0]),
            slack_l1=float(cost.slack_l1),
            slack_l2=float(cost.slack_l2),
            first_stage=max(1.0, float(cost.first_stage_weight)),
        )
