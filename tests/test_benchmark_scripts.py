"""The soak benchmark, run small: its counts come from a sweep's rows, read back from the table."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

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
