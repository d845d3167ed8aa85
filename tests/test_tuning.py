"""The tests behind the tuned constants: each fails when the constant it names is switched off or
moved to a bad value (docs/benchmarks/tuning.md lists every tuned constant, the mutation that was
tried, and the test that caught it; the constants not named here are caught by the tests of
their own modules).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cases import hard_cases
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from linmpc import Reference
from linmpc.constraints.detour import detour
from linmpc.constraints.regions import Corridor
from linmpc.control.config import MPCConfig
from linmpc.control.guide import Guide
from linmpc.control.safety import safe_input
from linmpc.experiments.tasks import Task
from linmpc.models import Unicycle
from linmpc.obstacles import Box, Circle, ObstacleSet
from linmpc.reference.progress import Progress
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

INFLATION = 0.53  # a 0.5 m robot and its margin
PROGRESS = {"mpc.reference": "progress"}


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("corridor", {}),
        ("corridor", PROGRESS),
        ("corridor_surprise", PROGRESS),
        ("diagonal", PROGRESS),
        ("warehouse", PROGRESS),
    ],
)
def test_the_step_drives_corridors_bends_and_a_depot_to_their_goals(name, overrides):
    """The progress reference through a corridor's entrance, round a surprise, along a diagonal
    and through a depot, at N = 20, and the time reference down the corridor. Guards
    ``HELD_STEPS`` (off: the robot waits at the corridor's entrance for good), ``TURN_SHARE``
    (0.1: too slow round the bends to arrive), ``SMOOTHING`` (0: a hook the grid search leaves
    parks the robot) and ``STAGE1_AIM`` (0.3 m: stage 1 pushed off the walls)."""
    res = Task(name, name, "ltv:osqp", 20, overrides).run()[1]
    assert res["reached_goal"] and res["collisions"] == 0, res["termination"]


def test_a_disc_coming_head_on_is_passed_with_the_prediction_grown():
    """``PREDICTION_GROWTH``: a disc coming head-on is passed, wider for the growth of its
    predicted radius (docs/benchmarks/tuning.md gives the crowds that set it)."""
    task = Task("head_on_10", hard_cases()["head_on_10"], "ltv:osqp", 20)
    grown = task.run()[1]
    plain = Task(task.key, task.scenario, "ltv:osqp", 20, {"mpc.prediction_growth": 0.0}).run()[1]
    assert grown["reached_goal"] and grown["collisions"] == 0
    assert grown["min_clearance_m"] > plain["min_clearance_m"]


@settings(max_examples=25, deadline=None)
@given(st.floats(0.3, 1.5), st.floats(-0.3, 0.3), st.floats(5.0, 15.0))
def test_a_way_round_leaves_the_path_about_a_metre_before_the_obstacle(r, dy, x):
    """``LEAD``: the way round an obstacle on the path takes in clear path before and after
    it, so the robot leaves the path gently, not in a hook at the obstacle (0.5 m: it leaves
    some 0.7 m before the grown disc)."""
    assume(abs(dy) <= r - 0.05)
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    found = detour(path, ObstacleSet([Circle(x, dy, r)]), INFLATION, (-2.0, -8.0, 22.0, 8.0))
    off = found.path[np.abs(found.path[:, 1]) > 0.01]
    edge = np.sqrt((r + INFLATION) ** 2 - dy**2)  # where the path meets the grown disc
    assert x - edge - off[0, 0] >= 0.9 and off[-1, 0] - (x + edge) >= 0.9


def test_a_gap_a_cell_wider_than_the_robot_needs_is_found():
    """``GRID``: the local search's cells are fine enough to find a gap 0.1 m wider than the
    robot needs (its inflation on both sides; ``ROOM`` is a preference, not a filter), off the
    path (0.4 m cells: the way is taken for sealed)."""
    width = 2 * 0.33 + 0.1
    centre = 1.37
    wall = [Box(9.5, -6.0, 10.5, centre - width / 2), Box(9.5, centre + width / 2, 10.5, 6.0)]
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    found = detour(path, ObstacleSet(wall), 0.33, (-2.0, -6.0, 22.0, 6.0))
    assert found.sides, "the gap was not found"
    through = found.path[np.abs(found.path[:, 0] - 10.0) < 0.5]
    assert np.abs(through[:, 1] - centre).max() < width / 2


def test_the_way_round_keeps_its_room_where_there_is_room():
    """``ROOM`` and ``CRAMPED``: round a disc on the path in the open, the way keeps the
    robot's inflation and ``ROOM`` off it; between two boxes with less room than that (but
    room for the robot), it passes the gap down its middle."""
    from linmpc.constraints.detour import ROOM

    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    disc = ObstacleSet([Circle(10.0, 0.0, 0.5)])
    found = detour(path, disc, 0.33, (-2.0, -6.0, 22.0, 6.0))
    d = np.hypot(found.path[:, 0] - 10.0, found.path[:, 1]) - 0.5
    assert d.min() >= 0.33 + ROOM - 0.08  # the local grid's rounding
    width = 2 * 0.33 + 0.15  # room for the robot, not for ROOM on both sides
    gap = [Box(9.5, -6.0, 10.5, -width / 2), Box(9.5, width / 2, 10.5, 6.0), Circle(5.0, 0, 0.3)]
    through = detour(path, ObstacleSet(gap), 0.33, (-2.0, -6.0, 22.0, 6.0)).path
    at = through[np.abs(through[:, 0] - 10.0) < 0.5]
    assert np.abs(at[:, 1]).max() < 0.08  # down the middle: the most room there is


def test_a_region_between_two_walls_and_a_disc_keeps_all_three_out():
    """``MAX_PLANES``: a region may take as many lines as the obstacles round its piece need
    (1: only the nearest is kept out)."""
    static = ObstacleSet(
        [Box(0.0, 1.2, 12.0, 2.0), Box(0.0, -2.0, 12.0, -1.2), Circle(6.5, 0.85, 0.2)]
    )
    corridor = Corridor(np.array([[0.0, 0.0], [12.0, 0.0]]), static, 0.3)
    j = int(np.argmin(np.hypot(*(0.5 * (corridor.starts + corridor.ends) - [6.3, 0.0]).T)))
    corridor.build(np.array([j]))
    n, b = corridor.normals[j], corridor.offsets[j]
    used = np.isfinite(b)
    rng = np.random.default_rng(1)
    box = corridor.boxes[j]
    pts = rng.uniform(box[:2], box[2:], size=(20000, 2))
    inside = pts[(pts @ n[used].T >= b[used]).all(axis=1)]
    assert len(inside) > 100
    assert static.least_clearance(inside, np.zeros(len(inside))).min() >= 0.3 - 1e-6


def test_a_stage_just_behind_a_joint_takes_the_next_piece():
    """``TIE``: a plan parked at the end of a piece, a centimetre short of its joint (round-off,
    or the last stage's braking), takes the next piece's region, which leads on, not the last
    one's, which may end in a wall there (0: it stays on the piece that ends)."""
    corridor = Corridor(np.array([[0.0, 0.0], [5.0, 0.0]]), ObstacleSet(), INFLATION)
    short = corridor.ends[0] - [0.01, 0.0]
    assert corridor.assign(short[None], 0, 10)[0] == 1


def _safe(offset: float, steps_u: float = 1.0) -> np.ndarray:
    """The unicycle at the origin heading +x, 0.1 s steps, asked to drive at ``steps_u`` m/s
    with a hard cut ``x_1 <= offset``; braking stops it."""
    hard = (np.array([[-1.0, 0.0]]), np.array([-offset]))
    s, u, brake = np.zeros(3), np.array([steps_u, 0.0]), np.zeros(2)
    return safe_input(Unicycle(), 0.1, hard, s, u, brake)


def test_an_input_that_breaks_a_hard_cut_is_cut_back_to_the_blend_that_keeps_it():
    """``SAFE_TOLERANCE`` and ``SAFE_STEPS``: an input that would take the robot 1 cm past a hard
    stage-1 cut is replaced by the blend with braking that just keeps it, to a millimetre (a
    tolerance of 0.3 m keeps the input; one bisection step brakes it to half)."""
    v = float(_safe(0.09)[0])  # 1 m/s for 0.1 s would go to x = 0.1
    assert 0.089 <= 0.1 * v <= 0.09


def test_solver_round_off_is_no_reason_to_cut_an_input_back():
    """``SAFE_TOLERANCE``: an input past a hard cut by a solver's round-off (10 um) is applied as
    it is (0: every such input is cut back)."""
    assert float(_safe(0.1 - 1e-5)[0]) == 1.0


def test_at_a_u_turn_the_path_speed_target_keeps_a_share_of_the_cruise():
    """``BEND_FLOOR``: at a kink the bend's cap on the path speed's target goes to nothing; the
    floor keeps a share of the cruise speed, so the progress planned never stops at the kink
    (0: the target falls to a tenth of the cruise)."""
    path = np.array([[0.0, 0.0], [4.0, 0.0], [0.5, 0.02]])
    prog = Progress(20, 0.1, 1.0, 1.5)
    prog.use(path, lambda: path, 0.0)
    targets = []
    for x in np.linspace(2.0, 3.9, 12):
        window = prog.window(np.array([x, 0.0]), 0.0, 1.0, False)
        targets.append(window.target.min())
    assert min(targets) >= 0.25


def test_the_projection_follows_a_robot_pushed_back():
    """``BACK``: the robot's progress is searched for behind its last projection too, so a robot
    pushed back (by a surprise, by its own reversing) is found where it is (0: its progress is
    held where it was)."""
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    prog = Progress(20, 0.1, 1.0, 1.5)
    prog.use(path, lambda: path, 0.0)
    first = prog.window(np.array([3.0, 0.0]), 0.0, 1.0, False)
    prog.adopt(first.theta)
    again = prog.window(np.array([2.4, 0.0]), 0.0, 1.0, True)
    assert again.theta[0] == pytest.approx(2.4, abs=1e-9)


def test_a_robot_held_short_of_the_path_s_end_does_not_count_as_at_it():
    """``END``: a robot at rest half a metre short of the end of the path (an obstacle in front
    of it, say) is not at the end, and gets no fresh reference from where it stands (1 m: it
    counts as at the end, and is sent off on a re-approach)."""
    ref = Reference.from_path([[0.0, 0.0], [10.0, 0.0]], 0.1, start_heading=0.0)
    guide = Guide(ref, MPCConfig(dt=0.1, reference="progress"))
    short = np.array([9.5, 0.0, 0.0])
    for k in range(40):  # 4 s at rest there, twice the settling time
        t = 0.1 * k
        guide.choose(short, t)
        guide.window(short, t, ObstacleSet(), k > 0)
        guide.progress.adopt(guide.progress.theta + np.zeros(21))  # a plan that stands still
        guide.settle(short, t, np.zeros(2))
    assert not guide.choose(short, 4.0) and guide.in_use is ref


NAVIGATION = """
name = "beside"
[arena]
width = 20.0
height = 10.0
resolution = 0.1
[robot]
radius = 0.5
[start]
x = 2.0
y = 5.0
[goal]
x = 18.0
y = 5.0
[[surprises]]
x = {x}
y = {y}
radius = {r}
appear_at = 1.0
[navigation]
replan = "blocked"
[sim]
max_time = 40.0
"""


def _replans(tmp_path: Path, x: float, y: float, r: float) -> int:
    path = tmp_path / "beside.toml"
    path.write_text(NAVIGATION.format(x=x, y=y, r=r))
    run = simulate(plan(load_scenario(path)))
    assert run.reached_goal and run.collisions == 0
    return int(run.replans)


def test_an_obstacle_beside_the_path_blocks_nothing(tmp_path):
    """``_BLOCK_MARGIN`` (the navigator's): a surprise that leaves the robot 0.3 m beside the
    path calls for no replan (1 m: it does)."""
    assert _replans(tmp_path, 9.0, 5.0 + 0.5 + 0.4 + 0.3, 0.4) == 0


def test_a_small_obstacle_between_the_path_s_samples_blocks_it(tmp_path):
    """``_PATH_SAMPLE`` (the navigator's): the path ahead is checked at samples close enough that
    a small surprise on it, between two of them, is seen to block it (2 m apart: it is not)."""
    assert _replans(tmp_path, 9.0, 5.0, 0.1) >= 1


def test_a_corner_at_cruise_is_rounded_not_stopped_at():
    """``_MIN_ARC_RADIUS`` (the timed reference's): a right-angled corner at the default speed
    and turn rate is rounded with an arc and driven through without stopping (5 m: every such
    corner is a stop and a turn on the spot)."""
    ref = Reference.from_path([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], 0.1, start_heading=0.0)
    t = np.arange(len(ref.inputs)) * ref.dt
    cruising = (t > 4.0) & (t < ref.duration - 4.0)
    assert ref.inputs[cruising, 0].min() >= 0.2  # the arc's own turn-rate cap: 0.29 m/s


def test_a_rounded_corner_is_a_circular_arc_to_a_centimetre():
    """``_DS`` (the timed reference's): the dense samples a reference is read from lie close
    enough together that its rounded corner is the arc, not its chords (1 m samples: a chord
    strays 4 cm inside it)."""
    ref = Reference.from_path([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], 0.1, start_heading=0.0)
    xy = ref.states[:, :2]
    corner = xy[(xy[:, 0] < 10.0 - 1e-6) & (xy[:, 1] > 1e-6)]  # off both straight segments
    assert len(corner) >= 5
    # The arc is tangent to both segments, its centre at (10 - r, r): each point's own r.
    a, b = 10.0 - corner[:, 0], corner[:, 1]  # r^2 - 2 r (a + b) + a^2 + b^2 = 0
    r = float(np.median((a + b) + np.sqrt(2.0 * a * b)))
    dist = np.hypot(corner[:, 0] - (10.0 - r), corner[:, 1] - r)
    assert np.abs(dist - r).max() < 0.01


def test_a_squeeze_between_discs_is_left_for_the_way_with_room():
    """``CRAMPED``: on ``diagonal`` (a slalom of discs) the way round keeps its room and the
    robot arrives in 67 s; at 4, 10 or 20 it squeezed between two discs and took 109 s."""
    res = Task("diagonal", "diagonal", "ltv:osqp", 20).run()[1]
    assert res["reached_goal"] and res["collisions"] == 0
    assert res["time_to_goal_s"] < 80.0, res["time_to_goal_s"]
