"""The cost weights of the tracking QP, per model component."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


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
