"""The command line and scenario files: the demo, determinism, the JSON contract, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linmpc.cli import main, paper_scenario_path
from linmpc.scenarios.files import scenario_dir
from linmpc.sim.metrics import RESULT_KEYS, TIMING_KEYS

GOOD = """
name = "tiny"
[arena]
width = 20.0
height = 12.0
[start]
x = 2.0
y = 2.0
theta = 0.0
[goal]
x = 17.0
y = 9.0
[[obstacles]]
x = 9.0
y = 5.0
radius = 1.5
[[rectangles]]
x0 = 12.0
y0 = 0.0
x1 = 13.0
y1 = 6.0
[[surprises]]
on_path = 0.3
radius = 0.6
[sim]
max_time = 60.0
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_run_writes_complete_deterministic_json(tmp_path, capsys):
    scen = write(tmp_path, GOOD)
    results = []
    for i in range(2):
        out = tmp_path / f"r{i}.json"
        code, stdout, err = run_cli(["run", scen, "--json", out, "--no-plots"], capsys)
        assert code == 0, err
        assert "tiny" in stdout
        results.append(json.loads(out.read_text()))
    a, b = results
    assert list(a) == list(RESULT_KEYS)
    assert a["replan_time_ms"] is None  # no replans
    # A wall-clock count (a step that took longer than dt): its value is the machine's load.
    assert isinstance(a["missed_periods"], int) and a["missed_periods"] >= 0
    for key in TIMING_KEYS:
        if key.endswith("_ms") and key != "replan_time_ms":
            assert set(a[key]) == {"median", "p95", "max"}
        a.pop(key), b.pop(key)
    assert a["termination"] == "reached" and a["replans"] == 0 and a["errors"] == {}
    assert len(a["final_state"]) == 3 and "numpy" in a["versions"]
    assert a == b
    assert a["reached_goal"] is True
    assert a["collisions"] == 0
    assert a["min_clearance_m"] >= 0.0
    assert a["limit_violation"] == 0.0
    assert a["max_abs_v"] <= 2.0 and a["max_abs_w"] <= 0.7853981633974483
    assert a["controller"] == "ltv" and a["solver"] == "osqp" and a["horizon"] == 20
    assert (
        sum(
            v
            for k, v in a["status_counts"].items()
            if k in ("solved", "inaccurate", "infeasible", "failed")
        )
        == a["steps"]
    )


def test_mpc_table_sets_formulation_deadline_and_solver_options(tmp_path, capsys):
    scen = write(
        tmp_path,
        GOOD
        + '[mpc]\nformulation = "condensed"\ntime_limit = 0.5\nsolver_options = {max_iter = 300}\n',
    )
    out = tmp_path / "r.json"
    code, _, err = run_cli(["run", scen, "--json", out, "--no-plots"], capsys)
    assert code == 0, err
    res = json.loads(out.read_text())
    assert res["reached_goal"] and res["errors"] == {}


def test_run_options(tmp_path, capsys):
    scen = write(tmp_path, GOOD)
    out = tmp_path / "r.json"
    code, _, err = run_cli(
        [
            "run",
            scen,
            "--json",
            out,
            "--horizon",
            "12",
            "--solver",
            "qpsolvers:osqp",
            "--out",
            tmp_path / "figs",
        ],
        capsys,
    )
    assert code == 0, err
    res = json.loads(out.read_text())
    assert res["horizon"] == 12 and res["solver"] == "qpsolvers:osqp"
    for name in (
        "fig2_path.png",
        "fig4_trajectory.png",
        "fig7_8_velocities.png",
        "fig9_energy.png",
        "fig10_error.png",
        "fig_horizon.png",
        "result.json",
    ):
        assert (tmp_path / "figs" / name).stat().st_size > 0


def test_demo_reaches_the_goal(tmp_path, capsys, monkeypatch):
    """Without --out, demo writes where ``run paper`` would: linmpc-out/paper."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(["demo", "--no-plots"], capsys)
    assert code == 0, err
    res = json.loads((tmp_path / "linmpc-out" / "paper" / "result.json").read_text())
    assert res["scenario"] == "paper" and res["reached_goal"] and res["collisions"] == 0
    assert "tracking RMSE" in out


def test_solvers_lists_native_and_generic(capsys):
    code, out, _ = run_cli(["solvers"], capsys)
    assert code == 0
    assert "osqp" in out and "native" in out and "qpsolvers:NAME" in out


BAD = [
    ("not toml [[[", "not valid TOML"),
    (GOOD.replace("[start]\nx = 2.0\ny = 2.0\ntheta = 0.0\n", ""), r"missing \[start\]"),
    (GOOD.replace("width = 20.0", 'width = "wide"'), "arena.width must be a number"),
    (GOOD.replace("width = 20.0", "width = nan"), "arena.width must be finite"),
    (GOOD.replace("radius = 1.5", "radius = -1.5"), r"obstacles\[0\].radius must be > 0"),
    (GOOD + "[mpc]\nhorizon = 0\n", "mpc.horizon must be >= 1"),
    (GOOD + '[mpc]\nsolver = "nosuch"\n', "unknown or uninstalled solver 'nosuch'"),
    (
        GOOD.replace("x = 2.0\ny = 2.0", "x = 9.0\ny = 5.0"),
        r"start \(9, 5\) is inside obstacles\[0\]",
    ),
    (GOOD.replace("x = 17.0", "x = 25.0"), r"goal \(25, 9\) is outside"),
    (GOOD.replace("x = 2.0\ny = 2.0", "x = -1.0\ny = 2.0"), r"start \(-1, 2\) is outside"),
    (GOOD + "[[rectangles]]\nx0 = 14.0\ny0 = 0.0\nx1 = 15.0\ny1 = 12.0\n", "unreachable"),
    (GOOD.replace("[goal]", "[goal]\ncolour = 1"), "unknown key goal.colour"),
    (GOOD.replace("width = 20.0", "width = true"), "arena.width must be a number"),
    (GOOD.replace("on_path = 0.3", "on_path = 1.5"), r"surprises\[0\].on_path must be in"),
    (GOOD + "[mpc]\nturn_cuts = 1\n", "mpc.turn_cuts must be true or false"),
    (GOOD + '[mpc]\nlinearize = "sideways"\n', "mpc.linearize must be"),
    (GOOD + "[mpc]\nstate_weights = [1.0, 2.0]\n", "mpc.state_weights must be a list of 3"),
    (GOOD + "[mpc]\ndt = 0.0\n", "mpc.dt must be > 0"),
    (GOOD + '[mpc]\nformulation = "dense"\n', "mpc.formulation must be one of"),
    (GOOD + "[mpc]\ntime_limit = 0.0\n", "mpc.time_limit must be > 0"),
    (GOOD + "[mpc]\nsolver_options = 3\n", "mpc.solver_options must be a table"),
    (
        GOOD + "[mpc]\nsolver_options = {bogus = 1}\n",
        r"s\.toml: \[mpc\] solver .osqp. rejects solver_options\.bogus = 1",
    ),
    (GOOD + '[mpc]\nsolver = "piqp"\ntime_limit = 0.05\n', "cannot keep time_limit"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, text, message):
    import re

    scen = write(tmp_path, text)
    code, _, err = run_cli(["run", scen, "--no-plots"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert re.search(message, lines[0]), lines[0]
    assert "Traceback" not in err


def test_usage_errors_exit_2(tmp_path, capsys):
    assert run_cli(["run"], capsys)[0] == 2
    assert run_cli(["run", tmp_path / "missing.toml"], capsys)[0] == 2
    assert run_cli(["run", write(tmp_path, GOOD), "--horizon", "0"], capsys)[0] == 2
    assert run_cli(["frobnicate"], capsys)[0] == 2


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["run", "paper", "--solver", ""], "--solver: give a name, not an empty string"),
        (["run", "paper", "--solver", "  "], "--solver: give a name, not an empty string"),
        (["bench", "paper", "--controllers", ""], "--controllers: give a name"),
        (["demo", "--solver", ""], "--solver: give a name"),
        (["run", "paper", "--controller", "nmpc", "--solver", "osqp"], "drop --solver"),
    ],
)
def test_an_empty_or_mismatched_name_is_refused_not_the_default_run(tmp_path, capsys, args, words):
    code, _, err = run_cli([*args, "--out", tmp_path / "out"], capsys)
    assert code == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "out" / "result.json").exists()


@pytest.mark.parametrize("table", ["a,b\n1,2\n", ""])
def test_a_report_on_a_table_no_sweep_wrote_is_refused(tmp_path, capsys, table):
    path = tmp_path / "other.csv"
    path.write_text(table)
    code, out, err = run_cli(["sweep", "--report", path, "--out", tmp_path / "figs"], capsys)
    assert code == 2 and ("no rows" in err or "lacks the columns" in err)
    assert out == "" and not (tmp_path / "figs").exists()


def test_console_script_and_paper_file():
    assert paper_scenario_path().is_file()
    proc = subprocess.run(
        [sys.executable, "-m", "linmpc.cli", "solvers"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0 and "osqp" in proc.stdout


def test_import_stays_light():
    code = (
        "import sys, linmpc; heavy = [m for m in ('qpsolvers', 'matplotlib', 'casadi', "
        "'planners', 'linmpc.sim.loop', 'piqp', 'proxsuite') if m in sys.modules]; print(heavy)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def test_run_nmpc_controller(tmp_path, capsys):
    pytest.importorskip("casadi")
    from linmpc.scenarios.files import scenario_dir

    out = tmp_path / "n.json"
    code, stdout, err = run_cli(
        ["run", scenario_dir() / "uturn.toml", "--controller", "nmpc", "--json", out, "--no-plots"],
        capsys,
    )
    assert code == 0, err
    res = json.loads(out.read_text())
    assert res["controller"] == "nmpc" and res["solver"] == "ipopt" and res["reached_goal"]
    assert "nmpc:ipopt" in stdout


def test_every_suite_scenario_loads_and_plans():
    from linmpc.scenarios.files import load_scenario, scenario_dir
    from linmpc.scenarios.planning import plan

    files = sorted(scenario_dir().glob("*.toml"))
    assert len(files) >= 8
    for f in files:
        p = plan(load_scenario(f))
        assert p.reference.duration > 0 and p.path_length > 0


def test_version(capsys):
    import linmpc

    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and out.strip() == f"linmpc {linmpc.__version__}"


def test_shipped_scenarios_load_by_name():
    from linmpc.errors import ScenarioError
    from linmpc.scenarios.files import load_scenario, scenario_dir, shipped_scenarios

    names = shipped_scenarios()
    assert "paper" in names and names == sorted(p.stem for p in scenario_dir().glob("*.toml"))
    sc = load_scenario("paper")
    assert sc.name == "paper" and sc.source.endswith("paper.toml")
    with pytest.raises(ScenarioError, match=r"nosuch: no such file, .*shipped: .*paper"):
        load_scenario("nosuch")
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario("nosuch.toml")  # a path, not a name: the file's error


@pytest.mark.parametrize("flag", ["--json", "--out"])
def test_unwritable_output_is_refused_before_the_run(tmp_path, capsys, flag):
    scen = write(tmp_path, GOOD)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code, out, err = run_cli(
        ["run", scen, flag, blocker / "inside" / "r.json", "--no-plots"], capsys
    )
    assert code == 2 and out == ""  # nothing ran
    assert err.startswith(f"linmpc: error: {flag} ") and "cannot write there" in err
    assert len(err.strip().splitlines()) == 1


def test_result_file_takes_the_users_umask(tmp_path, capsys):
    import os
    import stat

    scen = write(tmp_path, GOOD)
    old = os.umask(0o022)
    try:
        code, _, err = run_cli(["run", scen, "--json", tmp_path / "r.json", "--no-plots"], capsys)
    finally:
        os.umask(old)
    assert code == 0, err
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == 0o644


def test_plan_prints_the_path_and_writes_it(tmp_path, capsys):
    scen = write(tmp_path, GOOD)
    code, out, err = run_cli(["plan", scen, "--out", tmp_path / "p"], capsys)
    assert code == 0, err
    first = out.splitlines()[0]
    assert first.startswith("tiny: path ") and "narrowest clearance" in first and " ms" in first
    data = json.loads((tmp_path / "p" / "plan.json").read_text())
    assert data["scenario"] == "tiny" and data["path"][0] == [2.0, 2.0]
    assert data["path"][-1] == [17.0, 9.0]
    length = sum(
        ((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2) ** 0.5
        for a, b in zip(data["path"], data["path"][1:], strict=False)
    )
    assert data["path_length_m"] == pytest.approx(length)
    assert 0.0 <= data["min_clearance_m"] < 3.0 and data["plan_time_s"] > 0


def test_plan_of_an_unreachable_goal_is_exit_2(tmp_path, capsys):
    walled = GOOD + "[[rectangles]]\nx0 = 14.0\ny0 = 0.0\nx1 = 15.0\ny1 = 12.0\n"
    code, out, err = run_cli(["plan", write(tmp_path, walled)], capsys)
    assert code == 2 and out == "" and "unreachable" in err


def test_run_animates_the_run(tmp_path, capsys):
    pytest.importorskip("PIL")
    pytest.importorskip("matplotlib")
    from PIL import Image

    scen = write(tmp_path, GOOD)
    gif = tmp_path / "anim" / "run.gif"
    args = ["--animate", gif, "--animate-width", "1200", "--animate-stride", "3"]
    code, out, err = run_cli(["run", scen, "--no-plots", *args], capsys)
    assert code == 0, err
    assert f"animation: {gif}" in out
    with Image.open(gif) as im:
        assert im.n_frames > 20 and im.size[0] == 1200
        im.seek(0)
        first = np.asarray(im.convert("L"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"))
    assert (first != last).mean() > 0.001  # the robot moved


def test_animate_refuses_a_format_before_the_run(tmp_path, capsys):
    scen = write(tmp_path, GOOD)
    code, out, err = run_cli(["run", scen, "--animate", tmp_path / "a.avi"], capsys)
    assert code == 2 and out == "" and "a .gif or an .mp4" in err
    gif = tmp_path / "a.gif"
    for extra, message in (
        (["--animate-width", "400", "--animate-dpi", "100"], "leaves the map under 3 inches"),
        (["--animate-width", "300"], "width must be a whole number from 320 to 3840"),
        (["--animate-follow", "-1"], "must be metres >= 0"),
    ):
        code, out, err = run_cli(["run", scen, "--animate", gif, *extra], capsys)
        assert code == 2 and out == "" and message in err, err


def test_the_front_door_needs_one_import(tmp_path):
    import linmpc
    from linmpc.sim.metrics import RESULT_KEYS

    run = linmpc.simulate(linmpc.plan(linmpc.load_scenario("uturn")))
    text = run.summary()
    assert text.startswith("uturn: ltv:osqp N=20 reached the goal")
    data = run.to_json(tmp_path / "r.json")
    assert set(RESULT_KEYS) <= set(data) and data["reached_goal"]
    assert json.loads((tmp_path / "r.json").read_text())["steps"] == data["steps"]
    assert {"load_scenario", "plan", "simulate"} <= set(dir(linmpc))
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        linmpc.nosuch  # noqa: B018


def test_names_match_whatever_their_case_and_typos_get_a_suggestion(tmp_path, capsys):
    from linmpc.errors import SolverNotFound
    from linmpc.solvers import resolve

    assert resolve("OSQP") == resolve("osqp")
    with pytest.raises(SolverNotFound, match="did you mean 'osqp'"):
        resolve("osq")
    typo = GOOD.replace("[sim]", "[robot]\nradious = 0.3\n[sim]")
    code, _, err = run_cli(["run", write(tmp_path, typo), "--no-plots"], capsys)
    assert code == 2 and "did you mean 'robot.radius' for 'robot.radious'" in err


def test_debug_prints_the_traceback_of_an_internal_error(tmp_path, capsys, monkeypatch):
    import linmpc.cli as cli

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli, "run_scenario", broken)
    scen = write(tmp_path, GOOD)
    code, _, err = run_cli(["run", scen, "--no-plots"], capsys)
    assert code == 1 and err.strip() == "linmpc: internal error: RuntimeError: boom"
    code, _, err = run_cli(["--debug", "run", scen, "--no-plots"], capsys)
    assert code == 1 and "Traceback" in err and "boom" in err
    monkeypatch.setenv("LINMPC_DEBUG", "1")
    code, _, err = run_cli(["run", scen, "--no-plots"], capsys)
    assert "Traceback" in err


def test_bench_by_default_leaves_out_what_is_not_installed(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "casadi" else real(name, *a)
    )
    code, out, err = run_cli(["bench", write(tmp_path, GOOD), "--no-plots"], capsys)
    assert code == 0 and "left out nmpc:ipopt: CasADi is not installed" in err
    assert "| tiny | ltv:osqp |" in out and "nmpc" not in out.split("\n", 2)[-1]


def test_a_bad_solver_in_a_scenario_names_the_file_and_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((scenario_dir() / "uturn.toml").read_text() + '\n[mpc]\nsolver = "osqpp"\n')
    code, _, err = run_cli(["run", bad, "--no-plots"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"{bad}: mpc.solver: unknown solver 'osqpp'; did you mean 'osqp'?" in err
    assert "install" not in err  # a typo: no package to install


def test_run_writes_its_figures_to_a_default_folder(tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(["run", "uturn"], capsys)
    assert code == 0, err
    folder = tmp_path / "linmpc-out" / "uturn"
    assert (folder / "result.json").exists() and (folder / "fig4_trajectory.png").exists()
    assert "linmpc-out/uturn/fig4_trajectory.png" in out
    code, _, _ = run_cli(["run", "edge", "--no-plots"], capsys)
    assert code == 0 and not (tmp_path / "linmpc-out" / "edge").exists()


def test_plain_linmpc_prints_the_help_with_every_verb(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for verb in ("demo", "run", "plan", "bench", "sweep", "solvers", "scenarios"):
        assert verb in out


def test_scenarios_lists_each_shipped_name_first_on_its_line(capsys):
    from linmpc.scenarios.files import load_scenario, shipped_scenarios

    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines]
    assert names == shipped_scenarios() and len(names) >= 14
    assert all(len(line.split(maxsplit=1)) == 2 for line in lines)  # each says what it is
    assert load_scenario(names[0]).name == names[0]
    # A scenario that reads a map file says it needs the maps extra; the others need nothing.
    for line in lines:
        name = line.split()[0]
        on_map = load_scenario(name).map_grid is not None
        assert ("[maps] extra:" in line) == on_map, line


def test_a_scenario_name_never_decides_where_files_go(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for i, name in enumerate(["../../escape", "/tmp/absolute", "..", "a/b\\\\c"]):
        scen = work / f"s{i}.toml"
        scen.write_text(
            f'name = "{name}"\n[arena]\nwidth = 6.0\nheight = 6.0\n[start]\nx = 1.0\ny = 1.0\n'
            "[goal]\nx = 5.0\ny = 5.0\n[sim]\nmax_time = 2.0\n"
        )
        assert main(["run", str(scen)]) == 0
    written = {p for p in tmp_path.rglob("*") if p.is_file()} - set(work.glob("s*.toml"))
    assert written and all(p.is_relative_to(work / "linmpc-out") for p in written), written
    assert not Path("/tmp/absolute").exists()


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=60))
def test_a_safe_name_is_one_plain_file_name(name):
    from linmpc.scenarios.files import safe_name

    safe = safe_name(name)
    assert safe and "/" not in safe and "\\" not in safe and not safe.startswith(".")
    assert safe not in (".", "..") and len(safe) <= 100
    assert all(c.isascii() and (c.isalnum() or c in "._-") for c in safe)


def test_figures_in_the_format_and_dpi_asked_for(tmp_path, capsys):
    out = tmp_path / "f"
    assert main(["run", "uturn", "--out", str(out), "--format", "svg"]) == 0
    svgs = sorted(p.name for p in out.glob("*.svg"))
    assert "fig4_trajectory.svg" in svgs and not list(out.glob("*.png"))
    assert (out / "fig4_trajectory.svg").read_text().lstrip().startswith("<?xml")
    small, large = tmp_path / "small", tmp_path / "large"
    for folder, dpi in ((small, "50"), (large, "200")):
        assert main(["run", "uturn", "--out", str(folder), "--dpi", dpi]) == 0
    from PIL import Image

    width = {d: Image.open(d / "fig4_trajectory.png").size[0] for d in (small, large)}
    assert width[large] == pytest.approx(4 * width[small], rel=0.02)
    assert main(["run", "uturn", "--format", "tiff"]) == 2


def test_an_mp4_without_ffmpeg_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    import linmpc.experiments.tasks

    ran = []
    monkeypatch.setattr(linmpc.experiments.tasks, "run_one", lambda *a, **k: ran.append(a))
    code = main(["run", "uturn", "--no-plots", "--animate", str(tmp_path / "a.mp4")])
    assert code == 2 and ran == []
    assert "needs ffmpeg" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("[mpc]\nhorizon = 1001\n", r"mpc\.horizon must be <= 1000"),
        ("[mpc]\nhorizon = 9223372036854775807\n", r"mpc\.horizon must be <= 1000"),
        ("[[polygons]]\npoints = [[1e308, 0.0], [0.0, 1.0], [1.0, 1.0]]\n", "within 1e\\+06 m"),
        ("[[obstacles]]\nx = 3e7\ny = 1.0\nradius = 0.5\n", "within 1e\\+06 of 0"),
    ],
)
def test_sizes_that_cost_memory_or_time_are_bounded(tmp_path, capsys, extra, message):
    scen = tmp_path / "s.toml"
    scen.write_text("[start]\nx = 5.0\ny = 5.0\n[goal]\nx = 45.0\ny = 45.0\n" + extra)
    assert main(["run", str(scen), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(scen) in err
    assert __import__("re").search(message, err), err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("reference_speed = 100.0\n", r"reference_speed must be at most 0.9 robot.v_max \(1.8 m/s"),
        ('reference = "progress"\ncruise_speed = 2.5\n', r"cruise_speed must be at most robot"),
    ],
)
def test_speeds_the_robot_cannot_drive_are_refused(tmp_path, capsys, extra, message):
    scen = tmp_path / "s.toml"
    scen.write_text(
        "[robot]\nv_max = 2.0\n[start]\nx = 5.0\ny = 5.0\n[goal]\nx = 45.0\ny = 45.0\n[mpc]\n"
        + extra
    )
    assert main(["run", str(scen), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(scen) in err
    assert __import__("re").search(message, err), err
    key, value = extra.splitlines()[-1].split(" = ")
    from linmpc.errors import ScenarioError
    from linmpc.scenarios.files import load_scenario, override

    given = {"mpc.reference": "progress", f"mpc.{key}": float(value)}  # a sweep's settings
    with pytest.raises(ScenarioError, match=key):
        override(load_scenario("paper"), given)


def test_a_step_slower_than_its_period_is_a_warning():
    from linmpc.experiments.report import problems

    base = {k: 0 for k in RESULT_KEYS}
    slow = dict(base, scenario="s", controller="ltv", solver="osqp", dt=0.1, collisions=0)
    slow["step_time_ms"] = {"median": 225.0, "p95": 230.0, "max": 240.0}
    assert "the median step, 225.0 ms, is longer than the 100 ms period" in problems(slow)
    assert problems(dict(slow, step_time_ms={"median": 0.3, "p95": 1, "max": 2})) is None


def test_an_output_path_that_cannot_be_written_is_refused_before_the_run(capsys):
    for args in (["--json", "/sys/result.json"], ["--no-plots", "--animate", "/proc/x.gif"]):
        if not Path(args[-1]).parent.is_dir():
            pytest.skip("no /sys or /proc here")
        assert main(["run", "uturn", *args]) == 2
        err = capsys.readouterr().err
        assert "cannot write there" in err and len(err.strip().splitlines()) == 1


def test_rooms_are_there_after_a_plain_import():
    """``linmpc.sim`` and the other rooms load on first use (their modules import as usual), and
    a name that is none of them is an AttributeError."""
    code = (
        "import linmpc\n"
        "print(linmpc.scenarios.__name__, linmpc.control.__name__)\n"
        "import linmpc.scenarios.files\n"
        "print(len(linmpc.scenarios.files.shipped_scenarios()), hasattr(linmpc, 'nothing'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rooms, count = out.stdout.splitlines()
    assert rooms == "linmpc.scenarios linmpc.control"
    assert int(count.split()[0]) >= 14 and count.split()[1] == "False"


def test_help_and_version_load_no_numerics():
    """``linmpc --help`` and ``--version`` read their arguments first: neither numpy nor scipy
    (nor any solver) is imported for them, nor by a plain ``import linmpc``."""
    code = (
        "import sys, contextlib, io\n"
        "import linmpc\n"
        "from linmpc.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['--version']); main(['--help']); main([])\n"
        "print([m for m in ('numpy', 'scipy', 'osqp', 'planners') if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
