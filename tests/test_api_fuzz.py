"""Generated misuse through the Python API, beside the command line's (``test_fuzz.py``):
``plan_path``, a tracker's ``step``, ``from_log``, ``simulate`` and the models, each given
values of the wrong type, shape, size or sign where a user passes arguments.

Each case may return a result or raise the project's own error (``LinmpcError``), never
another exception; it runs under a time cap (SIGALRM) and in a fresh working folder, which
must stay empty: the API writes nothing unless asked.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import linmpc
from linmpc import LinmpcError
from linmpc.models import body_velocity, euler_step, exact_step, make_model, wheel_speeds

CAP_S = 30
"""Seconds a case may take: far above any refusal, and above the few that plan or run."""

pytestmark = pytest.mark.skipif(
    not hasattr(signal, "SIGALRM"), reason="the time cap needs SIGALRM (POSIX)"
)

# --- what a hostile caller passes -------------------------------------------------------------

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.sampled_from([0, -1, 1e-12, 1e12, 1e308, -0.0, 0.5, 3]),
)
junk = st.one_of(
    numbers,
    st.none(),
    st.booleans(),
    st.text(max_size=6),
    st.lists(numbers, max_size=4),
    st.dictionaries(st.text(max_size=4), numbers, max_size=2),
)
arrays = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.int64, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=6),
    elements={"allow_nan": True, "allow_infinity": True},
)
anything = st.one_of(junk, arrays)


def sane_or(valid: Any, hostile: st.SearchStrategy[Any] = anything) -> st.SearchStrategy[Any]:
    """Mostly the valid value, often a hostile one, so that every argument is tried alone."""
    return st.one_of(st.just(valid), st.just(valid), hostile)


class OutOfTime(Exception):
    pass


@contextlib.contextmanager
def capped_in_empty_folder() -> Iterator[None]:
    """Run the case under the time cap, its working folder a fresh one that must stay empty."""

    def expire(signum: int, frame: Any) -> None:
        raise OutOfTime(f"a case took over {CAP_S} s")

    old_handler = signal.signal(signal.SIGALRM, expire)
    old_cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        signal.alarm(CAP_S)
        try:
            yield
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old_handler)
            os.chdir(old_cwd)
        assert not any(Path(folder).iterdir()), "the API wrote into the working folder"


def outcome(call: Callable[[], Any]) -> Any:
    """The call's result, or None when it raised the project's own error; anything else (a
    foreign exception, OutOfTime) fails the case."""
    with capped_in_empty_folder():
        try:
            return call()
        except LinmpcError:
            return None


FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module")
def paper() -> linmpc.Plan:
    return linmpc.plan("paper")


@pytest.fixture(scope="module")
def tracker(paper: linmpc.Plan) -> linmpc.LTVTracker:
    return linmpc.LTVTracker(paper, horizon=10)


# --- the cases --------------------------------------------------------------------------------

SETTINGS = ["v_max", "w_max", "horizon", "dt", "solver", "robot_radius", "resolution"]


@FUZZ
@given(
    start=sane_or((1.0, 1.0, 0.0)),
    goal=sane_or((8.0, 8.0)),
    obstacles=sane_or([(5.0, 5.0, 1.0)]),
    arena=sane_or((0.0, 0.0, 10.0, 10.0)),
    setting=st.sampled_from([*SETTINGS, "horizn", "robot.v_max", ""]),
    value=anything,
    with_setting=st.booleans(),
)
def test_plan_path(start, goal, obstacles, arena, setting, value, with_setting):
    extra = {setting: value} if with_setting else {}
    p = outcome(lambda: linmpc.plan_path(start, goal, obstacles, arena=arena, **extra))
    if p is not None:
        assert np.isfinite(p.reference.states).all()


@FUZZ
@given(
    state=sane_or(np.array([0.0, 0.0, 0.0])),
    t=sane_or(0.0, st.one_of(numbers, junk)),
    obstacles=sane_or(None),
)
def test_step(tracker, state, t, obstacles):
    result = outcome(lambda: tracker.step(state, t, obstacles))
    if result is not None:
        u, _ = result
        cfg = tracker.config
        assert np.isfinite(u).all()
        assert abs(u[0]) <= cfg.v_max + 1e-9 and abs(u[1]) <= cfg.w_max + 1e-9


@FUZZ
@given(
    times=sane_or(np.array([0.0, 0.1, 0.2])),
    states=sane_or(np.zeros((3, 3))),
    controls=sane_or(np.zeros((2, 2))),
    samples=sane_or(None),
    sample_times=sane_or(None),
)
def test_from_log(paper, times, states, controls, samples, sample_times):
    result = outcome(
        lambda: linmpc.from_log(
            paper, times, states, controls, samples=samples, sample_times=sample_times
        )
    )
    if result is not None:
        assert result.result()["collisions"] >= 0


RUN_LENGTHS = [0.3, 1.0, 0.0, -1.0, 1e9, 1e300, float("nan"), float("inf"), "1", [1.0], True]
SUBSTEPS = [1, 3, 0, -1, 2.5, "3", True, None, 10**9, np.int64(2)]


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(max_time=st.sampled_from(RUN_LENGTHS), substeps=st.sampled_from(SUBSTEPS))
def test_simulate(paper, max_time, substeps):
    extra = {} if substeps is None else {"substeps": substeps}
    run = outcome(lambda: linmpc.simulate(paper, max_time=max_time, **extra))
    if run is not None:
        assert np.isfinite(run.states).all() and run.result()["collisions"] >= 0


@FUZZ
@given(state=anything, control=anything, dt=sane_or(0.1))
def test_the_unicycle_motions(state, control, dt):
    for motion in (euler_step, exact_step):
        after = outcome(lambda m=motion: m(state, control, dt))
        if after is not None:
            assert np.isfinite(after).all()


@FUZZ
@given(
    v=sane_or(1.0),
    w=sane_or(0.5),
    track=sane_or(0.4),
    radius=sane_or(0.1),
    name=sane_or("diffdrive", junk),
    options=st.dictionaries(st.sampled_from(["wheel_base", "wheel_speed_max", "x"]), junk),
    pose=anything,
)
def test_the_wheels_and_the_models(v, w, track, radius, name, options, pose):
    for convert in (wheel_speeds, body_velocity):
        pair = outcome(lambda c=convert: c(v, w, track, radius))
        if pair is not None:
            assert np.isfinite(pair).all()
    model = outcome(lambda: make_model(name, **options))
    if model is not None:
        state = outcome(lambda: model.initial_state(pose))
        assert state is None or np.isfinite(state).all()
