"""The figures: sized to the arena, the surprise in the legend, moving obstacles' tracks, and
the paper's figures and the animation written from a run."""

from __future__ import annotations

import dataclasses

import pytest

from linmpc.pipeline import make_tracker, plan
from linmpc.scenario import load_scenario
from linmpc.sim import simulate

pytest.importorskip("matplotlib")


def test_map_figures_follow_the_arena_and_label_the_surprise():
    import matplotlib.pyplot as plt

    from linmpc.plots import draw_map, map_figure

    p = plan(load_scenario("crossing_pair"))  # a 40 x 30 m arena with two moving discs
    fig, ax = map_figure(p)
    w, h = fig.get_size_inches()
    assert h / w == pytest.approx(30 / 40 + 0.1, abs=0.05)
    draw_map(ax, p)
    labels = ax.get_legend_handles_labels()[1]
    assert labels.count("surprise") == 1
    marks = [t.get_text() for t in ax.texts]
    assert "0 s" in marks and "5 s" in marks  # the tracks are marked in time
    plt.close(fig)
    wide = dataclasses.replace(p.scenario, width=60.0)
    fig, _ = map_figure(dataclasses.replace(p, scenario=wide))
    h2 = fig.get_size_inches()[1]
    assert h2 < h  # a longer arena, a flatter figure
    plt.close(fig)


def test_save_figures_writes_the_papers_figures(tmp_path):
    from linmpc.plots import save_figures

    p = plan(load_scenario("uturn"))
    files = save_figures(simulate(p, make_tracker(p)), tmp_path)
    names = [f.name for f in files]
    assert names[0] == "fig2_path.png" and "fig4_trajectory.png" in names
    assert all(f.stat().st_size > 5000 for f in files)
