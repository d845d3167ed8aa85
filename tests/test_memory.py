"""The collision check's memory does not grow with samples x obstacles (a long run on a map of
thousands of boxes), checked under an address-space limit in a subprocess."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

resource = pytest.importorskip("resource")

SCRIPT = textwrap.dedent(
    """
    import resource, sys
    import numpy as np
    from linmpc.obstacles import Box, ObstacleSet
    from linmpc.obstacles import distance

    rng = np.random.default_rng(0)
    lo = rng.uniform(0, 100, (1000, 2))
    boxes = [Box(x, y, x + 0.5, y + 0.5) for x, y in lo]
    obs = ObstacleSet(boxes)
    pts = rng.uniform(0, 100, (20000, 3))
    t = np.linspace(0.0, 400.0, len(pts))
    limit, chunk = int(sys.argv[1]), int(sys.argv[2])
    if chunk:  # one block of everything, to show the limit bites
        distance.BLOCK_PAIRS = distance.LOCAL_POINTS = chunk
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    # All at once this is 2e7 pairs, over 3 GB of temporaries: it must go through in blocks.
    least = obs.least_clearance(pts[:, :2], t) - 0.3
    direct = np.concatenate([obs.clearance(pts[i : i + 1000, :2], t[i : i + 1000]).min(axis=1)
                             for i in range(0, len(pts), 1000)]) - 0.3
    assert np.array_equal(least, direct)
    print(int(np.count_nonzero(least < 0)))
    """
)


def run(chunk: int) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", SCRIPT, str(2 * 1024**3), str(chunk)],
        capture_output=True,
        text=True,
        timeout=300,
        env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PATH": ""},
    )


def test_the_collision_check_runs_in_bounded_memory():
    out = run(0)
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.strip()) > 0  # some samples do fall inside boxes
    # The limit means something: all the pairs in one block do not fit under it.
    whole = run(10**12)
    assert whole.returncode != 0 and "MemoryError" in whole.stderr
