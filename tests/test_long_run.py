"""A long run in small: memory stays flat and step time steady over thousands of steps.

``benchmarks/long_run.py`` does the same for 100 000 steps and commits the table.
"""

from __future__ import annotations

import gc
import tracemalloc

import numpy as np
import pytest

from linmpc import Circle, LTVTracker, Reference, exact_step

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

LAP = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 5.0], [0.0, 5.0]])


def test_memory_does_not_grow_and_step_time_holds():
    dt, steps, block = 0.1, 4000, 1000
    ref = Reference.from_path(np.vstack([np.tile(LAP, (12, 1)), LAP[:1]]), dt, speed=0.8)
    tracker = LTVTracker(ref, horizon=12, v_max=1.0, w_max=1.2, robot_radius=0.3)
    beside = [Circle(4.0, -1.0, 0.5), Circle(9.0, 2.5, 0.5)]
    state = ref.states[0].copy()
    tracemalloc.start()
    memory, medians = [], []
    times = np.empty(block)
    for k in range(steps):
        flicker = [Circle(4.0, 0.05, 0.3)] if (k // 150) % 2 else []
        u, rec = tracker.step(state, k * dt, [*beside, *flicker])
        assert np.isfinite(u).all() and abs(u[0]) <= 1.0 + 1e-12 and abs(u[1]) <= 1.2 + 1e-12
        times[k % block] = rec.step_time_s
        state = exact_step(state, u, dt)
        if (k + 1) % block == 0:
            # Live memory: a set and its cached subsets form a cycle that waits for the
            # collector, so without a collection the reading depends on when it last ran.
            gc.collect()
            memory.append(tracemalloc.get_traced_memory()[0])
            medians.append(float(np.median(times)))
    tracemalloc.stop()
    # After the first block (caches and free lists filling), memory is flat: less than 150 kB
    # over 3000 steps, about 50 bytes a step, where keeping one array per step would be 1 kB+.
    assert memory[-1] - memory[0] < 150_000, memory
    # Step time does not creep up: the last block's median is within 2x of the first's.
    assert medians[-1] < 2.0 * medians[0] + 1e-3, medians
