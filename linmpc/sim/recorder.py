"""What a control loop of your own did, step by step, kept for :func:`linmpc.from_log`
(:class:`Recorder`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from linmpc.errors import ConfigError

if TYPE_CHECKING:
    from linmpc.scenarios.planning import Plan
    from linmpc.sim.result import SimResult


class Recorder:
    """The log of a loop that steps a tracker itself, in the forms :func:`linmpc.from_log`
    scores: the times, the measured states, the inputs sent, what the robot saw at each step and
    the step records.

    ::

        recorder = linmpc.Recorder()
        for k in range(steps):
            seen = sensor()
            u, record = tracker.step(state, t, seen)
            recorder.add(t, state, u, seen, record)
            state, t = robot.apply(u)
        recorder.end(t, state)  # where the last input took it
        print(recorder.score(planned).summary())

    Arrays are copied as they are added (a sensor's buffer may be reused); obstacle objects and
    records are kept as they are.
    """

    def __init__(self) -> None:
        self.times: list[float] = []
        self.states: list[np.ndarray] = []
        self.controls: list[np.ndarray] = []
        self.obstacles: list[Any] = []
        self.records: list[Any] = []
        self._ended = False

    def __len__(self) -> int:
        return len(self.controls)

    def add(
        self,
        t: float,
        state: ArrayLike,
        control: ArrayLike,
        obstacles: object = None,
        record: object = None,
    ) -> None:
        """One step: the state measured at ``t``, the input sent for it, and what was seen.

        Parameters
        ----------
        t : float
            Seconds, as given to ``step``.
        state : array (nx,)
            The measured state.
        control : array (nu,)
            The input sent.
        obstacles : optional
            What ``step`` was given (any of its forms).
        record : StepRecord, optional
            What ``step`` returned beside the input.
        """
        if self._ended:
            raise ConfigError("the recorder has ended (end() was called): make a new one")
        self.times.append(float(t))
        self.states.append(np.array(state, dtype=float).reshape(-1))
        self.controls.append(np.array(control, dtype=float).reshape(-1))
        self.obstacles.append(_kept(obstacles))
        if record is not None:
            self.records.append(record)

    def end(self, t: float, state: ArrayLike) -> None:
        """The state the last input took the robot to, at ``t``: the log's last state.

        Parameters
        ----------
        t : float
            Seconds.
        state : array (nx,)
            The measured state.
        """
        if not self.controls:
            raise ConfigError("the recorder holds no step yet: add() one first")
        self.times.append(float(t))
        self.states.append(np.array(state, dtype=float).reshape(-1))
        self._ended = True

    def log(self) -> dict[str, Any]:
        """The log as :func:`linmpc.from_log`'s arguments after the plan: ``times``,
        ``states``, ``controls``, ``records`` and, if any step saw something, ``obstacles``
        (one entry per step). Without :meth:`end`, the last step's state is the log's last,
        and its input is left out."""
        controls = self.controls if self._ended else self.controls[:-1]
        out: dict[str, Any] = {
            "times": np.array(self.times),
            "states": np.array(self.states),
            "controls": np.array(controls).reshape(len(controls), -1),
            "records": list(self.records[: len(controls)]),
        }
        if any(seen is not None for seen in self.obstacles):
            out["obstacles"] = self.obstacles[: len(controls)]
        return out

    def score(self, plan: Plan, **options: Any) -> SimResult:
        """The log scored against ``plan`` by :func:`linmpc.from_log` (``options`` are its
        keywords: ``model``, ``samples``, ``controller``, ...).

        Parameters
        ----------
        plan : Plan
            The planned scenario the loop tracked.
        **options
            :func:`linmpc.from_log`'s keywords.
        """
        from linmpc.sim.log import from_log

        log = self.log()
        times, states, controls = log.pop("times"), log.pop("states"), log.pop("controls")
        return from_log(plan, times, states, controls, **log, **options)


def _kept(obstacles: object) -> object:
    """``obstacles`` as they are now: arrays copied, lists and tuples copied with their arrays."""
    if isinstance(obstacles, np.ndarray):
        return obstacles.copy()
    if isinstance(obstacles, list | tuple):
        return [_kept(ob) for ob in obstacles]
    return obstacles
