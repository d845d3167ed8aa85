"""One run of a bench or a sweep (:class:`Task`), run with its wall-clock budget
(:class:`Deadline`) into its row of a table (:func:`run_row`).

``linmpc bench`` and ``linmpc sweep`` both run their tasks through here, on the executor of
:mod:`linmpc.experiments.executor`, so a run is the same run whichever command made it."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from numpy.typing import ArrayLike

from linmpc import defaults
from linmpc.control.controller import Controller, StepRecord, Wrapper
from linmpc.scenarios.factory import (
    ControllerSpec,
    make_controller,
    parse_controllers,
)
from linmpc.scenarios.files import load_scenario, override, parse_scenario
from linmpc.scenarios.planning import Plan, plan
from linmpc.scenarios.scenario import Scenario
from linmpc.sim.metrics import result
from linmpc.sim.record import Array
from linmpc.sim.result import SimResult
from linmpc.sim.run import simulate


class OutOfTime(Exception):
    """A run went over its wall-clock budget (:class:`Deadline`)."""


class Deadline(Wrapper):
    """A controller stopped between two steps once a wall-clock budget is spent; it keeps the
    records of the steps it made, for a run cut short.

    Parameters
    ----------
    inner : Controller
        The controller.
    seconds : float
        The budget, from now on.

    Attributes
    ----------
    records : list of StepRecord
        The records of every step made.
    """

    def __init__(self, inner: Controller, seconds: float) -> None:
        super().__init__(inner)
        self.deadline = time.perf_counter() + seconds
        self.records: list[StepRecord] = []

    def step(self, state: ArrayLike, t: float, obstacles: Any = ()) -> tuple[Array, StepRecord]:
        """The inner controller's step, or :class:`OutOfTime` past the deadline.

        Parameters
        ----------
        state : array (nx,)
            The measured state.
        t : float
            Time in seconds.
        obstacles : object
            The visible obstacles.
        """
        if time.perf_counter() > self.deadline:
            raise OutOfTime
        u, record = self.inner.step(state, t, obstacles)
        self.records.append(record)
        return u, record


def run_one(
    planned: Plan,
    spec: ControllerSpec,
    horizon: int | None = None,
    time_limit: float = math.inf,
) -> tuple[SimResult, dict[str, Any]]:
    """Simulate one controller on one planned scenario; return the run and its result JSON.

    Parameters
    ----------
    planned : Plan
        The planned scenario.
    spec : ControllerSpec
        Which controller and solver.
    horizon : int or None
        MPC horizon N; None keeps the scenario's.
    time_limit : float
        Wall-clock seconds the run may take (:class:`OutOfTime` beyond them).
    """
    controller: Controller = make_controller(planned, spec, horizon)
    if math.isfinite(time_limit):
        controller = Deadline(controller, time_limit)
    sim = simulate(planned, controller)
    return sim, result(sim)


@dataclass(frozen=True)
class Task:
    """One run of a bench or a sweep.

    Attributes
    ----------
    key : str
        A stable id (scenario, controller, horizon, overrides), for ``--resume``.
    scenario : str or dict
        A scenario file, a shipped scenario's name, or a generated scenario mapping.
    controller : str
        ``KIND:SOLVER``.
    horizon : int or None
        N, or None for the scenario's.
    overrides : dict
        ``section.key`` -> value, for the ``[mpc]`` and ``[navigation]`` tables.
    time_limit : float
        Wall-clock seconds the run may take.
    """

    key: str
    scenario: str | dict[str, Any]
    controller: str
    horizon: int | None
    overrides: dict[str, Any] = field(default_factory=dict)
    time_limit: float = math.inf

    def load(self) -> Scenario:
        """The task's scenario, its overrides applied."""
        source = self.scenario
        if isinstance(source, dict):
            sc = parse_scenario(source, source=str(source.get("name", "<generated>")))
        else:
            sc = load_scenario(source)
        return override(sc, self.overrides) if self.overrides else sc

    def run(self) -> tuple[SimResult, dict[str, Any]]:
        """Plan the task's scenario and run its controller (:func:`run_one`); errors raise."""
        spec = parse_controllers(self.controller)[0]
        return run_one(plan(self.load()), spec, self.horizon, self.time_limit)


def run_row(task: Task) -> dict[str, Any]:
    """Run one task and return its row of a sweep's table: the result JSON flattened, the
    overrides and the task's id; it never raises (an error becomes the row's ``error``).

    Parameters
    ----------
    task : Task
        What to run.
    """
    row: dict[str, Any] = {"task": task.key, **task.overrides}
    started = time.perf_counter()
    try:
        row.update(flatten(task.run()[1]))
        row["error"] = ""
    except OutOfTime:
        row.update(_failed(task, f"run time limit of {task.time_limit:g} s exceeded"))
    except Exception as exc:  # a task's failure is its row, never the sweep's
        row.update(_failed(task, f"{type(exc).__name__}: {exc}"))
    row["task_time_s"] = time.perf_counter() - started
    return row


def _failed(task: Task, error: str) -> dict[str, Any]:
    """A failed task's row: what it was (scenario, controller kind and solver, horizon, as a
    finished run's row names them, so a report groups it with them) and its error."""
    name = task.scenario if isinstance(task.scenario, str) else task.scenario.get("name", "")
    kind, _, solver = task.controller.partition(":")
    horizon = task.horizon
    if horizon is None:  # the scenario's own, when it can still be read
        try:
            horizon = task.load().mpc.config().horizon
        except Exception:  # the scenario itself is what failed
            horizon = None
    return {
        "scenario": Path(str(name)).stem,
        "controller": kind,
        "solver": solver or ("ipopt" if kind == "nmpc" else defaults.SOLVER),
        "horizon": "" if horizon is None else int(horizon),
        "error": error,
    }


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping as one level: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; other values, lists
    included, as JSON text when they are not scalars.

    Parameters
    ----------
    data : mapping
        A result JSON object.
    prefix : str
        Prepended to every key.
    """
    out: dict[str, Any] = {}
    for k, v in data.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping) and k not in ("status_counts", "errors", "versions"):
            out.update(flatten(v, name + "."))
        elif isinstance(v, Mapping | list | tuple):
            out[name] = json.dumps(v, sort_keys=True)
        else:
            out[name] = v
    return out
