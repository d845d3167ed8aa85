"""The progress reference (``[mpc] reference = "progress"``, linmpc.reference.progress): the path by
arc length against closed-form geometry, the steady speed against its closed form, the energy weight
as a knob, the deadline, the same QP solved by two solvers, the NMPC beside the LTV
tracker, and tracking measured without the clock."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from _common import energy_bound  # benchmarks/, at the end of sys.path (conftest)
from hypothesis import given, settings
from hypothesis import strategies as st

import linmpc
from linmpc.control.config import MPCConfig
from linmpc.errors import ConfigError, ScenarioError
from linmpc.experiments.tasks import Task
from linmpc.obstacles import Circle
from linmpc.reference.progress import Path, steady_speed
from linmpc.sim.metrics import path_errors, result, tracking_errors
from linmpc.solvers import make_backend
from linmpc.solvers.base import Problem

ARENA = (0.0, 0.0, 30.0, 10.0)


def _straight(**settings: object) -> linmpc.Plan:
    """A 20 m straight run with nothing in the way."""
    return linmpc.plan_path((3.0, 5.0, 0.0), (23.0, 5.0), arena=ARENA, **settings)


points = st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=2, max_size=8).filter(
    lambda p: all(math.dist(a, b) > 0.05 for a, b in itertools.pairwise(p))
)


@settings(max_examples=60, deadline=None)
@given(points, st.floats(0.0, 1.0))
def test_a_point_of_the_path_projects_back_onto_itself(pts: list, frac: float) -> None:
    path = Path(np.array(pts))
    seg = np.diff(np.array(pts), axis=0)
    assert path.length == pytest.approx(float(np.hypot(*seg.T).sum()))
    theta = frac * path.length
    p, tangent, _ = path.at(np.array([theta]))
    assert np.hypot(*tangent[0]) == pytest.approx(1.0)
    back = path.project(p[0])
    q = path.at(np.array([back]))[0][0]
    assert np.hypot(*(q - p[0])) < 1e-6  # the same point (a crossing may give another theta)


def test_path_geometry_in_closed_form() -> None:
    path = Path(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]))
    p, _, h = path.at(np.array([0.5, 3.0]))
    np.testing.assert_allclose(p, [[0.5, 0.0], [2.0, 1.0]])
    np.testing.assert_allclose(h, [0.0, math.pi / 2])
    # A right angle turned over the heading span: curvature (pi / 2) / span at the corner.
    from linmpc.reference.progress import HEADING_SPAN

    assert path.curvature(np.array([2.0]))[0] == pytest.approx((math.pi / 2) / HEADING_SPAN)
    assert path.curvature(np.array([0.5]))[0] == 0.0
    assert path.project(np.array([1.0, 5.0])) == pytest.approx(4.0)  # beyond the end
    assert path.project(np.array([1.0, 5.0]), 0.0, 1.5) == pytest.approx(1.0)  # window


@pytest.mark.parametrize("energy_weight", [0.1, 1.0])
def test_the_robot_settles_at_the_steady_speed(energy_weight: float) -> None:
    planned = _straight(reference="progress", energy_weight=energy_weight, reference_speed=1.0)
    sim = linmpc.simulate(planned)
    assert sim.reached_goal and sim.collisions == 0
    v = sim.velocities[:, 0]
    cruise = np.median(v[(v > 0.5 * v.max())])
    assert cruise == pytest.approx(steady_speed(1.0, 1.0, energy_weight), rel=0.03)


def test_the_energy_weight_is_a_knob() -> None:
    """Energy falls and time to goal rises, monotonically, as the weight goes up (with the
    time-indexed reference the same sweep moved the energy by about 3 %)."""
    energies, times = [], []
    for w in (0.01, 0.1, 1.0):
        sim = linmpc.simulate(_straight(reference="progress", energy_weight=w), max_time=200)
        res = result(sim)
        assert res["reached_goal"] and res["collisions"] == 0
        energies.append(res["energy"])
        times.append(res["time_to_goal_s"])
    assert energies[0] > energies[1] > energies[2]
    assert times[0] < times[1] < times[2]
    assert energies[2] < 0.75 * energies[0]


def test_a_cruise_speed_and_an_arrival_time_are_kept() -> None:
    sim = linmpc.simulate(_straight(reference="progress", cruise_speed=1.5, energy_weight=1.0))
    v = sim.velocities[:, 0]
    assert np.median(v[v > 0.5 * v.max()]) == pytest.approx(1.5, rel=0.03)
    sim = linmpc.simulate(_straight(reference="progress", arrival_time=40.0), max_time=80)
    assert sim.reached_goal
    assert sim.time_to_goal_s == pytest.approx(40.0, abs=2.5)


def test_energy_meets_its_bound_and_the_bound_is_sharp() -> None:
    sim = linmpc.simulate(_straight(reference="progress"))
    v = np.abs(sim.velocities[:, 0])
    dt = sim.plan.reference.dt
    moving = v > 0.05
    res = result(sim)
    bound = energy_bound(float(v.sum() * dt), float(moving.sum() * dt))
    assert res["energy"] >= 0.99 * bound  # no run beats constant speed
    assert res["energy"] <= 1.06 * bound  # the progress reference comes close to it
    assert energy_bound(10.0, 5.0) == pytest.approx(float(np.sum(np.full(50, 2.0) ** 2) * 0.1))


def test_the_same_progress_qp_from_two_solvers() -> None:
    planned = linmpc.plan_path(
        (2.0, 5.0, 0.3), (25.0, 6.0), [Circle(12.0, 5.0, 1.0)], arena=ARENA, reference="progress"
    )
    tracker = linmpc.make_tracker(planned)
    state = np.array([2.0, 5.0, 0.3])
    for k in range(30):
        u, _ = tracker.step(state, 0.1 * k, planned.known)
        state = state + 0.1 * np.array([u[0] * math.cos(state[2]), u[0] * math.sin(state[2]), u[1]])
    qp = tracker.last_qp()
    assert qp.A.shape[1] > tracker.layout.p_start  # the progress block is in the QP
    inputs = []
    for solver, options in {"osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9}, "clarabel": {}}.items():
        backend = make_backend(solver, qp.P, qp.A, **options)
        res = backend.solve(Problem(qp.q, qp.A.data, qp.l, qp.u))
        assert res.status == "solved", (solver, res.status)
        inputs.append(qp.first_input(res.x))
    np.testing.assert_allclose(inputs[0], inputs[1], atol=1e-4)


def test_the_nmpc_agrees_with_the_ltv_tracker() -> None:
    pytest.importorskip("casadi")
    rows = {}
    for ctrl in ("ltv:osqp", "nmpc:ipopt"):
        rows[ctrl] = Task("paper", "paper", ctrl, 20, {"mpc.reference": "progress"}).run()[1]
    for res in rows.values():
        assert res["reached_goal"] and res["collisions"] == 0
    a, b = rows["ltv:osqp"], rows["nmpc:ipopt"]
    assert a["energy"] == pytest.approx(b["energy"], rel=0.03)
    assert a["time_to_goal_s"] == pytest.approx(b["time_to_goal_s"], rel=0.03)
    assert a["contour_rmse_m"] == pytest.approx(b["contour_rmse_m"], abs=0.05)


@pytest.mark.parametrize("controller", ["ltv:osqp", "nmpc:ipopt"])
def test_a_disc_moving_along_the_path_is_not_hit(controller: str) -> None:
    if controller.startswith("nmpc"):
        pytest.importorskip("casadi")
    res = Task("along_path", "along_path", controller, 20, {"mpc.reference": "progress"}).run()[1]
    assert res["collisions"] == 0 and res["reached_goal"]


def test_a_sealed_way_parks_the_robot_untouched() -> None:
    res = Task("sealed_gap", "sealed_gap", "ltv:osqp", 20, {"mpc.reference": "progress"}).run()[1]
    assert res["collisions"] == 0


def test_the_distance_to_the_path_is_never_above_the_tracking_error() -> None:
    sim = linmpc.simulate(_straight())
    contour, lag = path_errors(sim)
    err = tracking_errors(sim)
    assert (contour <= err + 1e-9).all()
    assert (np.hypot(contour, lag) <= err + 0.05).all()  # on a straight path, in closed form
    res = result(sim)
    assert res["contour_rmse_m"] <= res["tracking_rmse_m"]


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("reference", "banana", "reference must be one of"),
        ("cruise_speed", -1.0, "cruise_speed"),
        ("arrival_time", math.nan, "arrival_time"),
        ("arrival_time", True, "arrival_time"),
        ("progress_weight", -1.0, "progress_weight"),
    ],
)
def test_bad_progress_settings_name_their_field(field: str, value: object, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        MPCConfig(**{field: value})


def test_cruise_speed_and_arrival_time_together_are_refused() -> None:
    with pytest.raises(ConfigError, match="both given"):
        MPCConfig(reference="progress", cruise_speed=1.0, arrival_time=30.0)
    with pytest.raises(ScenarioError, match="reference"):
        _straight(reference="sideways")
    with pytest.raises(ConfigError, match=r"cruise_speed .* needs reference = 'progress'"):
        MPCConfig(cruise_speed=1.0)


@pytest.mark.parametrize("name", ["head_on_10", "head_on_offset"])
def test_a_disc_coming_head_on_is_not_waited_for(name: str) -> None:
    """A reference that waits costs nothing to wait: in front of a disc driving at the robot,
    the plan stood still until it was hit, before such a disc's cuts were turned."""
    from cases import hard_cases

    overrides = {"mpc.reference": "progress", "navigation.replan": "off"}
    res = Task(name, hard_cases()[name], "ltv:osqp", 20, overrides).run()[1]
    assert res["collisions"] == 0 and res["reached_goal"]


def test_a_cruising_robot_is_not_held_whatever_its_model() -> None:
    """The held-at-rest count (after which the tracker linearises around the path) reads the
    model's speed: a differential drive's inputs are accelerations, and one cruising with no
    acceleration is not at rest."""
    from linmpc.control.tracker import held_steps

    planned = linmpc.plan_path(
        (2.0, 5.0, 0.0), (25.0, 6.0), arena=ARENA, model="diffdrive", reference="progress"
    )
    tracker = linmpc.make_tracker(planned)
    cruising, standing = np.array([5.0, 5.0, 0.0, 1.0, 0.0]), np.array([5.0, 5.0, 0.0, 0.0, 0.0])
    assert not tracker.at_rest(cruising, np.zeros(2)) and tracker.at_rest(standing, np.zeros(2))
    _, record = tracker.step(cruising, 0.0)
    window = tracker.guide.along
    assert window is not None and window.target[0] > 0.5
    assert held_steps(3, tracker.at_rest(cruising, record.control), window) == 0
    assert held_steps(3, True, window) == 4 and held_steps(3, True, None) == 0
    res = result(linmpc.simulate(planned))
    assert res["reached_goal"] and res["collisions"] == 0


def test_the_distance_to_the_path_in_closed_form() -> None:
    """path_errors against hand geometry: a path along y = 5 from x = 3, the robot 0.3 m to
    its side is 0.3 m from it; ``Path.nearest`` gives its progress."""
    path = Path(np.array([[3.0, 5.0], [13.0, 5.0], [13.0, 5.0], [13.0, 9.0]]))
    theta, dist = path.nearest(np.array([[4.0, 5.3], [14.0, 7.0], [0.0, 5.0]]))
    np.testing.assert_allclose(theta, [1.0, 12.0, 0.0])
    np.testing.assert_allclose(dist, [0.3, 1.0, 3.0])
