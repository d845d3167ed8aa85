"""Sweeps: the sweep file, the results table, resuming, failures as rows, and the same results
in-process, on a LocalCluster and on a scheduler and worker started as separate processes."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from linmpc.cli import main
from linmpc.errors import ScenarioError
from linmpc.experiments.bench import run_bench
from linmpc.experiments.report import sweep_report
from linmpc.experiments.sweep import load_sweep, run_sweep, tasks_from
from linmpc.io import read_table
from linmpc.scenarios.factory import parse_controllers
from linmpc.scenarios.files import scenario_dir
from linmpc.sim.metrics import TIMING_KEYS

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

SWEEP = """
[sweep]
scenarios = ["uturn", "corridor"]
generated = {{ count = 3, seed = 4 }}
controllers = ["ltv:osqp", "ltv:piqp"]
horizons = [10]
{extra}
[grid]
"mpc.energy_weight" = [0.05, 0.2]
"""


def sweep_file(tmp_path, extra=""):
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.format(extra=extra))
    return path


def same(a, b):
    """The rows agree on everything but the timings."""
    timing = {"task_time_s", *TIMING_KEYS}
    keys = {k for k in a if k.split(".")[0] not in timing}
    return {k: a[k] for k in keys} == {k: b.get(k) for k in keys}


def test_the_sweep_file_names_the_product(tmp_path):
    tasks = load_sweep(sweep_file(tmp_path))
    assert len(tasks) == 5 * 2 * 1 * 2
    assert len({t.key for t in tasks}) == len(tasks)
    assert {t.overrides["mpc.energy_weight"] for t in tasks} == {0.05, 0.2}
    listed = tasks_from(
        {
            "sweep": {"scenarios": [str(scenario_dir() / "u*.toml")]},
            "list": [{}, {"navigation.replan": "blocked"}],
        }
    )
    assert [t.overrides for t in listed] == [{}, {"navigation.replan": "blocked"}]


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({}, "missing \\[sweep\\] table"),
        ({"sweep": {"scenarios": ["uturn"], "speed": 1}}, "unknown key sweep.speed"),
        ({"sweep": {"scenarios": ["nosuch*.toml"]}}, "matches no file and no shipped scenario"),
        ({"sweep": {"scenarios": []}}, "names no scenarios"),
        ({"sweep": {"scenarios": ["uturn"], "controllers": ["lqr:osqp"]}}, "sweep.controllers"),
        ({"sweep": {"scenarios": ["uturn"], "horizons": [0]}}, "sweep.horizons"),
        ({"sweep": {"scenarios": ["uturn"]}, "grid": {"mpc.energy": [1]}}, "no such key"),
        ({"sweep": {"scenarios": ["uturn"]}, "grid": {"energy_weight": [1]}}, "mpc.KEY"),
        ({"sweep": {"scenarios": ["uturn"]}, "grid": {"mpc.horizon": []}}, "non-empty list"),
    ],
)
def test_a_bad_sweep_file_is_a_clear_error(data, match):
    with pytest.raises(ScenarioError, match=match):
        tasks_from(data)


def test_rows_resume_and_failures(tmp_path):
    tasks = load_sweep(sweep_file(tmp_path))[:6]
    out = tmp_path / "r.csv"
    rows = run_sweep(tasks, out)
    assert len(rows) == 6 and all(r["error"] == "" for r in rows)
    table = read_table(out)
    assert [r["task"] for r in table] == [t.key for t in tasks]
    assert {"scenario", "reached_goal", "step_time_ms.median", "mpc.energy_weight"} <= set(table[0])
    assert table[0]["reached_goal"] is True and json.loads(table[0]["versions"])["linmpc"]
    ran = []
    again = run_sweep(load_sweep(sweep_file(tmp_path))[:8], out, resume=True, on_row=ran.append)
    assert len(ran) == 2 and len(again) == 8  # only the two new tasks ran
    # A task that raises, or runs out of time, is a row with its error; the sweep goes on.
    slow = load_sweep(sweep_file(tmp_path, "run_time_limit = 0.001"))[:2]
    bad = run_sweep(slow, tmp_path / "slow.csv")
    assert len(bad) == 2 and all("run time limit" in r["error"] for r in bad)
    # Named as a finished run is, so that a report groups it with them.
    assert {(r["controller"], r["solver"]) for r in bad} == {("ltv", "osqp")}
    assert all(isinstance(r["horizon"], int) for r in bad)
    assert "| ltv:osqp |" in sweep_report(read_table(out))


def test_parquet_tables_round_trip_and_resume(tmp_path):
    pytest.importorskip("pyarrow")
    tasks = load_sweep(sweep_file(tmp_path))[:3]
    csv = run_sweep(tasks, tmp_path / "r.csv")
    parquet = run_sweep(tasks, tmp_path / "r.parquet")
    back = read_table(tmp_path / "r.parquet")
    assert [r["task"] for r in back] == [t.key for t in tasks]
    assert all(same(a, b) for a, b in zip(read_table(tmp_path / "r.csv"), back, strict=True))
    assert all(same(a, b) for a, b in zip(csv, parquet, strict=True))
    assert back[0]["reached_goal"] is True and json.loads(back[0]["versions"])["linmpc"]
    ran = []
    run_sweep(
        load_sweep(sweep_file(tmp_path))[:4], tmp_path / "r.parquet", resume=True, on_row=ran.append
    )
    assert [r["task"] for r in ran] == [load_sweep(sweep_file(tmp_path))[3].key]


def test_a_parquet_table_without_pyarrow_is_refused_before_the_runs(tmp_path, monkeypatch):
    from linmpc.errors import MissingDependency

    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)  # as if not installed
    ran = []
    tasks = load_sweep(sweep_file(tmp_path))[:2]
    with pytest.raises(MissingDependency, match=r"r\.parquet: a \.parquet table needs pyarrow"):
        run_sweep(tasks, tmp_path / "r.parquet", on_row=ran.append)
    assert ran == [] and not (tmp_path / "r.parquet").exists()


def test_a_local_cluster_gives_the_same_results_as_in_process(tmp_path):
    pytest.importorskip("distributed")
    tasks = load_sweep(sweep_file(tmp_path))
    assert len(tasks) == 20
    local = run_sweep(tasks, tmp_path / "local.csv")
    dask = run_sweep(tasks, tmp_path / "dask.csv", workers=2)
    assert len(dask) == 20 and all(same(a, b) for a, b in zip(local, dask, strict=True))


def test_a_scheduler_and_a_worker_started_apart_give_the_same_results(tmp_path):
    pytest.importorskip("distributed")
    dask_cli = shutil.which("dask") or str(
        __import__("pathlib").Path(sys.executable).with_name("dask")
    )
    info = tmp_path / "scheduler.json"
    # OpenBLAS picks its kernels by OPENBLAS_CORETYPE where it is set, and a matrix-vector
    # product's last bit with them: the worker runs with this process's.
    blas = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}
    env = {**blas, "PATH": str(Path(sys.executable).parent), "OPENBLAS_NUM_THREADS": "1"}
    scheduler = subprocess.Popen(
        [
            dask_cli,
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(info),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    worker = None
    try:
        for _ in range(200):
            if info.exists() and info.read_text().strip():
                break
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen(
            [
                dask_cli,
                "worker",
                address,
                "--nthreads",
                "1",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
        tasks = load_sweep(sweep_file(tmp_path))[:6]
        local = run_sweep(tasks, tmp_path / "local.csv")
        remote = run_sweep(tasks, tmp_path / "remote.csv", scheduler=address)
        assert all(same(a, b) for a, b in zip(local, remote, strict=True))
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=30)


def test_bench_on_workers_matches_the_bench_in_process():
    pytest.importorskip("distributed")
    files = [scenario_dir() / "uturn.toml", scenario_dir() / "corridor.toml"]
    specs = parse_controllers("ltv:osqp,ltv:piqp")
    here, _ = run_bench(files, specs, horizon=10, progress=False)
    there, sims = run_bench(files, specs, horizon=10, progress=False, workers=2)
    timing = set(TIMING_KEYS)
    strip = lambda r: {k: v for k, v in r.items() if k not in timing}  # noqa: E731
    assert [strip(r) for r in here] == [strip(r) for r in there] and sims == {}


def test_cli_sweep_and_report(tmp_path, capsys):
    path = sweep_file(tmp_path)
    body = path.read_text().replace("generated = { count = 3, seed = 4 }", "")
    path.write_text(
        body.replace('controllers = ["ltv:osqp", "ltv:piqp"]', 'controllers = ["ltv:osqp"]')
    )
    assert main(["sweep", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("4 runs (0 failed)") and (tmp_path / "s-results.csv").exists()
    assert main(["sweep", str(path), "--resume"]) == 0  # nothing left: it says so
    out = capsys.readouterr().out
    assert out.startswith("nothing left to run: the 4 tasks of") and "4 runs (0 failed)" in out
    assert (
        main(["sweep", "--report", str(tmp_path / "s-results.csv"), "--out", str(tmp_path / "f")])
        == 0
    )
    out = capsys.readouterr().out
    assert "| ltv:osqp | 10 | 0.05 |" in out
    if "figures:" in out:  # matplotlib is installed
        assert (tmp_path / "f" / "sweep_pareto.png").stat().st_size > 1000
    assert main(["sweep", "--report", str(tmp_path / "nothing.csv")]) == 2
    assert "no such results table" in capsys.readouterr().err


def test_a_report_without_out_writes_nothing(tmp_path, capsys, monkeypatch):
    """``sweep --report`` prints its summary; only ``--out DIR`` asks for the figures."""
    path = sweep_file(tmp_path)
    body = path.read_text().replace("generated = { count = 3, seed = 4 }", "")
    path.write_text(
        body.replace('controllers = ["ltv:osqp", "ltv:piqp"]', 'controllers = ["ltv:osqp"]')
    )
    assert main(["sweep", str(path)]) == 0
    here = tmp_path / "cwd"
    here.mkdir()
    monkeypatch.chdir(here)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    capsys.readouterr()
    assert main(["sweep", "--report", str(tmp_path / "s-results.csv")]) == 0
    assert "| ltv:osqp |" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_sweep_figures_draw_the_pareto_fronts_and_a_heat_map(tmp_path):
    pytest.importorskip("matplotlib")
    from linmpc.viz.plots import sweep_figures

    rows = [
        {
            "controller": "ltv",
            "solver": s,
            "mpc.energy_weight": e,
            "mpc.horizon": n,
            "step_time_ms.median": 0.2 * n,
            "tracking_rmse_m": e + 0.01 * n,
            "time_to_goal_s": 30.0 + n,
            "energy": 40.0 - e,
            "error": "",
        }
        for s in ("osqp", "piqp")
        for e in (0.05, 0.1)
        for n in (10, 20)
    ]
    files = sweep_figures(rows, tmp_path)
    assert [f.name for f in files] == ["sweep_pareto.png", "sweep_heatmap.png"]
    assert all(f.stat().st_size > 1000 for f in files)


def test_a_dead_worker_is_one_line_a_record_and_the_tasks_exception(caplog, capfd):
    """A task that kills its worker: Dask's records reach the linmpc logger as one line each,
    nothing of Dask's own reaches stderr, and the caller gets the task's KilledWorker."""
    distributed = pytest.importorskip("distributed")
    import dask

    from linmpc.experiments.executor import engine

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        caplog.at_level("INFO", logger="linmpc"),
        pytest.raises(distributed.KilledWorker),
    ):
        list(engine([3, 3], 1, None, os._exit))  # the worker exits (two tasks: on Dask)
    dask_lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("dask:")]
    assert dask_lines and all("\n" not in line for line in dask_lines)
    err = capfd.readouterr().err
    assert "Traceback" not in err and "distributed." not in err, err


def test_a_single_run_on_workers_starts_no_cluster(caplog):
    from linmpc.experiments.executor import engine

    with caplog.at_level("INFO", logger="linmpc"):
        assert list(engine([2], 4, None, lambda t: {"task": t})) == [{"task": 2}]  # no pickle
    assert "without starting 4 Dask workers" in caplog.text


def test_ctrl_c_on_a_bench_with_workers_is_one_line_and_exit_130(tmp_path):
    """Ctrl-C at a terminal reaches the whole process group, the Dask workers included: the
    command stops with exit 130 and no worker prints a traceback."""
    pytest.importorskip("distributed")
    import signal

    # Enough runs that the bench is still going a second after its cluster is up.
    names = ["paper", "uturn", "clutter", "diagonal", "warehouse", "polygons"]
    cmd = [sys.executable, "-m", "linmpc.cli", "bench", *names, "--workers", "2"]
    proc = subprocess.Popen(
        [*cmd, "--no-plots"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
        cwd=tmp_path,
    )
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the dashboard's line: the cluster is up, the runs going
    assert "dask dashboard" in first, first
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 130, err
    assert "Traceback" not in err, err
