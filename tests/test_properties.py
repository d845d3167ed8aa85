"""Property tests over generated scenarios: safe inputs, no collisions, the goal reached.

A small, derandomised set runs here; ``benchmarks/soak.py`` runs hundreds with the same
generator and reports the counts.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from linmpc.errors import PlanningError
from linmpc.obstacles import ObstacleSet
from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import parse_scenario
from linmpc.scenarios.generate import random_scenario, to_toml
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate


@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_generated_scenarios_are_safe_and_reach_the_goal(seed, surprise):
    data = random_scenario(np.random.default_rng(seed), size=14.0, surprise=surprise)
    sc = parse_scenario(data, source=f"generated seed {seed}")
    try:
        p = plan(sc)
    except PlanningError:
        assume(False)  # no path: nothing to reach
        return
    sim = simulate(p, make_tracker(p))
    report = f"seed {seed}:\n{to_toml(data)}"
    u = sim.controls
    assert np.isfinite(u).all(), report
    assert np.abs(u[:, 0]).max() <= sc.v_max + 1e-12, report
    assert np.abs(u[:, 1]).max() <= sc.w_max + 1e-12, report
    if p.known:
        pts = sim.samples[:, :2]
        clear = ObstacleSet(p.known).clearance(pts, np.zeros(len(pts))).min() - sc.radius
        assert clear >= -1e-9, f"collision with a known obstacle, clearance {clear}\n{report}"
        assert sim.min_known_clearance_m == pytest.approx(clear), report
    assert sim.reached_goal, report


def test_generated_scenario_round_trips_through_toml(tmp_path):
    from linmpc.scenarios.files import load_scenario

    data = random_scenario(np.random.default_rng(5))
    path = tmp_path / "g.toml"
    path.write_text(to_toml(data))
    a, b = load_scenario(path), parse_scenario(data)
    assert a.obstacles == b.obstacles and a.rectangles == b.rectangles
    assert a.start == b.start and a.goal == b.goal and a.mpc == b.mpc
