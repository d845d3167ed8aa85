"""A tracker's step makes no cyclic garbage: whatever the obstacles are given as, everything a
step allocates is freed by reference counting, so no collection of the garbage collector ever
lands inside a step on its account (a step's sets and their cached subsets had been a cycle:
52 objects a step with an (n, 3) array that changed every step)."""

from __future__ import annotations

import gc
import json
import subprocess
import sys
from collections import Counter
from collections.abc import Callable

import numpy as np
import pytest

from linmpc import Box, Circle, LaserScan, LTVTracker, Points, Polygon, Reference, exact_step

STEPS = 1000

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

ROWS = np.array([[5.0, 0.5, 0.3], [8.0, -0.6, 0.3], [12.0, 1.0, 0.4]])


def _inputs() -> dict[str, Callable[[int, np.random.Generator], object]]:
    """Obstacles as a sensor would give them, new at every step (they move a little)."""

    def discs(k: int, rng: np.random.Generator) -> np.ndarray:
        return ROWS + np.array([0.01 * k, 0.0, 0.0]) + rng.normal(0.0, 1e-3, ROWS.shape)

    return {
        "(n, 3) discs": discs,
        "(n, 5) moving discs": lambda k, rng: np.hstack([discs(k, rng), np.full((3, 2), 0.1)]),
        "(n, 4) boxes": lambda k, rng: np.column_stack(
            [discs(k, rng)[:, :2], discs(k, rng)[:, :2] + 0.5]
        ),
        "objects": lambda k, rng: [
            Circle(*discs(k, rng)[0]),
            Box(10.0, -2.0, 10.5, -1.2),
            Polygon([(14.0, 0.8), (15.0, 1.2), (14.4, 2.0)]),
        ],
        "a 24-beam scan as discs": lambda k, rng: np.column_stack(
            [rng.uniform(3.0, 15.0, 24), rng.uniform(-3.0, 3.0, 24), np.full(24, 0.05)]
        ),
        "a 360-beam LaserScan": lambda k, rng: LaserScan(
            rng.uniform(1.5, 6.0, 360), -np.pi, np.pi / 180, range_max=5.0, pose=(0.02 * k, 0, 0)
        ),
        "Points and a disc": lambda k, rng: [
            Points(rng.uniform(3.0, 15.0, (200, 2)) + np.array([0.0, 2.0])),
            Circle(*discs(k, rng)[1]),
        ],
    }


def count_cycles(kind: str, compiled: bool) -> dict[str, object]:
    """Objects left in reference cycles by ``STEPS`` steps with the obstacles ``kind``: the
    count, and the commonest types among them. The same steps are driven once before they are
    counted, so that what a first encounter imports or compiles is done."""
    from linmpc.compiled import kernels

    if compiled:
        kernels.load()
    make = _inputs()[kind]
    ref = Reference.from_path([[0, 0], [20, 0]], dt=0.1, start_heading=0.0)
    tracker = LTVTracker(ref, arena=(-5, -5, 30, 30), compiled=compiled)
    rng = np.random.default_rng(0)
    inputs = [make(k, rng) for k in range(STEPS)]  # made before gc is watched

    def drive() -> None:
        tracker.reset()
        state = np.zeros(3)
        for k, obstacles in enumerate(inputs):
            u, _ = tracker.step(state, 0.1 * k, obstacles)
            state = np.clip(exact_step(state, u, 0.1), -4.0, 29.0)

    drive()
    gc.collect()
    gc.disable()
    try:
        drive()
        gc.set_debug(gc.DEBUG_SAVEALL)
        unreachable = gc.collect()
        left = Counter(type(o).__name__ for o in gc.garbage).most_common(5)
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        gc.enable()
    return {"unreachable": unreachable, "left": left}


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("kind", list(_inputs()))
def test_a_thousand_steps_leave_nothing_for_the_garbage_collector(kind: str, compiled: bool):
    """Counted in a fresh interpreter: the collector counts every thread's cycles, and a test
    run's own threads (a Dask cluster's loop, the docs' server, pytest-xdist's messaging) left
    13 000 of theirs in the count of a CI worker."""
    from linmpc.compiled import kernels

    if compiled:
        kernels.load()
        if not kernels.enabled():
            pytest.skip("the kernels are off (no numba, or LINMPC_JIT=0)")
    code = (
        "import json, runpy, sys; "
        "count = runpy.run_path(sys.argv[1])['count_cycles']; "
        "print(json.dumps(count(sys.argv[2], sys.argv[3] == '1')))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, __file__, kind, "1" if compiled else "0"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    assert found["unreachable"] == 0, (
        f"{found['unreachable']} objects in cycles after {STEPS} steps: {found['left']}"
    )
