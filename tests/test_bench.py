"""linmpc bench: controller specs, the table, the JSON list, the comparison plots."""

from __future__ import annotations

import json

import pytest

from linmpc.bench import ControllerSpec, markdown_table, parse_controllers
from linmpc.cli import main, scenario_dir
from linmpc.errors import ConfigError
from linmpc.metrics import RESULT_KEYS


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


def test_suite_has_eight_scenarios():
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
    table = markdown_table(rows)
    assert "| 4.0x |" in table and "| 1.0x |" in table
