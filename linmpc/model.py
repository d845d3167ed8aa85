"""The unicycle (differential-drive) model.

State ``s = (x, y, theta)`` in metres and radians, input ``u = (v, w)`` in m/s and rad/s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def euler_step(state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
    """One explicit Euler step of the unicycle, as in the paper.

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
    s = np.asarray(state, dtype=float)
    u = np.asarray(control, dtype=float)
    th = s[..., 2]
    v, w = u[..., 0], u[..., 1]
    step = np.asarray(dt, dtype=float)[..., None]
    return np.asarray(s + step * np.stack([v * np.cos(th), v * np.sin(th), w], axis=-1))


def exact_step(state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
    """The exact unicycle motion under constant (v, w) for ``dt`` seconds.

    The robot moves on a circular arc of radius v / w (a straight line when w = 0).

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
    s = np.asarray(state, dtype=float)
    u = np.asarray(control, dtype=float)
    th = s[..., 2]
    v, w = u[..., 0], u[..., 1]
    dt = np.asarray(dt, dtype=float)
    dth = w * dt
    half = 0.5 * dth
    # sin(half)/half -> 1 as w -> 0; np.sinc(x) = sin(pi x)/(pi x) keeps this exact near 0.
    chord = v * dt * np.sinc(half / np.pi)
    mid = th + half
    return np.asarray(s + np.stack([chord * np.cos(mid), chord * np.sin(mid), dth], axis=-1))


def jacobians(state: ArrayLike, control: ArrayLike, dt: float) -> tuple[Array, Array]:
    """Jacobians of :func:`euler_step` with respect to the state and the input.

    Parameters
    ----------
    state : array (3,)
        Linearisation state (x, y, theta).
    control : array (2,)
        Linearisation input (v, w).
    dt : float
        Step in seconds.

    Returns
    -------
    A : ndarray (3, 3)
        d s+ / d s.
    B : ndarray (3, 2)
        d s+ / d u.
    """
    th = float(np.asarray(state, dtype=float)[2])
    v = float(np.asarray(control, dtype=float)[0])
    c, s = np.cos(th), np.sin(th)
    A = np.array([[1.0, 0.0, -dt * v * s], [0.0, 1.0, dt * v * c], [0.0, 0.0, 1.0]])
    B = np.array([[dt * c, 0.0], [dt * s, 0.0], [0.0, dt]])
    return A, B


def wrap_angle(angle: ArrayLike) -> Array:
    """Wrap angles in radians to [-pi, pi).

    Parameters
    ----------
    angle : float or array
        Angles in radians.
    """
    a = np.asarray(angle, dtype=float)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)
