"""What embedding the tracker in another loop needs: obstacles handed as arrays (or None)."""

from __future__ import annotations

import numpy as np
import pytest

from linmpc import Box, Circle, ConfigError, LTVTracker, ObstacleSet, Reference, exact_step

REF = Reference.from_path([[0, 0], [10, 0], [10, 8]], dt=0.1, start_heading=0.0)


def controls(obstacles_at, steps: int = 120) -> np.ndarray:
    """The inputs of a closed loop on the exact unicycle, with ``obstacles_at(t)`` each step."""
    tracker = LTVTracker(REF, horizon=20, arena=(-2, -2, 14, 12))
    state, out = np.zeros(3), []
    for k in range(steps):
        t = 0.1 * k
        u, _ = tracker.step(state, t, obstacles_at(t))
        out.append(u)
        state = exact_step(state, u, 0.1)
    return np.array(out)


def test_static_discs_as_an_array_give_the_controls_of_the_objects():
    rows = np.array([[5.0, 0.1, 0.8], [10.2, 4.0, 0.6]])
    objects = [Circle(*row) for row in rows]
    np.testing.assert_array_equal(controls(lambda t: rows), controls(lambda t: objects))
    still = np.hstack([rows, np.zeros((2, 2))])  # (n, 5) with no velocity: the same discs
    np.testing.assert_array_equal(controls(lambda t: still), controls(lambda t: objects))


def test_moving_discs_as_an_array_are_placed_at_the_steps_time():
    def objects(t: float) -> list[Circle]:
        return [Circle(3.0 + 0.3 * t, -2.0 + 0.25 * t, 0.5, (0.3, 0.25), t0=t)]

    def rows(t: float) -> np.ndarray:  # positions at t, as a sensor gives them
        return np.array([[3.0 + 0.3 * t, -2.0 + 0.25 * t, 0.5, 0.3, 0.25]])

    np.testing.assert_array_equal(controls(rows), controls(objects))


def test_boxes_as_grid_rows_give_the_controls_of_box_objects():
    rows = np.array([[4.5, 0.4, 5.5, 1.5], [9.0, 3.0, 9.6, 4.0]])
    objects = [Box(*row) for row in rows]
    np.testing.assert_array_equal(controls(lambda t: rows), controls(lambda t: objects))


def test_none_is_no_obstacle():
    np.testing.assert_array_equal(controls(lambda t: None, 40), controls(lambda t: (), 40))


def test_the_same_array_again_is_the_same_set():
    tracker = LTVTracker(REF)
    rows = np.array([[5.0, 0.1, 0.8]])
    first = tracker._seen(rows, 0.0)
    assert tracker._seen(rows.copy(), 0.1) is first  # static rows: the caches carry over
    moving = np.array([[5.0, 0.1, 0.8, 1.0, 0.0]])
    assert tracker._seen(moving, 0.1) is not tracker._seen(moving, 0.2)


@pytest.mark.parametrize(
    ("obstacles", "message"),
    [
        (np.zeros((2, 6)), r"got shape \(2, 6\)"),
        (np.array([[1.0, np.nan, 0.5]]), r"obstacles\[0, 1\] must be finite"),
        (np.array([["a", "b", "c"]]), "array of numbers"),
        (7, "got int"),
    ],
)
def test_a_bad_obstacle_array_is_a_clear_error(obstacles, message):
    with pytest.raises(ConfigError, match=message):
        LTVTracker(REF).step(np.zeros(3), 0.0, obstacles)


def test_an_obstacle_set_reads_arrays_by_their_columns():
    s = ObstacleSet.from_array(np.array([[1.0, 2.0, 0.5, 1.0, 0.0]]), t=2.0)
    (disc,) = s.circles
    assert disc.center_at(3.0) == (2.0, 2.0)
    assert ObstacleSet(np.array([[0.0, 0.0, 1.0, 1.0]])).boxes == (Box(0, 0, 1, 1),)
    assert len(ObstacleSet(np.zeros((0, 3)))) == 0
