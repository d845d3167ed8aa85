"""The soak benchmark, run small: its counts come from a sweep's rows, read back from the table."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def test_a_small_soak_counts_its_runs_and_step_statuses(tmp_path):
    page = tmp_path / "soak.md"
    soak = [sys.executable, str(ROOT / "benchmarks" / "soak.py"), "--count", "4"]
    files = ["--out", str(page), "--table", str(tmp_path / "t.csv"), "--failures", str(tmp_path)]
    subprocess.run(
        [*soak, *files],
        check=True,
        capture_output=True,
        timeout=300,
        cwd=tmp_path,
    )
    text = page.read_text()
    assert "| run | 4 |" in text
    steps = {m[0]: int(m[1]) for m in re.findall(r"\| (solved|inaccurate) \| (\d+) \|", text)}
    # Every step of every planned run has a status; the four runs take hundreds of steps.
    assert steps.get("solved", 0) > 100


def test_a_page_generated_again_keeps_its_notes(tmp_path, monkeypatch):
    """The generated part is replaced; the text from the notes heading on is kept, and nothing
    is kept from a page without it."""
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    from _common import write_page

    page = tmp_path / "maps.md"
    write_page(page, "# Maps\n\n| a |\n| 1 |\n", keep_from="## Notes")
    page.write_text(page.read_text() + "\n## Notes\n\n- read by hand\n")
    write_page(page, "# Maps\n\n| a |\n| 2 |\n", keep_from="## Notes")
    assert page.read_text() == "# Maps\n\n| a |\n| 2 |\n\n## Notes\n\n- read by hand\n"
    write_page(page, "# Maps\n\n| a |\n| 3 |\n")
    page.write_text(page.read_text().replace("## Notes", "## Other"))
    write_page(page, "# Maps\n", keep_from="## Notes")
    assert page.read_text() == "# Maps\n"


def test_replayed_steps_make_the_same_qps_as_the_closed_loop(monkeypatch):
    """The maps page's replayed step times rest on this: the recorded inputs given again to a
    new tracker, with fresh copies of their obstacle sets, make the same QPs, so each step's
    solve takes the same iterations to the same input, and only the time it took can differ."""
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import maps

    from linmpc import load_scenario, plan
    from linmpc.scenarios.factory import make_tracker
    from linmpc.sim.run import simulate

    p = plan(load_scenario("edge"))
    tracker = make_tracker(p, solver="osqp")
    calls = maps.record_steps(tracker)
    sim = simulate(p, tracker)
    assert len(calls) == len(sim.records) > 100
    again = maps.replay_once(p, calls, "osqp")
    assert len(again) == len(calls)
    for (u2, rec2), rec, u in zip(again, sim.records, sim.controls, strict=False):
        assert rec2.iterations == rec.iterations
        assert np.array_equal(u2, u)
    times = maps.replay_steps({"edge": p}, {"edge": calls}, "osqp", 2)
    assert times["edge"] > 0.0  # a time: its size is the machine's (benchmarks/maps.py)
