"""The figures: sized to the arena, the surprise in the legend, moving obstacles' tracks, and
the paper's figures and the animation written from a run."""

from __future__ import annotations

import dataclasses

import pytest

from linmpc.scenarios.factory import make_tracker
from linmpc.scenarios.files import load_scenario
from linmpc.scenarios.planning import plan
from linmpc.sim.run import simulate

pytest.importorskip("matplotlib")


def test_map_figures_follow_the_arena_and_label_the_surprise():
    import matplotlib.pyplot as plt

    from linmpc.viz.plots import draw_map, map_figure

    p = plan(load_scenario("crossing_pair"))  # a 40 x 30 m arena with two moving discs
    fig, ax = map_figure(p)
    w, h = fig.get_size_inches()
    assert h / (w - 2.0) == pytest.approx(30 / 40 + 0.1, abs=0.05)  # 2 inches for the legend
    draw_map(ax, p)
    labels = ax.get_legend_handles_labels()[1]
    assert labels.count("moving surprise (track, time marks)") == 1  # two discs, one entry
    assert "surprise" not in labels  # both discs move
    fig2, ax2 = map_figure(plan(load_scenario("polygons")))
    draw_map(ax2, plan(load_scenario("polygons")))
    assert ax2.get_legend_handles_labels()[1].count("known obstacle") == 1
    plt.close(fig2)
    marks = [t.get_text() for t in ax.texts]
    assert "0 s" in marks and "5 s" in marks  # the tracks are marked in time
    plt.close(fig)
    wide = dataclasses.replace(p.scenario, width=60.0)
    fig, _ = map_figure(dataclasses.replace(p, scenario=wide))
    h2 = fig.get_size_inches()[1]
    assert h2 < h  # a longer arena, a flatter figure
    plt.close(fig)


def _yard(tmp_path):
    """A map_saver-style canvas: 30 x 30 m of unknown grey, an 8 x 6 m walled yard mapped in it."""
    import numpy as np
    from PIL import Image

    pixels = np.full((300, 300), 205, dtype=np.uint8)
    pixels[120:180, 110:190] = 254
    pixels[120:122, 110:190] = pixels[178:180, 110:190] = 0
    pixels[120:180, 110:112] = pixels[120:180, 188:190] = 0
    Image.fromarray(pixels).save(tmp_path / "yard.pgm")
    (tmp_path / "yard.yaml").write_text(
        "image: yard.pgm\nresolution: 0.1\norigin: [-15.0, -15.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "yard.toml").write_text(
        'name = "yard"\n[arena]\nmap = "yard.yaml"\n[robot]\nradius = 0.2\n'
        "[start]\nx = -2.5\ny = 0.0\n[goal]\nx = 2.5\ny = 0.0\n"
        "[[surprises]]\non_path = 0.5\nradius = 0.3\nappear_at = 1.0\n"
    )
    return plan(load_scenario(tmp_path / "yard.toml"))


def test_a_map_figure_is_cropped_to_the_mapped_area_and_shows_unknown_cells(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    import matplotlib.pyplot as plt
    import numpy as np

    from linmpc.viz.plots import draw_map, legend_outside, map_figure, map_view

    p = _yard(tmp_path)
    # The yard spans x -4..4, y -3..3 (image rows 120-179 from the top); 1 m margin, one cell.
    x0, y0, x1, y1 = map_view(p)
    assert (x0, y0, x1, y1) == pytest.approx((-5.1, -4.1, 5.1, 4.1), abs=0.06)
    fig, ax = map_figure(p)
    draw_map(ax, p)
    ax.plot(*p.path.T, "k--", label="planned path")
    legend = legend_outside(ax)
    labels = [t.get_text() for t in legend.get_texts()]
    assert {"occupied (map)", "unknown (map)", "surprise", "planned path"} <= set(labels)
    image = ax.get_images()[0].get_array()
    assert image.shape[:2] == (82, 102)  # only the cells in view are drawn
    colours = {tuple(np.round(c, 2)) for c in image.reshape(-1, 3)}
    assert len(colours) == 3  # free, occupied and unknown, each its own colour
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box, frame = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
    assert box.x0 >= frame.x1  # beside the map, never over the path
    plt.close(fig)


def test_save_figures_writes_the_papers_figures(tmp_path):
    from linmpc.viz.plots import save_figures

    p = plan(load_scenario("uturn"))
    files = save_figures(simulate(p, make_tracker(p)), tmp_path)
    names = [f.name for f in files]
    assert names[0] == "fig2_path.png" and "fig4_trajectory.png" in names
    assert all(f.stat().st_size > 5000 for f in files)


def test_cut_segments_are_the_trackers_cuts_at_the_nearest_stage():
    import numpy as np

    from linmpc.viz.plots import cut_segments

    p = plan(load_scenario("crossing"))
    sim = simulate(p, make_tracker(p))
    disc = p.surprises[0]
    pairs = zip(sim.states[:-1], sim.times[:-1], strict=True)
    k = int(np.argmin([np.hypot(*(s[:2] - disc.center_at(t))) for s, t in pairs]))
    segments = cut_segments(sim, k)
    assert len(segments) >= 1
    # Each segment lies on a line tangent to an obstacle grown by the robot and the margin:
    # the disc's centre at the stage's time is that far from it, and the predicted stage is on
    # the free side.
    inflation = p.scenario.radius + 0.03
    a, b = segments[0]
    along = (b - a) / np.linalg.norm(b - a)
    normal = np.array([along[1], -along[0]])
    stages = sim.records[k].states[1:, :2]
    times = sim.times[k] + p.reference.dt * np.arange(1, len(stages) + 1)
    centres = np.array([disc.center_at(t) for t in times])
    side = (centres - a) @ normal
    normal = normal if np.median(side) < 0 else -normal
    gaps = (a - centres) @ normal  # centre to line, along the outward normal
    assert np.isclose(gaps, disc.radius + inflation, atol=1e-6).any()
    assert len(cut_segments(sim, 0)) == 0  # at the start nothing is in reach


def test_horizon_figure_and_animation_show_what_the_mpc_predicts(tmp_path):
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    from linmpc.viz.animation import animate
    from linmpc.viz.plots import horizon_figure

    p = plan(load_scenario("crossing"))
    sim = simulate(p, make_tracker(p))
    fig = horizon_figure(sim)
    assert len(fig.axes) == 3
    titles = [ax.get_title() for ax in fig.axes]
    assert all(t.startswith("t = ") for t in titles)
    plt.close(fig)
    steps = len(sim.records)
    frames = list(range(0, steps, 40)) + ([steps - 1] if (steps - 1) % 40 else [])
    gif = animate(sim, tmp_path / "run.gif", stride=40, dpi=40)
    with Image.open(gif) as im:
        count = im.n_frames
        im.seek(0)
        first = np.asarray(im.convert("L"), dtype=float)
        im.seek(count - 1)
        last = np.asarray(im.convert("L"), dtype=float)
    assert count == len(frames)
    assert np.abs(first - last).mean() > 0.5  # the robot moved: the frames differ


def test_painting_the_still_part_once_changes_no_pixel_of_the_animation(tmp_path):
    """`animate` draws the map, axes and legend once and each frame's moving artists over
    them; the frames must be those of the plain animation, every frame drawn in full."""
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    from linmpc.viz.animation import animate, animation, gif_writer

    p = plan(load_scenario("corridor_surprise"))
    sim = simulate(p, make_tracker(p))
    for follow in (0, 3.0):  # the whole map still; a view that follows, the legend still
        fast = animate(sim, tmp_path / "fast.gif", stride=60, dpi=40, width=400, follow=follow)
        fig, anim = animation(sim, stride=60, dpi=40, width=400, follow=follow)
        legend = fig.axes[0].get_legend()
        assert all(h.get_visible() for h in legend.legend_handles)  # the surprise's swatch
        anim.save(tmp_path / "plain.gif", writer=gif_writer(fps=2), dpi=40)
        plt.close(fig)
        with Image.open(fast) as a, Image.open(tmp_path / "plain.gif") as b:
            assert a.n_frames == b.n_frames > 5
            for i in range(a.n_frames):
                a.seek(i)
                b.seek(i)
                same = np.array_equal(np.asarray(a.convert("RGB")), np.asarray(b.convert("RGB")))
                assert same, (follow, i)


def _robot_pixels(fig, anim, sim, k):
    """How many pixels across the robot is drawn in frame ``k``."""
    anim._func(k)
    anim._draw_was_started = True  # drawn by hand: no "deleted without rendering" warning
    ax = fig.axes[0]
    x0, x1 = ax.get_xlim()
    return 2.0 * sim.plan.scenario.radius * ax.get_window_extent().width / (x1 - x0)


def test_the_paper_scenarios_animation_fits_a_slide_and_stays_small(tmp_path):
    """The default GIF: at least 960 px wide, the robot at least 20 px across (the view
    follows it on the paper's 50 m arena), the legend's text at least 12 px, under 5 MB."""
    import matplotlib.pyplot as plt
    from PIL import Image

    from linmpc.viz.animation import animate, animation

    p = plan(load_scenario("paper"))
    sim = simulate(p, make_tracker(p))
    gif = animate(sim, tmp_path / "paper.gif")
    assert gif.stat().st_size < 5e6  # the default stride keeps it to at most 151 frames
    with Image.open(gif) as im:
        assert 100 <= im.n_frames <= 151
        assert im.size[0] >= 960
    fig, anim = animation(sim)
    legend = fig.axes[0].get_legend()
    assert min(t.get_fontsize() for t in legend.get_texts()) * fig.dpi / 72 >= 12
    assert _robot_pixels(fig, anim, sim, len(sim.records) // 2) >= 20
    whole = animation(sim, follow=0)
    assert _robot_pixels(*whole, sim, 0) < 20  # what the followed view is for
    for f in (fig, whole[0]):
        plt.close(f)


def test_a_narrow_animation_is_written_with_text_to_scale_and_a_progress_bar(tmp_path, capsys):
    """A 320 px GIF (the default dpi made 61 to fit it), and the progress bar on stderr."""
    from PIL import Image

    from linmpc.viz.animation import animate, frame_dpi

    assert frame_dpi(320, None) == 61 and frame_dpi(1024, None) == 100
    assert frame_dpi(320, 40) == 40
    p = plan(load_scenario("crossing"))
    sim = simulate(p, make_tracker(p))
    gif = animate(sim, tmp_path / "narrow.gif", width=320, stride=30, progress=True)
    with Image.open(gif) as im:
        assert im.size[0] == 320 and im.n_frames > 5
    err = capsys.readouterr().err
    assert "narrow.gif" in err and "frame" in err  # tqdm's bar, named for the file


def test_animation_frame_options_are_checked():
    from linmpc.errors import ConfigError
    from linmpc.viz.animation import check_frame

    check_frame(1024, 100)
    check_frame(320, None)  # the default dpi fits the frame: 61 at 320 px
    for width, dpi, match in (
        (300, 100, "width must be"),
        (319, None, "width must be"),
        (500, 100, "under 3 inches"),
        (1024, 5, "dpi must be"),
    ):
        with pytest.raises(ConfigError, match=match):
            check_frame(width, dpi)


def test_comparison_runs_differ_in_colour_and_line_style():
    from linmpc.viz.plots import LINE_STYLES, _style

    looks = [_style(i) for i in range(len(LINE_STYLES))]
    assert len({s["color"] for s in looks}) == len({s["ls"] for s in looks}) == len(looks)


def test_sweep_figures_tell_controller_horizon_and_setting_apart(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from linmpc.viz.plots import sweep_figures

    rows = [
        {
            "controller": c,
            "solver": "osqp",
            "horizon": n,
            "mpc.energy_weight": e,
            "step_time_ms.median": 0.1 * n,
            "tracking_rmse_m": e,
            "time_to_goal_s": 30.0,
            "energy": 10.0,
            "error": "",
        }
        for c in ("ltv", "nmpc")
        for n in (10, 20)
        for e in (0.05, 0.5)
    ]
    seen, close = [], plt.close
    monkeypatch.setattr(plt, "close", seen.append)  # keep the figures to look at
    files = sweep_figures(rows, tmp_path, fmt="svg")
    assert [f.name for f in files] == ["sweep_pareto.svg"]
    points = seen[0].axes[0].collections
    assert len(points) == 8  # one group per controller, horizon and setting
    looks = {(tuple(p.get_facecolor()[0]), p.get_paths()[0].vertices.tobytes()) for p in points}
    assert len(looks) == 8
    labels = seen[0].axes[1].get_legend().get_texts()
    assert "nmpc:osqp N=20 energy_weight=0.5" in [t.get_text() for t in labels]
    for fig in seen:
        close(fig)


def test_a_name_the_font_cannot_draw_gives_no_glyph_warnings(tmp_path):
    import warnings

    from linmpc.viz.plots import drawable, save_comparison

    assert drawable("paper") == "paper" and drawable("试验 ✓ é") == "?? ✓ é"
    p = plan(load_scenario("uturn"))
    named = dataclasses.replace(p, scenario=dataclasses.replace(p.scenario, name="试验"))
    sim = simulate(named, make_tracker(named))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a "Glyph ... missing" warning fails the test
        assert len(save_comparison({"ltv": sim}, tmp_path, "试验")) == 3
