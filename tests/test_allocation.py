"""The tracker's step keeps nothing: over 1000 steps after a warm-up, the blocks Python has
allocated do not grow (tracemalloc), with the compiled step and with the numpy one."""

from __future__ import annotations

import gc
import itertools
import queue
import threading
import tracemalloc

import numpy as np
import pytest

from linmpc import LTVTracker
from linmpc.obstacles import ObstacleSet
from linmpc.scenarios.factory import mpc_config
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

STEPS = 1000


# tracemalloc counts every thread's blocks: under pytest-xdist the worker's messaging thread
# (execnet, through queue and threading) takes in the next tests' messages while a test runs,
# and those were counted as the step's (11 to 14 blocks a pass, once in a full run).
NOT_THE_STEP = [
    tracemalloc.__file__,
    queue.__file__,
    threading.__file__,
    "*/execnet/*",
    "*/xdist/*",
]


def _blocks() -> int:
    """Blocks allocated now, tracemalloc's own and the test harness's threads' left out."""
    gc.collect()
    snap = tracemalloc.take_snapshot().filter_traces(
        [tracemalloc.Filter(False, pattern) for pattern in NOT_THE_STEP]
    )
    return sum(stat.count for stat in snap.statistics("filename"))


def _loop(tracker: LTVTracker, p, obstacles: ObstacleSet, keep: list | None = None):  # type: ignore[no-untyped-def]
    """STEPS closed-loop steps from the start (the plant's exact step), records dropped
    unless ``keep`` takes them; the last state."""
    tracker.reset()
    model, dt = tracker.model, p.reference.dt
    s = model.initial_state(p.reference.states[0])
    t = 0.0
    for _ in range(STEPS):
        u, record = tracker.step(s, t, obstacles)
        if keep is not None:
            keep.append(record)
        s = model.plant_step(s, u, dt)
        t += dt
    return s


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("name", ["warehouse", "polygons", "crossing_pair"])
def test_a_thousand_steps_after_a_warm_up_allocate_no_lasting_block(name, compiled):
    """Passes over the same closed loop after a warm-up (every cache warm, the same steps bit
    for bit) leave as many blocks as the one before: the step keeps nothing of its own (its
    arrays are the tracker's, made when it was built). Kept records do show as growth: the
    count sees what a step leaves behind."""
    from linmpc.compiled import kernels

    kernels.load()
    if compiled and not kernels.enabled():
        pytest.skip("the kernels are off (no numba, or LINMPC_JIT=0)")
    p = plan(load_scenario(name))
    tracker = LTVTracker(p.reference, mpc_config(p.scenario), compiled=compiled)
    obstacles = ObstacleSet(
        [*p.known, *p.surprises]
    )  # crossing_pair's moving discs, seen from t = 0
    first = _loop(tracker, p, obstacles)  # the warm-up: regions built, caches filled
    tracemalloc.start()
    try:
        _blocks()  # tracemalloc's filter compiles its pattern once
        _loop(tracker, p, obstacles)
        counts = [_blocks()]
        for _ in range(2):
            again = _loop(tracker, p, obstacles)
            counts.append(_blocks())
        kept: list = []
        _loop(tracker, p, obstacles, keep=kept)
        with_records = _blocks()
    finally:
        tracemalloc.stop()
    np.testing.assert_array_equal(first, again)  # the same steps
    # A leak grows at every pass; what one pass may add once is the state this test holds and
    # numpy's cache of small freed buffers (bounded). scipy's sparse product had kept 70
    # blocks a 1000 steps, at every pass.
    growth = [b - a for a, b in itertools.pairwise(counts)]
    assert min(growth) <= 8, f"{growth} blocks more after each {STEPS} steps"
    assert with_records - counts[-1] >= STEPS  # a record a step is seen
