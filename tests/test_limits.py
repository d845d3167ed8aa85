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
