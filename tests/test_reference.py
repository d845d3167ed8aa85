"""Reference: limits, continuity, the corner bound, the end at rest."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc import ConfigError, Reference


def _polyline_distance(p: np.ndarray, pts: np.ndarray) -> np.ndarray:
    a, b = pts[:-1], pts[1:]
    ab = b - a
    L2 = np.maximum((ab**2).sum(axis=1), 1e-18)
    t = np.clip(((p[:, None, :] - a) * ab).sum(axis=2) / L2, 0, 1)
    q = a + t[..., None] * ab
    return np.linalg.norm(p[:, None, :] - q, axis=2).min(axis=1)


polylines = st.lists(st.tuples(st.floats(0, 30), st.floats(0, 30)), min_size=2, max_size=7)


@settings(max_examples=80)
@given(polylines, st.floats(0.3, 1.8), st.floats(0.2, 0.78), st.floats(-3.1, 3.1))
def test_reference_limits_and_shape(points, speed, turn, heading):
    pts = np.array(points)
    ref = Reference.from_path(pts, 0.1, speed=speed, turn_rate=turn, start_heading=heading)
    s, u = ref.states, ref.inputs
    np.testing.assert_allclose(s[0, :2], pts[0], atol=1e-9)
    np.testing.assert_allclose(s[-1, :2], pts[-1], atol=1e-9)
    np.testing.assert_allclose(u[-1], 0.0)
    assert (u[:, 0] >= -1e-12).all()
    assert u[:, 0].max() <= speed * (1 + 1e-6) + 1e-9
    assert np.abs(u[:, 1]).max() <= turn * (1 + 1e-6) + 1e-9
    # Continuous heading: no jump larger than the turn-rate allows.
    assert np.abs(np.diff(s[:, 2])).max(initial=0) <= turn * 0.1 + 1e-9
    assert abs(float(np.angle(np.exp(1j * (s[0, 2] - heading))))) < 1e-9
    # Rounded corners stay within the deviation bound of the polyline.
    assert _polyline_distance(s[:, :2], pts).max() <= 0.2 + 1e-6


def test_straight_line_profile():
    ref = Reference.from_path([[0, 0], [10, 0]], 0.1, speed=1.0, accel=0.5)
    v = ref.inputs[:, 0]
    assert v.max() == pytest.approx(1.0, abs=1e-3)
    # Accelerates at 0.5 m/s^2: 2 s and 1 m to reach cruise, same to stop: 12 s in all.
    assert ref.duration == pytest.approx(12.0, abs=0.15)
    np.testing.assert_allclose(ref.states[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(ref.states[:, 2], 0.0, atol=1e-12)


def test_window_pads_with_rest_and_interpolates():
    ref = Reference.from_path([[0, 0], [2, 0]], 0.1)
    s, u = ref.window(ref.duration + 5.0, 10)
    assert s.shape == (11, 3) and u.shape == (10, 2)
    np.testing.assert_allclose(s[:, :2], np.tile([2.0, 0.0], (11, 1)))
    np.testing.assert_allclose(u, 0.0)
    half = ref.window(1.05, 1)[0][0]
    np.testing.assert_allclose(half, 0.5 * (ref.state_at(1.0) + ref.state_at(1.1)))


def test_u_turn_turns_on_the_spot():
    ref = Reference.from_path([[0, 0], [5, 0], [0, 0.0001]], 0.1, turn_rate=0.5)
    assert np.abs(np.diff(ref.states[:, 2])).max() <= 0.05 + 1e-9
    assert abs(ref.states[-1, 2] - ref.states[0, 2]) == pytest.approx(np.pi, abs=1e-3)


@pytest.mark.parametrize("bad", [dict(dt=0), dict(speed=-1), dict(turn_rate=float("nan"))])
def test_bad_parameters(bad):
    with pytest.raises(ConfigError):
        Reference.from_path([[0, 0], [1, 1]], **bad)


def test_bad_points():
    with pytest.raises(ConfigError, match="points"):
        Reference.from_path([[0, 0, 0]])
    with pytest.raises(ConfigError, match="points"):
        Reference.from_path([[0, np.nan], [1, 1]])


def test_one_point_is_refused_and_the_same_point_twice_holds_the_pose():
    with pytest.raises(ConfigError, match=r"got one point \[1.0, 2.0\]"):
        Reference.from_path([[1.0, 2.0]])
    ref = Reference.from_path([[1.0, 2.0], [1.0, 2.0]], start_heading=0.7)
    np.testing.assert_allclose(ref.states, [[1.0, 2.0, 0.7]] * len(ref.states))
    np.testing.assert_allclose(ref.inputs, 0.0)


def test_a_window_is_the_callers_own_and_matches_clamped_indexing():
    """Inside the reference, on a whole step and between steps, and past its end: the window
    is the reference's rows by clamped index (interpolated between steps), and writing into it
    leaves the reference as it was."""
    ref = Reference.from_path(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 2.0]]), 0.1)
    states0 = ref.states.copy()
    last = len(ref.states) - 1
    for t in [0.0, 0.3, 0.35, ref.duration - 0.05, ref.duration + 2.0]:
        s, u = ref.window(t, 8)
        k = t / ref.dt
        i0 = int(np.floor(k + 1e-9))
        idx = np.minimum(np.arange(i0, i0 + 9), last)
        want = ref.states[idx]
        if k - i0 > 1e-9:
            want = want + (k - i0) * (ref.states[np.minimum(idx + 1, last)] - want)
        np.testing.assert_array_equal(s, want)
        assert u.shape == (8, 2)
        s += 1.0
        u += 1.0
    np.testing.assert_array_equal(ref.states, states0)
