"""An acceleration-limited differential drive: state ``(x, y, theta, v, w)``, input ``(a, alpha)``.

The speeds are states, so the robot cannot change them at once: the inputs are the linear and
angular accelerations, bounded by ``accel_max`` and ``angular_accel_max``. The discrete step is
exact for the speeds and the heading under constant accelerations, and moves the position at the
step's mid-point speed and heading (second-order accurate): plain Euler would misplace the robot
by ``a dt^2 / 2`` per step, enough to graze an obstacle the MPC thinks it clears. Each wheel's
rim speed ``v -+ w b / 2`` is bounded by ``wheel_speed_max``, on top of ``|v| <= v_max`` and
``|w| <= w_max``: at full speed the robot cannot turn as fast as at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.errors import ConfigError
from linmpc.models.base import Model
from linmpc.models.weights import CostWeights, QPWeights

Array = NDArray[np.float64]


def wheel_speeds(
    v: ArrayLike, w: ArrayLike, track_width: float, wheel_radius: float
) -> tuple[Array, Array]:
    """The wheels' angular speeds (left, right), rad/s, of a differential drive moving at
    forward speed ``v`` (m/s) and turn rate ``w`` (rad/s, counter-clockwise positive): each
    rim moves at ``v -+ w b / 2``.

    Parameters
    ----------
    v, w : float or array
        Forward speed in m/s and turn rate in rad/s.
    track_width : float
        Distance b between the wheels' contact points, metres (> 0).
    wheel_radius : float
        Wheel radius, metres (> 0).

    Returns
    -------
    left, right : float or ndarray
        rad/s; a robot at 1 m/s on 0.1 m wheels turns both at 10 rad/s.

    Raises
    ------
    ConfigError
        A speed that is not a finite number, a size that is not a positive length, or a
        result beyond the floating-point range.
    """
    b, r = _positive("track_width", track_width), _positive("wheel_radius", wheel_radius)
    v, w = _pair(_speeds("v", v, "m/s"), _speeds("w", w, "rad/s"), "v and w")
    with np.errstate(over="ignore"):
        return _in_range((v - 0.5 * b * w) / r, (v + 0.5 * b * w) / r)


def body_velocity(
    left: ArrayLike, right: ArrayLike, track_width: float, wheel_radius: float
) -> tuple[Array, Array]:
    """The forward speed v (m/s) and turn rate w (rad/s) of a differential drive whose wheels
    turn at ``left`` and ``right`` rad/s: the inverse of :func:`wheel_speeds`.

    Parameters
    ----------
    left, right : float or array
        The wheels' angular speeds, rad/s.
    track_width : float
        Distance b between the wheels' contact points, metres (> 0).
    wheel_radius : float
        Wheel radius, metres (> 0).

    Raises
    ------
    ConfigError
        A speed that is not a finite number, a size that is not a positive length, or a
        result beyond the floating-point range.
    """
    b, r = _positive("track_width", track_width), _positive("wheel_radius", wheel_radius)
    left, right = _pair(
        _speeds("left", left, "rad/s"), _speeds("right", right, "rad/s"), "left and right"
    )
    with np.errstate(over="ignore"):
        rim_l, rim_r = left * r, right * r
        return _in_range(0.5 * (rim_l + rim_r), (rim_r - rim_l) / b)


def _speeds(name: str, value: ArrayLike, unit: str) -> Array:
    """``value`` as a float array, refused unless every entry is a finite number."""
    try:
        speeds = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be numbers ({unit}), got {value!r}") from None
    if not np.isfinite(speeds).all():
        raise ConfigError(f"{name} must be finite ({unit}), got {value!r}")
    return speeds


def _pair(first: Array, second: Array, names: str) -> tuple[Array, Array]:
    """The two speeds broadcast against each other, or a ConfigError naming them."""
    try:
        a, b = np.broadcast_arrays(first, second)
    except ValueError:
        raise ConfigError(
            f"{names} must have shapes that broadcast together, got {first.shape} and "
            f"{second.shape}"
        ) from None
    return a, b


def _in_range(first: Array, second: Array) -> tuple[Array, Array]:
    """The pair, refused when the sizes made a speed overflow to infinity."""
    if not (np.isfinite(first).all() and np.isfinite(second).all()):
        raise ConfigError("speeds beyond the floating-point range: check the sizes and speeds")
    return first, second


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number of metres, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{name} must be metres > 0, got {value!r}")
    return v


# 8-point Gauss-Legendre rule on [0, 1]: the plant's position integral over one control step.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_GL_NODES = 0.5 * (_GL_NODES + 1.0)
_GL_WEIGHTS = 0.5 * _GL_WEIGHTS


def linearise_loop(
    states: Array, inputs: Array, dt: float, min_speed: Array, A: Array, B: Array, c: Array
) -> None:
    """:meth:`DiffDrive.linearise` as a loop over the stages, for numba
    (:attr:`~linmpc.models.Model.linearise_loop`); the same operations in the same order.

    Parameters
    ----------
    states, inputs, dt, min_speed, A, B, c
        As for :meth:`DiffDrive.linearise`.
    """
    half, sq_half, sq_eighth = 0.5 * dt, 0.5 * dt**2, 0.125 * dt**2
    for k in range(states.shape[0]):
        vm = states[k, 3] + half * inputs[k, 0]
        thm = states[k, 2] + half * states[k, 4] + sq_eighth * inputs[k, 1]
        floor = min_speed[k]
        vj = math.copysign(floor, vm) if abs(vm) < floor else vm
        cos, sin = math.cos(thm), math.sin(thm)
        dx_dth = -dt * vj * sin
        dy_dth = dt * vj * cos
        A[k, 1], A[k, 3] = dx_dth, half * dx_dth
        A[k, 5], A[k, 7] = dy_dth, half * dy_dth
        A[k, 2], A[k, 6] = dt * cos, dt * sin
        B[k, 0], B[k, 1] = sq_half * cos, sq_eighth * dx_dth
        B[k, 2], B[k, 3] = sq_half * sin, sq_eighth * dy_dth
        c[k, 0] = -dx_dth * thm
        c[k, 1] = -dy_dth * thm
        for i in range(2, c.shape[1]):
            c[k, i] = 0.0


@dataclass(frozen=True)
class DiffDrive(Model):
    """A differential-drive robot with acceleration and wheel-speed limits.

    Parameters
    ----------
    wheel_base : float
        Distance between the wheels, m.
    wheel_speed_max : float
        Largest rim speed of either wheel, m/s.
    accel_max : float
        Largest ``|a|``, m/s^2.
    angular_accel_max : float
        Largest ``|alpha|``, rad/s^2.
    """

    wheel_base: float = defaults.WHEEL_BASE
    wheel_speed_max: float = defaults.WHEEL_SPEED_MAX
    accel_max: float = defaults.ACCEL_MAX
    angular_accel_max: float = defaults.ANGULAR_ACCEL_MAX

    name = "diffdrive"
    state_names = ("x", "y", "theta", "v", "w")
    input_names = ("a", "alpha")
    a_pattern = (
        (0, 0), (0, 2), (0, 3), (0, 4),
        (1, 1), (1, 2), (1, 3), (1, 4),
        (2, 2), (2, 4),
        (3, 3),
        (4, 4),
    )  # fmt: skip
    b_pattern = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 1), (3, 0), (4, 1))
    linearise_loop = linearise_loop

    def __post_init__(self) -> None:
        self._check_positive("wheel_base", "wheel_speed_max", "accel_max", "angular_accel_max")

    def step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """The mid-point step: speeds and heading exact, the position at the mid-point speed
        ``v + a dt/2`` and heading ``theta + w dt/2 + alpha dt^2/8``.

        Parameters
        ----------
        state : array (..., 5)
            (x, y, theta, v, w).
        control : array (..., 2)
            (a, alpha).
        dt : float or array (...)
            Step in seconds.
        """
        s = np.asarray(state, dtype=float)
        u = np.asarray(control, dtype=float)
        h = np.asarray(dt, dtype=float)
        th, v, w, a, al = s[..., 2], s[..., 3], s[..., 4], u[..., 0], u[..., 1]
        vm = v + 0.5 * a * h
        thm = th + 0.5 * w * h + 0.125 * al * h**2
        return np.stack(
            [
                s[..., 0] + h * vm * np.cos(thm),
                s[..., 1] + h * vm * np.sin(thm),
                th + w * h + 0.5 * al * h**2,
                v + a * h,
                w + al * h,
            ],
            axis=-1,
        )

    def plant_step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """Constant accelerations: v, w and theta in closed form, the position by an 8-point
        Gauss-Legendre rule (error far below a micrometre over a control step).

        Parameters
        ----------
        state : array (..., 5)
            (x, y, theta, v, w).
        control : array (..., 2)
            (a, alpha).
        dt : float or array (...)
            Duration in seconds.
        """
        s = np.asarray(state, dtype=float)
        u = np.asarray(control, dtype=float)
        T = np.asarray(dt, dtype=float)[..., None]
        th, v, w = s[..., 2:3], s[..., 3:4], s[..., 4:5]
        a, al = u[..., 0:1], u[..., 1:2]
        t = T * _GL_NODES  # (..., 8)
        speed = v + a * t
        heading = th + w * t + 0.5 * al * t**2
        x = s[..., 0] + (T * _GL_WEIGHTS * speed * np.cos(heading)).sum(axis=-1)
        y = s[..., 1] + (T * _GL_WEIGHTS * speed * np.sin(heading)).sum(axis=-1)
        T1 = T[..., 0]
        return np.stack(
            [
                x,
                y,
                s[..., 2] + s[..., 4] * T1 + 0.5 * u[..., 1] * T1**2,
                s[..., 3] + u[..., 0] * T1,
                s[..., 4] + u[..., 1] * T1,
            ],
            axis=-1,
        )

    def casadi_step(self, ca: Any, x: Any, u: Any, dt: float) -> Any:
        """The mid-point step as a CasADi expression.

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, u : casadi.SX
            State (5,) and input (2,).
        dt : float
            Step in seconds.
        """
        vm = x[3] + 0.5 * u[0] * dt
        thm = x[2] + 0.5 * x[4] * dt + 0.125 * u[1] * dt**2
        return ca.vertcat(
            x[0] + dt * vm * ca.cos(thm),
            x[1] + dt * vm * ca.sin(thm),
            x[2] + x[4] * dt + 0.5 * u[1] * dt**2,
            x[3] + u[0] * dt,
            x[4] + u[1] * dt,
        )

    def jacobian_constants(self, dt: float) -> tuple[Array, Array]:
        """The ones of A's diagonal and the exact speed and heading rows.

        Parameters
        ----------
        dt : float
            Step in seconds.
        """
        A = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, dt, 1.0, 1.0])
        return A, np.array([0.0, 0.0, 0.0, 0.0, 0.5 * dt**2, dt, dt])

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
        """The position rows' dependence on heading, speeds and inputs, and c (see
        :meth:`Model.linearise`).

        Parameters
        ----------
        states : array (N, 5)
            Linearisation states.
        inputs : array (N, 2)
            Linearisation inputs.
        dt : float
            Step in seconds.
        min_speed : array (N,)
            Floor on ``|v|`` in m/s (on the mid-point speed, in the heading terms).
        A, B, c : array
            Filled in place.
        """
        vm = states[:, 3] + 0.5 * dt * inputs[:, 0]
        thm = states[:, 2] + 0.5 * dt * states[:, 4] + 0.125 * dt**2 * inputs[:, 1]
        vj = np.where(np.abs(vm) < min_speed, np.copysign(min_speed, vm), vm)
        cos, sin = np.cos(thm), np.sin(thm)
        dx_dth = -dt * vj * sin  # d x+ / d theta_mid; theta_mid = theta + w dt/2 + alpha dt^2/8
        dy_dth = dt * vj * cos
        A[:, 1], A[:, 3] = dx_dth, 0.5 * dt * dx_dth
        A[:, 5], A[:, 7] = dy_dth, 0.5 * dt * dy_dth
        A[:, 2], A[:, 6] = dt * cos, dt * sin
        B[:, 0], B[:, 1] = 0.5 * dt**2 * cos, 0.125 * dt**2 * dx_dth
        B[:, 2], B[:, 3] = 0.5 * dt**2 * sin, 0.125 * dt**2 * dy_dth
        # The step is affine in everything but the mid-point heading: c makes the linear model
        # exact at the nominal, up to the floored speed.
        c[:, 0] = -dx_dth * thm
        c[:, 1] = -dy_dth * thm
        c[:, 2:] = 0.0

    def input_bounds(self, v_max: float, w_max: float) -> Array:
        """``(accel_max, angular_accel_max)``.

        Parameters
        ----------
        v_max, w_max : float
            Unused: here they bound states.
        """
        return np.array([self.accel_max, self.angular_accel_max])

    def state_rows(self, v_max: float, w_max: float) -> tuple[Array, Array]:
        """``|v| <= v_max``, ``|w| <= w_max`` and each wheel's ``|v -+ w b/2| <= wheel_speed_max``.

        Parameters
        ----------
        v_max, w_max : float
            Speed (m/s) and turn-rate (rad/s) limits.
        """
        half = 0.5 * self.wheel_base
        C = np.array(
            [
                [0.0, 0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0, 1.0, -half],
                [0.0, 0.0, 0.0, 1.0, half],
            ]
        )
        ws = self.wheel_speed_max
        return C, np.array([v_max, w_max, ws, ws])

    def wheel_speeds(self, states: Array) -> Array:
        """Rim speeds (left, right) in m/s, (..., 2).

        Parameters
        ----------
        states : array (..., 5)
            States.
        """
        s = np.asarray(states, dtype=float)
        half = 0.5 * self.wheel_base
        return np.stack([s[..., 3] - half * s[..., 4], s[..., 3] + half * s[..., 4]], axis=-1)

    def clip(
        self, state: Array, u: Array, u_prev: Array, dt: float, v_max: float, w_max: float
    ) -> Array:
        """Accelerations that keep the next speeds within every limit.

        The speeds ``u`` would reach are projected onto the limits (wheels, then v and w), and
        the step towards them is scaled, as one vector, into the acceleration bounds. From
        speeds within the limits the result stays within them (they form a convex set).

        Parameters
        ----------
        state : array (5,)
            The measured state.
        u : array (2,)
            The accelerations the controller chose.
        u_prev : array (2,)
            Unused (the accelerations have no rate limit).
        dt : float
            Step in seconds.
        v_max, w_max : float
            Speed and turn-rate limits.
        """
        a = np.where(np.isfinite(u), u, 0.0)
        v, w = float(state[3]), float(state[4])
        v_next, w_next = v + a[0] * dt, w + a[1] * dt
        half, ws = 0.5 * self.wheel_base, self.wheel_speed_max
        left = min(max(v_next - half * w_next, -ws), ws)
        right = min(max(v_next + half * w_next, -ws), ws)
        v_next = min(max(0.5 * (left + right), -v_max), v_max)
        w_next = min(max((right - left) / self.wheel_base, -w_max), w_max)
        step = np.array([(v_next - v) / dt, (w_next - w) / dt])
        hi = self.input_bounds(v_max, w_max)
        scale = min([1.0, *(h / abs(s) for h, s in zip(hi, step, strict=True) if abs(s) > h)])
        return np.asarray(step * scale, dtype=float)

    def brake(self, state: Array, dt: float) -> Array:
        """Decelerate both speeds to 0 (scaled into the bounds by :meth:`clip`).

        Parameters
        ----------
        state : array (5,)
            The measured state.
        dt : float
            Step in seconds.
        """
        return np.array([-state[3] / dt, -state[4] / dt])

    def velocities(self, states: Array, inputs: Array) -> Array:
        """The speed states.

        Parameters
        ----------
        states : array (..., 5)
            States.
        inputs : array (..., 2)
            Unused.
        """
        return np.asarray(np.asarray(states)[..., 3:5])

    def lift(self, poses: Array, velocities: Array, dt: float) -> tuple[Array, Array]:
        """States with the reference speeds; inputs are their differences over dt.

        Parameters
        ----------
        poses : array (N + 1, 3)
            Reference poses.
        velocities : array (N, 2)
            Reference (v, w) from each pose to the next.
        dt : float
            Step in seconds.
        """
        speeds = np.vstack([velocities, velocities[-1:]])
        states = np.hstack([poses, speeds])
        return states, np.diff(speeds, axis=0) / dt

    def weights(self, cost: CostWeights) -> QPWeights:
        """Q on the pose, R on the speeds' errors (the unicycle's input weights), S times dt^2
        on the accelerations (the unicycle's rate cost, per second), energy on v^2.

        Parameters
        ----------
        cost : CostWeights
            The cost weights of the settings.
        """
        dt = cost.dt
        q = np.r_[np.asarray(cost.state_weights, dtype=float), cost.input_weights]
        rate = np.asarray(cost.rate_weights, dtype=float)
        return QPWeights(
            state=q,
            terminal=q * cost.terminal_factor,
            input=rate * dt**2,
            rate=rate * dt**2,
            energy_state=np.array([0.0, 0.0, 0.0, cost.energy_weight, 0.0]),
            energy_input=np.zeros(2),
            slack_l1=float(cost.slack_l1),
            slack_l2=float(cost.slack_l2),
            first_stage=max(1.0, float(cost.first_stage_weight)),
        )
