"""Animations of a run (extra ``plot``: matplotlib; ``.mp4`` needs ffmpeg): the robot, its
trace, the horizon the MPC predicts with its cuts, and the obstacles as they move and appear.
It draws with :mod:`linmpc.viz.plots`, which never imports it back."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from linmpc import defaults
from linmpc.errors import ConfigError, MissingDependency, install_line
from linmpc.io import atomic_write
from linmpc.sim.result import SimResult
from linmpc.viz.plots import (
    _pyplot,
    cut_segments,
    draw_map,
    drawable,
    legend_outside,
    map_figure,
    map_view,
)

if TYPE_CHECKING:
    from linmpc.scenarios.planning import Plan

WIDTH = 1024
"""Default frame width, pixels: wide enough for a slide."""

DPI = 100
"""Default frame resolution: sets the size of the text and lines against the frame's pixels;
a frame too narrow for it at 100 dpi gets less (:func:`frame_dpi`)."""

MIN_WIDTH = 320
"""The narrowest frame, pixels."""

ROBOT_PIXELS = 20
"""The smallest the robot may be drawn, pixels across; below it the default view follows it."""

FOLLOW_PIXELS = 40
"""How wide the robot is drawn, pixels, when the default view follows it."""

LEGEND_INCHES = 2.2
"""The strip right of the map that holds the legend."""


def animation(
    sim: SimResult,
    *,
    stride: int = 0,
    dpi: int | None = None,
    width: int = WIDTH,
    follow: float | None = None,
) -> tuple[Any, Any]:
    """The run as a matplotlib animation: the robot's footprint and heading, its trace, the
    reference point it tracks, the horizon the MPC predicts at each step with its obstacle
    cuts (:func:`cut_segments`), and the obstacles as they move and appear.

    Parameters
    ----------
    sim : SimResult
        A closed-loop run.
    stride : int
        Control steps per frame; 0 picks one that gives at most 150 frames.
    dpi : int or None
        Dots per inch of the frames: with ``width`` it sets how large text and lines are.
        None: :data:`DPI`, or less where the frame is too narrow for it (:func:`frame_dpi`).
    width : int
        Width of a frame in pixels (the legend's strip included).
    follow : float or None
        Half the width, in metres, of a square view centred on the robot, which follows it;
        0 shows the whole map. None (the default) shows the whole map when the robot is at
        least 20 pixels across there, and otherwise follows it, drawn 40 pixels across.

    Returns
    -------
    fig, anim : matplotlib Figure and FuncAnimation
    """
    from matplotlib import animation as mpl_animation

    film = _film(sim, stride, dpi, width, follow)
    anim = mpl_animation.FuncAnimation(
        film.fig, film.draw, frames=film.frames, blit=False, interval=film.interval_ms
    )
    return film.fig, anim


def frame_dpi(width: int, dpi: int | None) -> int:
    """``dpi``, or where it is None the default: :data:`DPI`, or the most that leaves a frame
    ``width`` pixels wide 3 inches of map beside the legend's strip (61 dpi at 320 px).

    Parameters
    ----------
    width : int
        Frame width, pixels.
    dpi : int or None
        Dots per inch asked for.
    """
    if dpi is not None:
        return dpi
    if isinstance(width, bool) or not isinstance(width, int):
        return DPI  # check_frame refuses it, naming it
    return max(10, min(DPI, math.floor(width / (LEGEND_INCHES + 3.0))))


def check_frame(width: int, dpi: int | None) -> None:
    """Refuse a frame too small to hold the map beside its legend.

    Parameters
    ----------
    width : int
        Frame width, pixels; from :data:`MIN_WIDTH` to
        :data:`linmpc.defaults.MAX_ANIMATION_WIDTH`, and 3 inches beyond the legend's strip.
    dpi : int or None
        Dots per inch, from 10 to :data:`linmpc.defaults.MAX_FIGURE_DPI`; None as
        :func:`frame_dpi` picks it.

    Raises
    ------
    ConfigError
        Either out of range; the message names it and its value.
    """
    dpi = frame_dpi(width, dpi)
    for name, value, low, high in (
        ("dpi", dpi, 10, defaults.MAX_FIGURE_DPI),
        ("width", width, MIN_WIDTH, defaults.MAX_ANIMATION_WIDTH),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ConfigError(
                f"animation {name} must be a whole number from {low} to {high}, got {value!r}"
            )
    if width < (LEGEND_INCHES + 3.0) * dpi:
        raise ConfigError(
            f"animation width {width} px leaves the map under 3 inches at {dpi} dpi (the "
            f"legend takes {LEGEND_INCHES:g}): give at least {(LEGEND_INCHES + 3) * dpi:.0f} px, "
            "or a lower dpi"
        )


def view_half_width(sim: SimResult, dpi: int | None, width: int, follow: float | None) -> float:
    """The half-width in metres of the view that follows the robot, or 0 for the whole map
    (see :func:`animation`).

    Parameters
    ----------
    sim : SimResult
        The run.
    dpi, width, follow
        As :func:`animation` takes them.
    """
    if follow is not None:
        if not (isinstance(follow, int | float) and math.isfinite(follow) and follow >= 0):
            raise ConfigError(f"follow must be metres >= 0 (0: the whole map), got {follow!r}")
        return float(follow)
    x0, _, x1, _ = map_view(sim.plan)
    map_pixels = width - LEGEND_INCHES * frame_dpi(width, dpi)
    radius = sim.plan.scenario.radius
    if 2.0 * radius * map_pixels / (x1 - x0) >= ROBOT_PIXELS:
        return 0.0
    return radius * map_pixels / FOLLOW_PIXELS


@dataclass
class _Film:
    """An animation's figure, the function that draws frame ``k`` into it (a control step),
    the frames, the time between two, the artists the frames change, and whether the view
    moves."""

    fig: Any
    draw: Callable[[int], list[Any]]
    frames: list[int]
    interval_ms: float
    moving: list[Any]
    follows: bool
    dpi: int


def _film(sim: SimResult, stride: int, dpi: int | None, width: int, follow: float | None) -> _Film:
    """What :func:`animation` plays and :func:`animate` writes."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    check_frame(width, dpi)
    dpi = frame_dpi(width, dpi)
    half = view_half_width(sim, dpi, width, follow)
    steps = len(sim.records)
    stride = stride or max(1, math.ceil(steps / 150))
    frames = list(range(0, steps, stride)) + ([steps - 1] if (steps - 1) % stride else [])
    plan = sim.plan
    fig, ax = _canvas(plan, plt, half > 0, dpi, width)
    full = (ax.get_xlim(), ax.get_ylim())
    ax.plot(*plan.path.T, "k--", lw=0.8, label="planned path")
    (trace,) = ax.plot([], [], "r-", lw=1.5, label="trajectory")
    (horizon,) = ax.plot([], [], "b.-", lw=0.8, ms=2, label="predicted horizon")
    cuts = LineCollection([], colors="m", linewidths=1.6, zorder=4, label="obstacle cuts")
    ax.add_collection(cuts)
    (target_pt,) = ax.plot([], [], "kx", ms=6, label="reference")
    (heading,) = ax.plot([], [], "k-", lw=1.5)
    # What moves draws over everything that does not (zorder 3 > the path's 2), the order
    # in which `animate` paints them.
    body = plt.Circle(
        (0, 0), plan.scenario.radius, color="tab:red", alpha=0.4, zorder=3, label="robot"
    )
    ax.add_patch(body)
    movers = _surprises(plt, ax, plan)
    refs = sim.references or [(0.0, plan.reference)]
    name = drawable(plan.scenario.name)
    # The longest title the frames get, so that the layout leaves room for it.
    title = ax.set_title(f"{name}: t = {sim.times[-1]:.1f} s")
    legend_outside(ax, fontsize=9)
    for patch in movers:
        patch.set_visible(False)  # after the legend, which would copy a hidden swatch
    fig.tight_layout()
    # The layout is settled: left in place, every saved frame would lay the figure out
    # again with a draw of its own.
    fig.set_layout_engine("none")
    r = plan.scenario.radius

    def draw(k: int) -> list[Any]:
        t = sim.times[k]
        pose = sim.states[k]
        trace.set_data(sim.states[: k + 1, 0], sim.states[: k + 1, 1])
        predicted = sim.records[k].states
        horizon.set_data(predicted[:, 0], predicted[:, 1])
        cuts.set_segments(list(cut_segments(sim, k)))
        t0, ref = [item for item in refs if item[0] <= t + 1e-9][-1]
        rx, ry = ref.state_at(t - t0)[:2]
        target_pt.set_data([rx], [ry])
        body.center = (pose[0], pose[1])
        heading.set_data(
            [pose[0], pose[0] + r * math.cos(pose[2])], [pose[1], pose[1] + r * math.sin(pose[2])]
        )
        for s, patch in zip(plan.surprises, movers, strict=True):
            patch.set_visible(t + 1e-9 >= s.t0)
            patch.set_xy(s.outline(t))
        title.set_text(f"{name}: t = {t:.1f} s")
        if half > 0:
            ax.set_xlim(*_window(pose[0], half, full[0]))
            ax.set_ylim(*_window(pose[1], half, full[1]))
        return moving

    moving = [trace, horizon, cuts, target_pt, heading, body, title, *movers]
    return _Film(fig, draw, frames, 1e3 * plan.reference.dt * stride, moving, half > 0, dpi)


def _canvas(plan: Plan, plt: Any, follows: bool, dpi: int, width: int) -> tuple[Any, Any]:
    """The animation's figure and axes, the map drawn: square where the view follows the
    robot, else the map's shape, ``width`` pixels wide at ``dpi``."""
    inches = width / dpi
    if follows:
        fig, ax = plt.subplots(figsize=(inches, inches - LEGEND_INCHES + 0.6))
    else:
        fig, ax = map_figure(plan, inches - LEGEND_INCHES)
    fig.set_dpi(dpi)
    fig.set_size_inches(inches, fig.get_size_inches()[1])
    draw_map(ax, plan, surprises=False)
    return fig, ax


def _surprises(plt: Any, ax: Any, plan: Plan) -> list[Any]:
    """A patch for each surprise, drawn over what does not move (zorder 3)."""
    movers = [
        plt.Polygon(
            s.outline(s.t0),
            closed=True,
            color="tab:blue",
            alpha=0.7,
            zorder=3,
            label="surprise" if i == 0 else None,
        )
        for i, s in enumerate(plan.surprises)
    ]
    for patch in movers:
        ax.add_patch(patch)
    return movers


def _window(centre: float, half: float, bounds: tuple[float, float]) -> tuple[float, float]:
    """The interval ``centre +- half`` moved inside ``bounds`` (the whole map's view) where it
    fits, so the view never shows much beyond the map."""
    lo, hi = bounds
    if 2.0 * half >= hi - lo:
        return 0.5 * (lo + hi) - half, 0.5 * (lo + hi) + half
    start = min(max(centre - half, lo), hi - 2.0 * half)
    return start, start + 2.0 * half


def _paint_still_once(fig: Any, moving: list[Any]) -> None:
    """Turn everything but the ``moving`` artists into one picture behind them, at the
    figure's resolution, so that a frame draws only what changes. Drawing the map, its axes
    and the legend again for every frame took ~0.25 s a frame (three full draws: the
    animation's own and the writer's two); a frame now takes ~0.06 s with its GIF encoding.
    Where the view follows the robot, the whole axes move (the map, the ticks) and the legend
    beside them is what stays."""
    from matplotlib.artist import Artist
    from matplotlib.text import Text

    shown = [(artist, artist.get_visible()) for artist in moving]
    for artist, _ in shown:
        artist.set_visible(False)
    fig.canvas.draw()
    # Agg takes its rows bottom up; pasted as they are, with no resampling (an image artist
    # resamples even at scale 1).
    still = np.asarray(fig.canvas.buffer_rgba())[::-1].copy()
    for artist, visible in shown:
        artist.set_visible(visible)
    keep = {id(artist) for artist in moving}
    for ax in fig.axes:
        for artist in ax.get_children():
            # An empty text draws nothing; hiding the axes' empty side titles would move
            # the centre one, which matplotlib places clear of them.
            empty = isinstance(artist, Text) and not artist.get_text()
            if id(artist) not in keep and not empty:
                artist.set_visible(False)
    fig.patch.set_visible(False)

    class Still(Artist):
        def draw(self, renderer: Any) -> None:
            gc = renderer.new_gc()
            renderer.draw_image(gc, 0, 0, still)
            gc.restore()

    painted = Still()
    painted.set_zorder(-1)
    fig.add_artist(painted)


def animation_target(path: str | Path) -> Path:
    """``path`` if an animation can be written there with what is installed: a ``.gif``, or an
    ``.mp4`` where ffmpeg is; checked before a run, so that it never fails after one.

    Parameters
    ----------
    path : str or Path
        The animation's file.

    Raises
    ------
    ConfigError
        Another suffix.
    MissingDependency
        An ``.mp4`` without ffmpeg.
    """
    _pyplot()
    from matplotlib import animation as mpl_animation

    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError(f"--animate {target}: an animation is a .gif or an .mp4")
    if suffix == ".mp4" and not mpl_animation.writers.is_available("ffmpeg"):
        raise MissingDependency(f"{target.name}: writing .mp4 needs ffmpeg; write a .gif instead")
    return target


def animate(
    sim: SimResult,
    path: str | Path,
    *,
    stride: int = 0,
    dpi: int | None = None,
    width: int = WIDTH,
    follow: float | None = None,
    progress: bool = False,
) -> Path:
    """Write the run's :func:`animation` to a file: ``.gif`` through Pillow; ``.mp4`` through
    ffmpeg, where it is installed.

    Parameters
    ----------
    sim : SimResult
        A closed-loop run.
    path : str or Path
        The file to write, ``.gif`` or ``.mp4``.
    stride, dpi, width, follow
        As :func:`animation` takes them.
    progress : bool
        Show a progress bar over the frames on stderr (tqdm, with the ``plot`` extra).

    Returns
    -------
    Path
        The file written.
    """
    plt = _pyplot()
    from matplotlib import animation as mpl_animation

    target = animation_target(path)
    suffix = target.suffix.lower()
    film = _film(sim, stride, dpi, width, follow)
    moving = film.moving
    if film.follows:  # the view moves: all the axes hold but the legend beside them
        ax = film.fig.axes[0]
        moving = [a for a in ax.get_children() if a is not ax.get_legend()]
        # The first frame's square view, not the whole map's: the axes keep their aspect by
        # shrinking their box, and the legend is placed beside the box.
        film.draw(film.frames[0])
    _paint_still_once(film.fig, moving)
    fps = max(1, round(1e3 / film.interval_ms))
    target.parent.mkdir(parents=True, exist_ok=True)
    writer = gif_writer(fps) if suffix == ".gif" else mpl_animation.FFMpegWriter(fps=fps)
    # Each frame drawn once, by the writer's grab: matplotlib's Animation.save draws it twice
    # more (its own draw, and the canvas's draw_idle after it) to the same pixels.
    with atomic_write(target) as tmp, writer.saving(film.fig, tmp, film.dpi):
        for k in _progress(film.frames, progress, target.name):
            film.draw(k)
            writer.grab_frame()
    plt.close(film.fig)
    return target


def gif_writer(fps: int) -> Any:
    """A matplotlib movie writer of GIFs through Pillow that makes each frame a 256-colour
    picture as it is grabbed, with Pillow's fast octree: matplotlib's Pillow writer leaves it
    to Pillow's default (median cut, when the GIF is saved), which took 46 ms a frame of
    1024 px, 6 of a paper run's 18 s; the octree takes 9 ms.

    Parameters
    ----------
    fps : int
        Frames per second.
    """
    import io

    from matplotlib.animation import AbstractMovieWriter
    from PIL import Image

    class OctreeWriter(AbstractMovieWriter):
        frames: list[Any]

        def setup(self, fig: Any, outfile: Any, dpi: float | None = None) -> None:
            super().setup(fig, outfile, dpi=dpi)
            self.frames = []

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            buf = io.BytesIO()
            self.fig.savefig(buf, **{**savefig_kwargs, "format": "rgba", "dpi": self.dpi})
            rgba = Image.frombuffer("RGBA", self.frame_size, buf.getvalue(), "raw", "RGBA", 0, 1)
            picture = rgba.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE)
            self.frames.append(picture)

        def finish(self) -> None:
            first, *rest = self.frames
            first.save(
                self.outfile,
                format="GIF",
                save_all=True,
                append_images=rest,
                duration=round(1000 / self.fps),
                loop=0,
            )

    return OctreeWriter(fps=fps)


def _progress(frames: list[int], show: bool, name: str) -> Iterable[int]:
    """``frames``, with a progress bar on stderr (tqdm) when ``show``."""
    if not show:
        return frames
    try:
        from tqdm import tqdm
    except ImportError as exc:
        hint = install_line("tqdm", "plot")
        raise MissingDependency(f"a progress bar needs tqdm: {hint}") from exc
    return cast(Iterable[int], tqdm(frames, desc=name, unit="frame", leave=False))
