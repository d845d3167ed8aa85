"""The front door's run (:func:`simulate`): a plan, the scenario's tracker and its Navigator,
in closed loop on the plant."""

from __future__ import annotations

from linmpc import defaults
from linmpc.control.controller import Controller
from linmpc.errors import ConfigError
from linmpc.models import Model
from linmpc.scenarios.factory import (
    make_tracker,
)
from linmpc.scenarios.planning import Plan
from linmpc.sim.loop import closed_loop
from linmpc.sim.navigator import Navigator
from linmpc.sim.result import SimResult


def simulate(
    planned: Plan,
    controller: Controller | None = None,
    *,
    substeps: int = defaults.COLLISION_SUBSTEPS,
    max_time: float | None = None,
    model: Model | None = None,
) -> SimResult:
    """Run ``controller`` in closed loop on the model's plant until the goal, ``max_time``, or
    the controller's own stop (:func:`linmpc.sim.loop.closed_loop`), inside a
    :class:`~linmpc.sim.navigator.Navigator` that applies the scenario's ``[navigation]``
    settings (sensing range and replanning), unless it is one.

    Parameters
    ----------
    planned : Plan
        The planned scenario.
    controller : Controller, optional
        By default the scenario's LTV tracker (:func:`linmpc.scenarios.factory.make_tracker`).
    substeps : int
        Plant samples per control step used for collision and clearance checks.
    max_time : float, optional
        Seconds; defaults to the scenario's ``sim.max_time``.
    model : Model, optional
        The plant; by default the controller's ``model``.

    Raises
    ------
    ConfigError
        ``planned`` is no Plan, ``controller`` no Controller, or ``max_time`` or ``substeps``
        out of range (``max_time`` finite, positive and within
        :data:`linmpc.defaults.MAX_STEPS` control steps; ``substeps`` from 1 to
        :data:`linmpc.defaults.MAX_SUBSTEPS`).
    """
    if not isinstance(planned, Plan):
        raise ConfigError(
            f"simulate takes a Plan (from linmpc.plan or linmpc.plan_path), got "
            f"{type(planned).__name__}"
        )
    if controller is not None and not isinstance(controller, Controller):
        raise ConfigError(
            f"controller must be a linmpc Controller (LTVTracker, NMPC, or a class with step(), "
            f"model and config), got {type(controller).__name__}"
        )
    if controller is None:
        controller = make_tracker(planned)
    if not isinstance(controller, Navigator):
        controller = Navigator(planned, controller, simulated=True)
    return closed_loop(planned, controller, substeps=substeps, max_time=max_time, model=model)
