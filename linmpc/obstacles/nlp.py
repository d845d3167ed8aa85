"""What the NMPC's obstacle constraints share: the sharpness of their smooth maxima, the
softplus they are made of, and where an empty slot is parked. Each kind writes its own CasADi
distance (:meth:`~linmpc.obstacles.base.Obstacle.casadi_distance`) in its module."""

from __future__ import annotations

from typing import Any

SHARPNESS = 50.0
"""1/m: sharpness of the smooth maxima in the NMPC's box and polygon distances."""

FAR = 1e6
"""Metres: where an empty NMPC obstacle slot is parked (see
:attr:`~linmpc.obstacles.base.Obstacle.parked`)."""


def softplus(ca: Any, v: Any) -> Any:
    """``log(1 + e^(kv)) / k`` with k = :data:`SHARPNESS`, written so it cannot overflow.

    Parameters
    ----------
    ca : module
        ``casadi``.
    v : casadi.SX
        The argument.
    """
    return ca.fmax(v, 0) + ca.log1p(ca.exp(-SHARPNESS * ca.fabs(v))) / SHARPNESS
