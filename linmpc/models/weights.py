"""Cost weights: the settings' own (:class:`CostWeights`, per quantity of the paper's cost) and
the QP's (:class:`QPWeights`, per component of a model's state and input).

A model turns the first into the second (:meth:`linmpc.models.Model.weights`), so this module
sits below the models, the QP and the configuration, and imports none of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CostWeights:
    """The weights of the tracking cost as the settings give them (see
    :class:`~linmpc.control.config.MPCConfig`, which holds them under the same names). Units: per
    m^2, rad^2, (m/s)^2 and (rad/s)^2.

    Attributes
    ----------
    state_weights : (3,)
        Q on the pose errors (x, y, theta).
    terminal_factor : float
        The terminal weight is this times Q.
    input_weights : (2,)
        R on the errors of (v, w).
    rate_weights : (2,)
        S on the change of (v, w) from one stage to the next.
    energy_weight : float
        Weight on v^2, the paper's kinetic energy.
    slack_l1, slack_l2 : float
        Exact (per m) and quadratic (per m^2) penalty on the obstacle and arena slacks.
    first_stage_weight : float
        Factor on the slack penalties at stage 1, halving towards 1.
    dt : float
        The step in seconds (a model with accelerations as inputs scales its rate cost by it).
    """

    state_weights: tuple[float, float, float]
    terminal_factor: float
    input_weights: tuple[float, float]
    rate_weights: tuple[float, float]
    energy_weight: float
    slack_l1: float
    slack_l2: float
    first_stage_weight: float
    dt: float


@dataclass(frozen=True)
class QPWeights:
    """Cost weights of the tracking QP (all >= 0, diagonal), per model component.

    Attributes
    ----------
    state : (nx,)  Q on the state errors (per m^2, rad^2, ...).
    terminal : (nx,)  P on the last stage's error.
    input : (nu,)  R on the input errors.
    rate : (nu,)  S on the change of the inputs from one stage to the next.
    energy_state, energy_input : (nx,), (nu,)  weights on the squares themselves (not their
        errors): the paper's kinetic energy v^2 sits where the model keeps v.
    slack_l1, slack_l2 : float  exact (L1) and quadratic penalty on each obstacle slack; both are
        scaled per stage by :func:`~linmpc.qp.layout.stage_scale`, heavier for the first stages.
    first_stage : float  the factor :func:`~linmpc.qp.layout.stage_scale` starts from at stage 1
        (1: no scaling).
    """

    state: Array
    terminal: Array
    input: Array
    rate: Array
    energy_state: Array
    energy_input: Array
    slack_l1: float
    slack_l2: float
    first_stage: float = 10.0


@dataclass(frozen=True)
class ProgressWeights:
    """Weights of the progress reference's terms (see :mod:`linmpc.reference.progress`).

    Attributes
    ----------
    contour : float  on the contouring error, sideways of the path, per m^2.
    lag : float  on the lag error, along the path, per m^2.
    speed : float  on the path speed's shortfall from its target, per (m/s)^2.
    terminal_factor : float  the last stage's errors weigh this much more.
    """

    contour: float
    lag: float
    speed: float
    terminal_factor: float
