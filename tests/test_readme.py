"""The README's promises: the embedding example runs, the solver table is complete."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_embedding_example_is_short_and_runs(capsys):
    blocks = _python_blocks()
    assert blocks, "README has no python example"
    code = blocks[0]
    assert len(code.strip().splitlines()) <= 15
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "solved" in out
    final = [float(v) for v in re.findall(r"-?\d+\.\d+|-?\d+", out.split("]")[0])]
    assert final[0] == pytest.approx(10.0, abs=0.3) and final[1] == pytest.approx(8.0, abs=0.3)


def test_solver_table_names_every_native_backend():
    from linmpc.solvers import NATIVE_MODULES

    text = README.read_text()
    for name in NATIVE_MODULES:
        assert f"| `{name}` |" in text


def test_front_door_example_runs(capsys):
    code = _python_blocks()[1]
    assert "import linmpc" in code and len(code.strip().splitlines()) <= 6
    exec(compile(code, "README.md", "exec"), {})
    assert "uturn: ltv:osqp N=20 reached the goal" in capsys.readouterr().out


def test_no_code_block_hides_columns():
    """A code line over 100 characters scrolls sideways in the docs' theme; tables belong in
    tables, and long commands are wrapped."""
    root = README.parent
    pages = [root / "README.md", *(root / "docs").glob("*.md"), *(root / "docs").glob("*/*.md")]
    wide = []
    for page in pages:
        for block in re.findall(r"```[^\n]*\n(.*?)```", page.read_text(), re.S):
            wide += [f"{page.name}: {line[:60]}" for line in block.splitlines() if len(line) > 100]
    assert not wide
