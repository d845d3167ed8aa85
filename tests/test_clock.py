"""The loop's clock (:mod:`linmpc.reference.clock`): exact clocks as they are, jitter filtered out,
a
clock of another period followed, never far from the caller's time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import ConfigError, LTVTracker, Reference, exact_step
from linmpc.reference.clock import GAIN, LoopClock

DT = 0.1


def _reads(times: np.ndarray, clock: LoopClock | None = None) -> np.ndarray:
    clock = clock or LoopClock(DT)
    return np.array([clock.read(float(t), k > 0) for k, t in enumerate(times)])


def test_an_exact_clock_is_read_as_it_is_to_the_last_bit():
    k = np.arange(500)
    for times in (k * DT, np.cumsum(np.full(500, DT)) - DT, 3.7 + k * DT):
        assert np.array_equal(_reads(times), times)


def test_jitter_is_filtered_to_a_fraction_and_the_reading_stays_near_the_true_time():
    rng = np.random.default_rng(1)
    true = np.arange(600) * DT
    jitter = rng.uniform(-2e-3, 2e-3, 600)
    read = _reads(true + jitter)
    # From step to step the reading moves by the period give or take a fifth of the jitter's.
    assert np.std(np.diff(read) - DT) < 0.2 * np.std(np.diff(jitter))
    assert np.abs(read - true).max() < 2e-3  # nearer the true time than the worst jitter


def test_a_clock_of_another_period_is_followed_without_a_lasting_lag():
    for period in (0.102, 0.097):
        t = np.arange(300) * period
        read = _reads(t)
        assert np.abs(read - t)[60:].max() < 1e-3, period


def test_a_gap_or_a_reset_reads_the_callers_time():
    clock = LoopClock(DT)
    for k in range(5):
        clock.read(k * DT + 1e-3 * (-1) ** k, True)
    assert clock.read(2.0, False) == 2.0
    clock.reset()
    assert clock.read(2.0 + DT + 1e-3, True) == 2.0 + DT + 1e-3


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-0.049, 0.049), min_size=1, max_size=80),
    st.lists(st.booleans(), min_size=80, max_size=80),
)
def test_the_reading_is_never_half_a_period_from_the_callers_time(offsets, follows):
    clock = LoopClock(DT)
    for k, off in enumerate(offsets):
        t = k * DT + off
        read = clock.read(t, follows[k])
        assert abs(read - t) <= 0.5 * DT + 1e-12
        if not follows[k]:
            assert read == t


def test_a_gain_of_one_reads_the_callers_time_and_a_bad_gain_is_refused():
    rng = np.random.default_rng(2)
    times = np.arange(100) * DT + rng.uniform(-2e-3, 2e-3, 100)
    assert np.array_equal(_reads(times, LoopClock(DT, gain=1.0)), times)
    for bad in (0.0, -0.1, 1.5, float("nan"), "fast", None):
        with pytest.raises(ConfigError, match="clock gain"):
            LoopClock(DT, gain=bad)  # type: ignore[arg-type]


def test_the_tracker_reads_its_reference_on_its_clock_and_a_gain_of_one_undoes_it(monkeypatch):
    """A jittered step reads the time reference at the clock's reading, not at ``t``; with
    ``tracker.clock.gain = 1`` at ``t``; an exact clock at ``t`` either way."""
    read: list[float] = []
    window = Reference.window

    def recorded(self, t, n):  # type: ignore[no-untyped-def]
        read.append(t)
        return window(self, t, n)

    monkeypatch.setattr(Reference, "window", recorded)
    ref = Reference.from_path([[0, 0], [8, 0]], DT, start_heading=0.0)
    times = [0.0, 0.1, 0.2, 0.302, 0.4]
    for gain, want in [(GAIN, [0.0, 0.1, 0.2, 0.3 + GAIN * 0.002]), (1.0, times[:4])]:
        tracker = LTVTracker(ref, horizon=10)
        tracker.clock.gain = gain
        s = np.zeros(3)
        read.clear()
        for t in times[:4]:
            u, _ = tracker.step(s, t)
            s = exact_step(s, u, DT)
        np.testing.assert_allclose(read, want, rtol=0, atol=1e-12)
