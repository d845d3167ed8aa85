"""Sizes bounded before any work, inputs never overwritten, angles wrapped (docs/scenario-format.md,
"Limits"): each hostile input is refused at once with one line naming the field, never a hang,
a MemoryError or a wrong answer. The runs go through a subprocess with a time cap, so that a
regression fails rather than hangs the suite."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import linmpc
from linmpc import ConfigError, Reference, ScenarioError

BASE = """
name = "h"
[arena]
width = 10.0
height = 10.0
[start]
x = 1.0
y = 1.0
{start}
[goal]
x = 8.0
y = 8.0
{more}
"""


def _write(tmp_path: Path, start: str = "", more: str = "", name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(BASE.format(start=start, more=more))
    return path


def _cli(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``linmpc ARGS`` in a fresh process, capped at 60 s."""
    code = "import sys; from linmpc.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=60,
    )


@pytest.mark.parametrize(
    ("more", "words"),
    [
        ("[mpc]\ndt = 1e-7", r"sim\.max_time 120 s at mpc\.dt 1e-07 s is 1\.2e\+09 control steps"),
        ("[mpc]\nobstacle_slots = 100000", r"obstacle_slots must be <= 256"),
        ("[sim]\nmax_time = 1e9", r"control steps, above the cap of 200000"),
    ],
)
def test_a_size_beyond_its_bound_is_refused_before_any_work(tmp_path, more, words):
    out = _cli("run", _write(tmp_path, more=more), "--no-plots", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert re.search(words, out.stderr), out.stderr


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_no_scenario_file(tmp_path):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    out = _cli("run", fifo, "--no-plots", cwd=tmp_path)
    assert out.returncode == 2 and "not a regular file" in out.stderr


def test_a_heading_is_taken_as_an_angle(tmp_path):
    """``start.theta = 1e300`` is an angle like any other: wrapped into [-pi, pi], the robot
    turns and arrives within its limits (before, adding w dt changed nothing, and it left the
    arena). A heading within [-pi, pi] is kept as given, pi included."""
    for given, kept in (
        ("1e300", None),
        ("-7.0", -7.0 + 2 * math.pi),
        ("3.141592653589793", math.pi),
    ):
        sc = linmpc.load_scenario(_write(tmp_path, start=f"theta = {given}"))
        assert -math.pi <= sc.start[2] <= math.pi
        assert kept is None or sc.start[2] == pytest.approx(kept, abs=1e-12)
    sc = linmpc.load_scenario(_write(tmp_path, start="theta = 1e300"))
    res = linmpc.simulate(linmpc.plan(sc)).result()
    assert res["reached_goal"] and res["limit_violation"] == 0.0


def test_an_output_never_overwrites_an_input(tmp_path):
    scenario = _write(tmp_path)
    before = scenario.read_text()
    for flag in ("--json", "--animate"):
        out = _cli("run", scenario, flag, scenario, "--no-plots", cwd=tmp_path)
        assert out.returncode == 2 and "that is the input file" in out.stderr, out.stderr
    out = _cli("bench", scenario, "--json", tmp_path / "s.toml", cwd=tmp_path)
    assert out.returncode == 2 and "that is the input file" in out.stderr
    assert scenario.read_text() == before


def test_an_output_never_overwrites_the_map_a_scenario_reads(tmp_path):
    pytest.importorskip("yaml")
    from linmpc.scenarios.files import scenario_dir

    yaml_file = scenario_dir() / "maps" / "warehouse.yaml"
    before = yaml_file.read_bytes()
    out = _cli("run", "warehouse", "--json", yaml_file, "--no-plots", cwd=tmp_path)
    assert out.returncode == 2 and "that is the input file" in out.stderr
    assert yaml_file.read_bytes() == before


def test_a_map_that_reaches_beyond_the_coordinates_bound_is_refused(tmp_path):
    """An 80 px map at 1e5 m a pixel would be an 8000 km arena (it hung)."""
    pytest.importorskip("PIL")
    from PIL import Image

    Image.fromarray(np.full((80, 80), 254, dtype=np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 100000.0\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    path = _write(tmp_path, more="")
    path.write_text(path.read_text().replace("width = 10.0\nheight = 10.0", 'map = "m.yaml"'))
    with pytest.raises(ScenarioError, match=r"reaches beyond 1e\+06 m of 0"):
        linmpc.load_scenario(path)


def test_a_reference_too_long_for_its_samples_is_refused():
    with pytest.raises(ConfigError, match=r"steps of dt = 1e-07 s, above the cap"):
        Reference.from_path([[0.0, 0.0], [10.0, 0.0]], 1e-7)
    with pytest.raises(ConfigError, match=r"m long, more than the 1000000 samples"):
        Reference.from_path([[0.0, 0.0], [1e5, 0.0]], 0.1)


def test_figure_and_frame_sizes_are_bounded_before_the_run(tmp_path):
    """``--dpi 100000`` ran out of memory after result.json was written; now it, a huge
    animation width or dpi, and the Python API's, are refused before any work."""
    scenario = _write(tmp_path)
    for args in (
        ["--dpi", "100000"],
        ["--no-plots", "--animate", "a.gif", "--animate-width", "100000"],
        ["--no-plots", "--animate", "a.gif", "--animate-dpi", "601"],
    ):
        out = _cli("run", scenario, "--json", "r.json", *args, cwd=tmp_path)
        assert out.returncode == 2 and "must be at most" in out.stderr, out.stderr
        assert not (tmp_path / "r.json").exists()
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from linmpc.viz.animation import check_frame
    from linmpc.viz.plots import save_figure

    with pytest.raises(ConfigError, match="width must be a whole number from 320 to 3840"):
        check_frame(100_000, 100)
    with pytest.raises(ConfigError, match="dpi must be a whole number from 10 to 600"):
        check_frame(1024, 100_000)
    fig = plt.figure()
    with pytest.raises(ConfigError, match="figure dpi must be a whole number from 1 to 600"):
        save_figure(fig, tmp_path / "f.png", dpi=100_000)
    plt.close(fig)
    assert not (tmp_path / "f.png").exists()


def test_a_sweep_of_too_many_runs_is_refused_before_any_is_made(tmp_path):
    """10^8 generated scenarios, a grid of 10^6 settings, or a product beyond 100 000 runs:
    refused in well under a second (a sweep of 10^8 runs ran out of memory)."""
    import time

    from linmpc.experiments.sweep import tasks_from

    cases = {
        "sweep.generated.count": {"sweep": {"generated": {"count": 10**8}}},
        "the [grid]'s product": {
            "sweep": {"scenarios": ["uturn"]},
            "grid": {"mpc.horizon": list(range(1, 1001)), "mpc.energy_weight": [0.1] * 1000},
        },
        "the runs": {
            "sweep": {"scenarios": ["uturn"], "horizons": list(range(1, 1001))},
            "grid": {"mpc.energy_weight": [float(i) for i in range(101)]},
        },
    }
    for what, data in cases.items():
        started = time.perf_counter()
        with pytest.raises(ScenarioError, match=rf"s\.toml: {re.escape(what)}.* at most 100000"):
            tasks_from(data, source="s.toml")
        assert time.perf_counter() - started < 5.0  # refused, not built
    assert len(tasks_from({"sweep": {"scenarios": ["uturn"], "horizons": [10, 20]}})) == 2


def test_one_step_takes_a_bounded_number_of_obstacles():
    """10^6 discs handed to one step ran past 120 s; more than 10 000 (as an array, a list or
    an endless iterator) are refused, and a prebuilt ObstacleSet (a map's boxes) is not."""
    import itertools

    from linmpc import Circle, LTVTracker, ObstacleSet, Reference

    ref = Reference.from_path([[0, 0], [10, 0]], dt=0.1, start_heading=0.0)
    tracker = LTVTracker(ref)
    far = [50.0, 50.0, 0.3]
    for obstacles in (
        np.tile(far, (10_001, 1)),
        [Circle(*far)] * 10_001,
        itertools.repeat(Circle(*far)),
    ):
        with pytest.raises(ConfigError, match="more than 10000 given to one step"):
            tracker.step(np.zeros(3), 0.0, obstacles)
    _, record = tracker.step(np.zeros(3), 0.0, np.tile(far, (10_000, 1)))
    assert record.status == "solved"
    _, record = tracker.step(np.zeros(3), 0.1, ObstacleSet(np.tile(far, (20_000, 1))))
    assert record.status == "solved"
