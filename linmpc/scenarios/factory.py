"""Controllers by name: the specs of ``linmpc bench`` and ``linmpc sweep`` (``KIND:SOLVER``),
and the controllers a planned scenario gives.

A controller is ``KIND:SOLVER`` split at the first colon: ``ltv:osqp``, ``ltv:qpsolvers:osqp``
(the LTV tracker on the generic qpsolvers path), ``nmpc:ipopt``. The scenario's settings (its
robot, its arena and its ``[mpc]`` table) apply to every controller, so a comparison is like for
like.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from linmpc import defaults
from linmpc.compiled import kernels
from linmpc.control.config import MPCConfig
from linmpc.control.tracker import LTVTracker
from linmpc.errors import ConfigError, ScenarioError
from linmpc.obstacles import Box

if TYPE_CHECKING:
    from linmpc.control.receding import RecedingHorizon
    from linmpc.scenarios.planning import Plan
    from linmpc.scenarios.scenario import Scenario

DEFAULT_CONTROLLERS = defaults.CONTROLLERS
KINDS = ("ltv", "nmpc")


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of a bench: its kind ("ltv" or "nmpc") and its solver name.

    Attributes
    ----------
    kind : {"ltv", "nmpc"}
        The controller family.
    solver : str
        QP solver name for "ltv"; "ipopt" for "nmpc".
    """

    kind: str
    solver: str

    @property
    def label(self) -> str:
        """``KIND:SOLVER``."""
        return f"{self.kind}:{self.solver}"


def parse_controllers(text: str) -> list[ControllerSpec]:
    """Parse ``"ltv:osqp,nmpc:ipopt"``; each item is split at its first colon.

    Parameters
    ----------
    text : str
        Comma-separated ``kind:solver`` items, e.g. ``"ltv:osqp,nmpc:ipopt"``.

    Raises
    ------
    ConfigError
        An item without a colon, or of an unknown kind.
    """
    specs = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        kind, sep, solver = item.partition(":")
        if not sep or not solver:
            raise ConfigError(f"controller {item!r} must be KIND:SOLVER, e.g. ltv:osqp")
        if kind not in KINDS:
            raise ConfigError(f"controller kind {kind!r} in {item!r} must be one of {KINDS}")
        if kind == "nmpc" and solver != "ipopt":
            raise ConfigError(f"the NMPC solves with Ipopt only: use nmpc:ipopt, not {item!r}")
        specs.append(ControllerSpec(kind, solver))
    if not specs:
        raise ConfigError(f"no controllers in {text!r}")
    return specs


def check_unique(specs: Sequence[ControllerSpec]) -> None:
    """Refuse a bench that names the same controller twice.

    Parameters
    ----------
    specs : sequence of ControllerSpec
        The parsed ``--controllers`` list.
    """
    labels = [s.label for s in specs]
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise ConfigError(f"controllers listed twice: {', '.join(sorted(dup))}")


def mpc_config(scenario: Scenario, **overrides: Any) -> MPCConfig:
    """The tracker settings a scenario gives: its robot, arena and [mpc] table, then overrides.

    Parameters
    ----------
    scenario : Scenario
        Its robot limits, arena and ``[mpc]`` table are the defaults.
    **overrides
        MPCConfig fields that replace them (None values are ignored).
    """
    return scenario.tracker_config(**overrides)


COMPILE_AFTER_STEPS = 2000
"""Steps from which a run repays loading the compiled kernels (a fraction of a second, against
the step time they save: docs/benchmarks/tuning.md)."""


def pays_to_compile(p: Plan, config: MPCConfig) -> bool:
    """Whether the run of ``p`` repays loading the compiled kernels
    (:mod:`linmpc.compiled.kernels`): they are loaded already, or it has boxes or many obstacles to
    cut, or its reference is :data:`COMPILE_AFTER_STEPS` steps long or longer.

    Parameters
    ----------
    p : Plan
        The planned scenario.
    config : MPCConfig
        The tracker's settings.
    """
    if kernels.loaded():
        return True
    obstacles = [*p.known, *p.surprises]
    many = len(obstacles) >= kernels.MANY  # the window test, over many obstacles
    if config.obstacle_slots and (many or any(isinstance(ob, Box) for ob in obstacles)):
        return True
    return p.reference.duration >= COMPILE_AFTER_STEPS * p.reference.dt


def make_tracker(p: Plan, **overrides: Any) -> LTVTracker:
    """The LTV tracker for a planned scenario; ``overrides`` are MPCConfig fields.

    Parameters
    ----------
    p : Plan
        The planned scenario.
    **overrides
        MPCConfig fields that replace the scenario's (None values are ignored).
    """
    config = mpc_config(p.scenario, **overrides)
    try:  # the kernels, where they pay, are loaded now, so that no step pays for them
        return LTVTracker(
            p.reference, config, compiled=None if pays_to_compile(p, config) else False
        )
    except ConfigError as exc:  # the solver refuses a setting: name the file it came from
        raise ScenarioError(f"{p.scenario.source}: [mpc] {exc}") from None


def make_controller(p: Plan, spec: ControllerSpec, horizon: int | None = None) -> RecedingHorizon:
    """Build the controller ``spec`` for a planned scenario (its [mpc] options applied).

    Parameters
    ----------
    p : Plan
        The planned scenario.
    spec : ControllerSpec
        Which controller and solver.
    horizon : int or None
        MPC horizon N; None keeps the scenario's.
    """
    if spec.kind == "nmpc":
        from linmpc.control.nonlinear import NMPC

        cfg = mpc_config(p.scenario, horizon=horizon)
        return NMPC(p.reference, cfg, boxes=any(isinstance(ob, Box) for ob in p.known))
    return make_tracker(p, solver=spec.solver, horizon=horizon)


__all__ = [
    "DEFAULT_CONTROLLERS",
    "KINDS",
    "ControllerSpec",
    "check_unique",
    "make_controller",
    "make_tracker",
    "mpc_config",
    "parse_controllers",
]
