"""Regression runs of the safety benchmark's hard cases (benchmarks/cases.py), one
or two of each kind, off the point the controllers were tuned at (docs/benchmarks/safety.md): each
must reach its goal without touching an obstacle, park untouched in front of a sealed way, or back
out of a surprise that appeared on it and then reach."""

from __future__ import annotations

import pytest
from cases import HARD_KINDS, hard_cases

from linmpc.experiments.tasks import Task

CASES = hard_cases()


def _run(name: str, controller: str, horizon: int, replan: str) -> dict[str, object]:
    task = Task(name, CASES.get(name, name), controller, horizon, {"navigation.replan": replan})
    return task.run()[1]


def test_every_kind_has_cases() -> None:
    assert all(name.startswith(HARD_KINDS) for name in CASES)
    for kind in HARD_KINDS:
        assert sum(name.startswith(kind) for name in CASES) >= 2, kind
    assert len(CASES) >= 20


@pytest.mark.parametrize(
    ("name", "horizon", "replan"),
    [
        ("gap_edge_18", 40, "off"),  # a 1.8 m gap for a 1 m robot, beside the arena's edge
        ("gap_polygons", 80, "blocked"),
        ("bend_triangle_disc", 40, "off"),  # collided or stalled at N >= 40 before the regions
        ("bend_l_wall", 80, "off"),
        ("crossing_90", 20, "off"),
        ("head_on_10", 40, "blocked"),
    ],
)
def test_a_hard_case_is_reached_untouched(name: str, horizon: int, replan: str) -> None:
    res = _run(name, "ltv:osqp", horizon, replan)
    assert res["termination"] == "reached", res["termination"]
    assert res["collisions"] == 0 and res["min_clearance_m"] > 0.0


@pytest.mark.parametrize("name", ["blocked_near", "blocked_edge", "sealed_gap"])
def test_a_blocked_robot_parks_untouched(name: str) -> None:
    """Replanning off, a surprise seals the way: the robot slows down and parks, it never
    pushes into the obstacle (before the hard first stage: up to 1278 colliding samples)."""
    res = _run(name, "ltv:osqp", 40, "off")
    assert res["collisions"] == 0, res["collisions"]
    assert res["termination"] in ("timeout", "stalled")


def test_a_sealed_way_with_replanning_ends_unreachable() -> None:
    res = _run("blocked_none", "ltv:osqp", 20, "blocked")
    assert res["termination"] == "unreachable" and res["collisions"] == 0


@pytest.mark.parametrize("replan", ["off", "blocked"])
def test_a_surprise_on_the_robot_is_backed_out_of(replan: str) -> None:
    """The surprise appears where the robot stands: the collision samples of its first moments
    are unavoidable; the robot must back out and still reach the goal."""
    res = _run("on_robot_open", "ltv:osqp", 20, replan)
    assert res["termination"] == "reached"
    assert res["collisions"] < 50  # 5 to 10 samples: the robot leaves in under a second


def test_the_nmpc_passes_the_papers_surprise_without_replanning() -> None:
    """The paper's Fig. 6: with the detoured reference the NMPC goes round the surprise (it
    parked in front of it, RMSE 23 m, when the reference ran through it)."""
    pytest.importorskip("casadi")
    res = _run("paper", "nmpc:ipopt", 20, "off")
    assert res["termination"] == "reached" and res["collisions"] == 0
    assert res["tracking_rmse_m"] < 2.0


@pytest.mark.parametrize("radius", [30.0, 1e6])
def test_a_surprise_that_covers_the_arena_never_takes_the_robot_out_of_it(radius: float) -> None:
    """The arena is a hard limit: a surprise of 30 m (or 1e6 m) over a 20 x 12 m arena, which
    the robot cannot leave, does not push it out of the arena (it drove 21 m, and 117 m, out
    while the arena's rows were only soft)."""
    scenario = dict(CASES["on_robot_open"], name="covered", sim={"max_time": 15.0})
    scenario["surprises"] = [{"x": 10.0, "y": 6.0, "radius": radius, "appear_at": 2.0}]
    scenario["navigation"] = {"replan": "off"}
    sim, res = Task("covered", scenario, "ltv:osqp", 20).run()
    r = sim.plan.scenario.radius
    x, y = sim.samples[:, 0], sim.samples[:, 1]
    outside = max((r - x).max(), (x - (20.0 - r)).max(), (r - y).max(), (y - (12.0 - r)).max())
    assert outside <= 1e-3, outside
    assert res["limit_violation"] <= 1e-3
