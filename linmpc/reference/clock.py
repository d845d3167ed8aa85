"""The time a receding-horizon loop reads its time reference at: the caller's clock, with its
jitter filtered out (:class:`LoopClock`).

A loop that passes wall-clock time to :meth:`~linmpc.LTVTracker.step` hands it the period plus
whatever the scheduler adds, a few microseconds to a few milliseconds, at random, step after
step. Read at that time, the reference moves back and forth by the jitter times the speed: at
±2 ms and 1 m/s, 2 mm, twice OSQP's tolerance, and the warm-started solve takes half as many
iterations again to follow a move that means nothing. The clock here is a phase-locked loop of
the second order on the step times: it predicts each step's time from the last one and the
period it has learnt, and moves by a fraction of what the caller's clock says beyond that. A
clock whose period is not the tracker's (a loop that runs at 102 ms for a 100 ms model) is
followed without a lasting lag; jitter is smoothed to about a tenth
(see :doc:`/benchmarks/realtime`).

An exact clock (each ``t`` the last plus the period, within :data:`EXACT` s) is read as it
is, to the last bit.
"""

from __future__ import annotations

from linmpc.errors import ConfigError

GAIN = 0.2
"""The share of the caller's clock's surprise (its time against the prediction) taken at each
step: less filters more of a wall clock's jitter, and follows a clock of another period more
slowly (the measurements: docs/benchmarks/tuning.md)."""
EXACT = 1e-9
"""Seconds: a ``t`` this near its prediction is the caller's exact clock, taken as it is."""


class LoopClock:
    """The reference's reading time at each step of a loop with period ``period``.

    Parameters
    ----------
    period : float
        The loop's period, seconds (the tracker's ``dt``).
    gain : float
        :data:`GAIN`: in (0, 1]; 1 reads the caller's time as it is.

    Raises
    ------
    ConfigError
        A gain outside (0, 1].
    """

    def __init__(self, period: float, gain: float = GAIN) -> None:
        self.period = float(period)
        self.gain = gain
        self._read: float | None = None
        self._learnt = self.period

    @property
    def gain(self) -> float:
        """The share of each step's surprise taken, in (0, 1]; 1 reads the caller's time."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        try:
            g = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"clock gain must be a number in (0, 1], got {value!r}") from None
        if not 0.0 < g <= 1.0:
            raise ConfigError(f"clock gain must be in (0, 1], got {value!r}")
        self._gain = g

    def reset(self) -> None:
        """Forget the past steps: the next one is read at its own time."""
        self._read = None
        self._learnt = self.period

    def read(self, t: float, follows: bool) -> float:
        """The time to read the reference at for the step at ``t``, seconds: ``t`` itself at
        the first step, after a gap (``follows`` False), on an exact clock and with a gain of 1;
        otherwise the prediction moved by :attr:`gain` of ``t``'s surprise, within half a
        period of ``t``.

        Parameters
        ----------
        t : float
            The caller's time of the step, seconds.
        follows : bool
            Whether the step follows the last one by one period (to the nearest whole step).
        """
        last = self._read
        if last is None or not follows or self._gain == 1.0:
            self.reset()
            self._read = t
            return t
        predicted = last + self._learnt
        surprise = t - predicted
        if abs(surprise) <= EXACT:
            self._read = t
            return t
        # The second-order loop's critically damped rate gain (gain^2 / 4): the period is
        # learnt without overshoot, and a constant rate offset leaves no lasting lag.
        learnt = self._learnt + 0.25 * self.gain * self.gain * surprise
        self._learnt = min(max(learnt, 0.5 * self.period), 1.5 * self.period)
        read = predicted + self.gain * surprise
        half = 0.5 * self.period
        self._read = min(max(read, t - half), t + half)
        return self._read
