"""Misuse of the Python API: a linmpc error that names the argument and the fix (a did-you-mean
where a name is involved), never another exception or a silent acceptance."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator

import numpy as np
import pytest

import linmpc
from linmpc import Box, ConfigError, LinmpcError, LTVTracker, Reference, ScenarioError
from linmpc.models import body_velocity, wheel_speeds
from linmpc.scenarios.files import parse_scenario

REF = Reference.from_path([[0, 0], [10, 0]], dt=0.1, start_heading=0.0)


@pytest.fixture(scope="module")
def paper() -> linmpc.Plan:
    return linmpc.plan("paper")


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"max_time": float("nan")}, "max_time must be finite and positive"),
        ({"max_time": float("inf")}, "max_time must be finite and positive"),
        ({"max_time": -1.0}, "max_time must be finite and positive"),
        ({"max_time": "soon"}, "max_time must be a number of seconds"),
        ({"max_time": 1e9}, "above the cap of 200000"),
        ({"substeps": 0}, "substeps must be a whole number from 1 to 1000"),
        ({"substeps": 2.5}, "substeps must be a whole number from 1 to 1000"),
        ({"substeps": 10**9}, "substeps must be a whole number from 1 to 1000"),
    ],
)
def test_a_run_out_of_range_is_refused_before_any_step(paper, options, words):
    with pytest.raises(ConfigError, match=words):
        linmpc.simulate(paper, **options)


def test_simulate_names_what_it_takes(paper):
    with pytest.raises(ConfigError, match="simulate takes a Plan"):
        linmpc.simulate(paper.scenario)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="controller must be a linmpc Controller"):
        linmpc.simulate(paper, controller="ltv")  # type: ignore[arg-type]


def test_plan_takes_a_name_and_refuses_what_is_none():
    assert linmpc.plan("paper").scenario.name == "paper"
    with pytest.raises(ConfigError, match=r"use linmpc\.plan_path"):
        linmpc.plan(3)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="no shipped scenario of that name"):
        linmpc.plan("no-such-scenario")
    with pytest.raises(ConfigError, match="start_speed"):
        linmpc.plan("paper", start_speed=float("nan"))


@pytest.mark.parametrize("t", [-1.0, -1e-3, float("nan"), float("inf"), "now"])
def test_a_step_time_that_is_no_time_is_refused(t):
    tracker = LTVTracker(REF, horizon=10)
    with pytest.raises(ConfigError, match="t must be"):
        tracker.step(np.zeros(3), t)  # type: ignore[arg-type]


def test_time_going_back_starts_over_and_says_so_once(caplog):
    tracker = LTVTracker(REF, horizon=10)
    fresh = LTVTracker(REF, horizon=10)
    state = np.array([0.0, 0.05, 0.0])
    for t in (0.0, 0.1, 0.2):
        tracker.step(state, t)
    with caplog.at_level(logging.WARNING, logger="linmpc"):
        u_back, back = tracker.step(state, 0.1)
        tracker.step(state, 0.2)
        tracker.step(state, 0.0)
    said = [r for r in caplog.records if "went back" in r.getMessage()]
    assert len(said) == 1 and "0.200 s to 0.100 s" in said[0].getMessage()
    assert not back.warm_started
    # Started over: the step at the earlier time is the first step a new tracker takes there.
    u_fresh, _ = fresh.step(state, 0.1)
    np.testing.assert_allclose(u_back, u_fresh, atol=1e-3)


def test_a_jittery_clock_is_no_going_back(caplog):
    tracker = LTVTracker(REF, horizon=10)
    state = np.array([0.0, 0.05, 0.0])
    with caplog.at_level(logging.WARNING, logger="linmpc"):
        tracker.step(state, 0.0)
        tracker.step(state, 0.1)
        _, record = tracker.step(state, 0.17)  # 0.03 s early: within dt / 2 of the next step
    assert record.warm_started
    assert not [r for r in caplog.records if "went back" in r.getMessage()]


def test_one_tracker_stepped_from_two_threads_is_refused():
    tracker = LTVTracker(REF, horizon=10)
    inside, release = threading.Event(), threading.Event()
    errors: list[BaseException] = []

    def slow_obstacles() -> Iterator[linmpc.Circle]:
        inside.set()
        release.wait(10)
        yield linmpc.Circle(5.0, 3.0, 0.5)

    def first() -> None:
        try:
            tracker.step(np.zeros(3), 0.0, slow_obstacles())
        except BaseException as exc:  # reported by the main thread
            errors.append(exc)

    worker = threading.Thread(target=first)
    worker.start()
    try:
        assert inside.wait(10)
        with pytest.raises(ConfigError, match="another thread"):
            tracker.step(np.zeros(3), 0.0)
    finally:
        release.set()
        worker.join(10)
    assert not errors
    u, record = tracker.step(np.zeros(3), 0.1)  # free again once the first call is done
    assert record.status == "solved" and np.isfinite(u).all()


@pytest.mark.parametrize(
    ("obstacles", "words"),
    [
        ([["a", "b", "c"]], "obstacles as rows must be numbers"),
        ([[1.0, 2.0, 0.5], [1.0, 2.0]], "every row of one length"),
        ([[None, 1.0, 0.5]], r"obstacles\[0, 0\] must be finite"),
    ],
)
def test_obstacle_rows_that_are_no_numbers_are_a_scenario_error(obstacles, words):
    with pytest.raises(ScenarioError, match=words):
        linmpc.plan_path((1, 1), (8, 8), obstacles=obstacles, arena=(0, 0, 10, 10))


def test_a_box_with_its_corners_swapped_is_refused_but_a_file_may_swap_them():
    with pytest.raises(ConfigError, match=r"x0 = 3 > x1 = 1"):
        Box(3, 0, 1, 1)
    with pytest.raises(ConfigError, match=r"y0 = 3 > y1 = 1"):
        Box(0, 3, 1, 1)
    assert Box(1, 1, 1, 2).bounds() == (1, 1, 1, 2)  # a segment is a box still
    data = {
        "arena": {"width": 10, "height": 10},
        "start": {"x": 1, "y": 1},
        "goal": {"x": 9, "y": 9},
        "rectangles": [{"x0": 6, "y0": 5, "x1": 4, "y1": 3}],
    }
    assert parse_scenario(data, source="swapped").rectangles == (Box(4, 3, 6, 5),)


def test_a_rectangle_takes_the_names_box_takes_too():
    """``[[rectangles]]`` takes ``xmin, ymin, xmax, ymax`` (Box's and the arrays' order) beside
    its corners; mixing the two, or bounds inside out, is refused naming the entry."""

    def rectangles(*entries: dict[str, float]) -> object:
        data = {
            "arena": {"width": 10, "height": 10},
            "start": {"x": 1, "y": 1},
            "goal": {"x": 9, "y": 9},
            "rectangles": list(entries),
        }
        return parse_scenario(data, source="s.toml").rectangles

    bounds = {"xmin": 4, "ymin": 3, "xmax": 6, "ymax": 5}
    corners = {"x0": 4, "y0": 3, "x1": 6, "y1": 5}
    assert rectangles(bounds, corners) == (Box(4, 3, 6, 5), Box(4, 3, 6, 5))
    with pytest.raises(ScenarioError, match=r"rectangles\[0\]: give x0, .* not both"):
        rectangles({**corners, "xmax": 6})
    with pytest.raises(ScenarioError, match=r"rectangles\[0\] is empty or inside out"):
        rectangles({**bounds, "xmin": 7})
    with pytest.raises(ScenarioError, match=r"missing rectangles\[0\]\.ymax"):
        rectangles({"xmin": 4, "ymin": 3, "xmax": 6})


def test_a_misspelt_tracker_setting_gets_the_nearest_name(paper):
    with pytest.raises(ScenarioError, match="did you mean 'horizon'"):
        linmpc.make_tracker(paper, horizn=3)
    with pytest.raises(ScenarioError, match="did you mean 'energy_weight'"):
        linmpc.make_tracker(paper, energy_wieght=1.0)


NATIVE = [n for n in ("osqp", "piqp", "proxsuite") if n in linmpc.available_solvers()]


@pytest.mark.parametrize("solver", NATIVE)
def test_a_misspelt_solver_option_gets_the_solvers_nearest_setting(paper, solver):
    with pytest.raises(ScenarioError, match="did you mean 'max_iter'") as caught:
        linmpc.make_tracker(paper, solver=solver, solver_options={"max_iterr": 100})
    assert "solver_options.max_iterr = 100" in str(caught.value)


def test_a_bad_value_of_a_known_solver_option_has_no_did_you_mean(paper):
    with pytest.raises(ScenarioError) as caught:
        linmpc.make_tracker(paper, solver="osqp", solver_options={"max_iter": -1})
    assert "max_iter = -1" in str(caught.value) and "did you mean" not in str(caught.value)


@pytest.mark.parametrize("convert", [wheel_speeds, body_velocity])
@pytest.mark.parametrize("speed", [float("nan"), float("inf"), "fast", [1.0, float("nan")]])
def test_wheel_conversions_refuse_speeds_that_are_no_numbers(convert, speed):
    with pytest.raises(ConfigError, match="must be"):
        convert(speed, 0.0, 0.4, 0.1)
    with pytest.raises(LinmpcError):
        convert(0.0, speed, 0.4, 0.1)


@pytest.mark.parametrize(
    ("arrays", "words"),
    [
        (([], np.zeros((0, 3)), np.zeros((0, 2))), "at least two logged states"),
        (([0.0], np.zeros((1, 3)), np.zeros((5, 2))), "at least two logged states"),
        (([0.0, 0.1], np.zeros((2, 3)), np.zeros((3, 2))), r"controls must have shape \(1 x 2\)"),
        (([0.0, 0.1], np.zeros((2, 2)), np.zeros((1, 2))), r"states must have shape \(2 x 3\)"),
        (([0.0, 0.3], np.zeros((2, 3)), np.zeros((1, 2))), "one control period"),
    ],
)
def test_a_log_that_is_no_run_is_refused(paper, arrays, words):
    with pytest.raises(ConfigError, match=words):
        linmpc.from_log(paper, *arrays)


def test_from_log_names_what_it_scores_against(paper):
    with pytest.raises(ConfigError, match="from_log scores a run against a Plan"):
        linmpc.from_log(paper.scenario, [0.0, 0.1], np.zeros((2, 3)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="model must be a linmpc Model"):
        linmpc.from_log(paper, [0.0, 0.1], np.zeros((2, 3)), np.zeros((1, 2)), model="unicycle")


def test_a_misspelt_field_of_mpcconfig_itself_gets_the_nearest_name():
    """``MPCConfig(horizn=3)`` was Python's "unexpected keyword argument"."""
    from linmpc import MPCConfig

    with pytest.raises(
        ConfigError, match="unknown MPCConfig option 'horizn'; did you mean 'horizon'"
    ):
        MPCConfig(horizn=3)
    assert MPCConfig(horizon=3).horizon == 3
