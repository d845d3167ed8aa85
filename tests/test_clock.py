"""The loop's clock (:mod:`linmpc.clock`): exact clocks as they are, jitter filtered out, a
clock of another period followed, never far from the caller's time."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc.clock import LoopClock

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
