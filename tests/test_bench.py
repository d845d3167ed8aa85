"""linmpc bench: controller specs, the table, the JSON list, the comparison plots."""

from __future__ import annotations

import json

import pytest

from linmpc.cli import main
from linmpc.errors import ConfigError
from linmpc.experiments.report import results_table
from linmpc.scenarios.factory import ControllerSpec, parse_controllers
from linmpc.scenarios.files import scenario_dir
from linmpc.sim.metrics import RESULT_KEYS


def test_parse_controllers():
    specs = parse_controllers("ltv:osqp, ltv:qpsolvers:osqp,nmpc:ipopt")
    assert specs == [
        ControllerSpec("ltv", "osqp"),
        ControllerSpec("ltv", "qpsolvers:osqp"),
        ControllerSpec("nmpc", "ipopt"),
    ]
    for bad in ("osqp", "mpc:osqp", "nmpc:osqp", "", "ltv:"):
        with pytest.raises(ConfigError):
            parse_controllers(bad)


def test_suite_has_nine_scenarios():
    names = {p.stem for p in scenario_dir().glob("*.toml")}
    assert {
        "paper",
        "clutter",
        "corridor",
        "corridor_surprise",
        "crossing",
        "uturn",
        "edge",
        "diagonal",
        "warehouse",
    } <= names


def test_bench_cli(tmp_path, capsys):
    pytest.importorskip("casadi")
    scen = [scenario_dir() / "uturn.toml", scenario_dir() / "corridor.toml"]
    out = tmp_path / "bench.json"
    code = main(
        [
            "bench",
            *map(str, scen),
            "--controllers",
            "ltv:osqp,nmpc:ipopt",
            "--json",
            str(out),
            "--out",
            str(tmp_path / "plots"),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    results = json.loads(out.read_text())
    assert len(results) == 4
    for r in results:
        assert list(r) == list(RESULT_KEYS)
    assert {(r["scenario"], r["controller"]) for r in results} == {
        ("uturn", "ltv"),
        ("uturn", "nmpc"),
        ("corridor", "ltv"),
        ("corridor", "nmpc"),
    }
    assert "speed-up vs NMPC" in text and "1.0x" in text
    for name in ("uturn_trajectories.png", "uturn_inputs.png", "uturn_step_times.png"):
        assert (tmp_path / "plots" / name).stat().st_size > 0


def test_bench_bad_controller_exits_2(capsys):
    assert main(["bench", str(scenario_dir() / "uturn.toml"), "--controllers", "nmpc:osqp"]) == 2
    assert "Ipopt" in capsys.readouterr().err


def test_table_speedup_column():
    base = {k: 0 for k in RESULT_KEYS}
    rows = [
        dict(
            base,
            scenario="s",
            controller="nmpc",
            solver="ipopt",
            reached_goal=True,
            min_clearance_m=0.1,
            tracking_rmse_m=0.2,
            energy=1.0,
            step_time_ms={"median": 2.0, "p95": 3.0, "max": 4.0},
        ),
        dict(
            base,
            scenario="s",
            controller="ltv",
            solver="osqp",
            reached_goal=True,
            min_clearance_m=0.1,
            tracking_rmse_m=0.2,
            energy=1.0,
            step_time_ms={"median": 0.5, "p95": 1.0, "max": 2.0},
        ),
    ]
    table = results_table(rows)
    assert "| 4.0x |" in table and "| 1.0x |" in table


def test_interrupted_bench_keeps_its_runs_and_resumes(tmp_path, monkeypatch, capsys):
    import importlib

    runs = importlib.import_module("linmpc.experiments.tasks")
    real = runs.run_one
    calls = []
    interrupt_at = [3]  # the user presses Ctrl-C during the third run

    def counting(p, spec, horizon=None, time_limit=float("inf")):
        calls.append((p.scenario.name, spec.label))
        if len(calls) in interrupt_at:
            raise KeyboardInterrupt
        return real(p, spec, horizon, time_limit)

    monkeypatch.setattr(runs, "run_one", counting)
    scen = [str(scenario_dir() / "uturn.toml"), str(scenario_dir() / "edge.toml")]
    out = tmp_path / "bench.json"
    args = ["bench", *scen, "--controllers", "ltv:osqp,ltv:piqp", "--json", str(out)]
    args += ["--horizon", "8"]
    assert main(args) == 130  # interrupted
    assert "interrupted" in capsys.readouterr().err
    kept = json.loads(out.read_text())
    assert [(r["scenario"], r["solver"]) for r in kept] == [("uturn", "osqp"), ("uturn", "piqp")]

    calls.clear()
    interrupt_at.clear()
    assert main([*args, "--resume"]) == 0
    assert calls == [("edge", "ltv:osqp"), ("edge", "ltv:piqp")]
    final = json.loads(out.read_text())
    assert sorted((r["scenario"], r["solver"]) for r in final) == [
        ("edge", "osqp"),
        ("edge", "piqp"),
        ("uturn", "osqp"),
        ("uturn", "piqp"),
    ]
    # The first two runs were kept byte for byte, not re-run.
    assert final[:2] == kept
    assert "| uturn |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{not json", "cannot resume"),
        ('{"a": 1}', "not a JSON list"),
        ("[1, 2]", "not a JSON list"),
    ],
)
def test_resume_from_a_bad_file_exits_2(tmp_path, capsys, text, match):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    code = main(["bench", str(scenario_dir() / "uturn.toml"), "--json", str(bad), "--resume"])
    assert code == 2
    assert match in capsys.readouterr().err


def test_resume_needs_json(capsys):
    assert main(["bench", str(scenario_dir() / "uturn.toml"), "--resume"]) == 2
    assert "--resume needs --json" in capsys.readouterr().err


def test_the_bench_progress_bar_names_each_run_and_stays_as_a_summary(capsys):
    pytest.importorskip("tqdm")
    from linmpc.experiments.bench import run_bench

    scen = [str(scenario_dir() / "uturn.toml")]
    run_bench(scen, parse_controllers("ltv:osqp,ltv:piqp"), horizon=8, progress=True)
    err = capsys.readouterr().err
    assert "uturn ltv:osqp" in err and "uturn ltv:piqp" in err
    last = err.rsplit("\r", 1)[-1]  # the bar as it was left
    assert "100%" in last and "2/2" in last and last.endswith("\n")


def test_the_table_marks_runs_that_went_wrong_and_pairs_not_like_for_like():
    base = {k: 0 for k in RESULT_KEYS}
    timing = {"median": 1.0, "p95": 1.0, "max": 1.0}
    good = dict(base, scenario="s", min_clearance_m=0.1, tracking_rmse_m=0.2, energy=2.0)
    rows = [
        dict(
            good,
            controller="nmpc",
            solver="ipopt",
            reached_goal=False,
            termination="stalled",
            step_time_ms={"median": 3.0, "p95": 3.0, "max": 3.0},
        ),
        dict(good, controller="ltv", solver="osqp", reached_goal=True, step_time_ms=timing),
        dict(
            good,
            scenario="t",
            controller="nmpc",
            solver="ipopt",
            reached_goal=True,
            step_time_ms={"median": 2.0, "p95": 2.0, "max": 2.0},
        ),
        dict(
            good,
            scenario="t",
            controller="ltv",
            solver="osqp",
            reached_goal=True,
            collisions=7,
            min_clearance_m=-0.04,
            energy=1.0,
            step_time_ms=timing,
        ),
    ]
    table = results_table(rows)
    lines = table.splitlines()
    assert "| no (stalled) |" in lines[2] and "| 3.0x* | 1.00* |" in lines[3]
    assert "| 7 (!) |" in lines[5] and "| 2.0x* | 0.50* |" in lines[5]
    assert table.endswith("did not reach the goal, or collided")
    clean = [dict(r, reached_goal=True, collisions=0) for r in rows]
    assert "*" not in results_table(clean) and "| 3.0x | 1.00 |" in results_table(clean)


def test_a_run_that_collides_says_so_in_one_line(tmp_path, capsys):
    """A surprise that lands on the robot at t = 0: the first samples overlap it, whatever the
    controller does next; the run completes (exit 0) and a warning says what went wrong."""
    scen = tmp_path / "s.toml"
    scen.write_text(
        "[arena]\nwidth = 10.0\nheight = 6.0\n[start]\nx = 2.0\ny = 3.0\n[goal]\nx = 8.0\n"
        "y = 3.0\n[[surprises]]\nx = 2.3\ny = 3.0\nradius = 0.6\n[sim]\nmax_time = 5.0\n"
    )
    assert main(["run", str(scen), "--no-plots"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("linmpc: warning: s ltv:osqp: ")
    assert "colliding samples" in err[0] and "deep at worst" in err[0]
    assert main(["run", "uturn", "--no-plots"]) == 0
    assert capsys.readouterr().err == ""
