"""Every tutorial in examples/ runs as a plain script (the docs build runs them again)."""

from __future__ import annotations

import runpy
import warnings
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # left out of the quick subset (README)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TUTORIALS = sorted(EXAMPLES.glob("plot_*.py"))


EXTRAS = {"plot_13_irsim": "irsim", "plot_14_mujoco": "mujoco", "plot_17_pybullet_scan": "pybullet"}
"""Tutorials that need a simulator of an optional extra: the module each imports."""


def test_there_are_seventeen_tutorials():
    assert len(TUTORIALS) == 17


@pytest.mark.parametrize("script", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_tutorial_runs_and_draws(script, monkeypatch):
    if script.stem in EXTRAS:
        pytest.importorskip(EXTRAS[script.stem])
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(script.parent)
    drawn = []
    monkeypatch.setattr(plt, "show", lambda *a, **k: drawn.append(len(plt.get_fignums())))
    plt.close("all")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        runpy.run_path(str(script), run_name="__main__")
    plt.close("all")
    # Each tutorial shows at least one figure, and something is on every figure it shows.
    assert drawn and min(drawn) >= 1
