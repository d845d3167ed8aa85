"""The paper's figures from a run (extra ``plot``: matplotlib)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linmpc.constraints.cuts import stage_cuts
from linmpc.defaults import MAX_FIGURE_DPI
from linmpc.errors import ConfigError, MissingDependency, install_line
from linmpc.io import atomic_write
from linmpc.obstacles.points import Points
from linmpc.scenarios.files import safe_name
from linmpc.scenarios.planning import Plan
from linmpc.sim.metrics import kinetic_energy, reference_positions, tracking_errors
from linmpc.sim.result import SimResult

Array = NDArray[np.float64]


FORMATS = ("png", "svg", "pdf")
"""The figure formats: ``png`` (raster, ``dpi`` dots per inch) or a vector format."""
DPI = 110
"""Dots per inch of a PNG figure unless told otherwise."""


def save_figure(fig: Any, path: Path, *, fmt: str = "png", dpi: int = DPI) -> Path:
    """Save ``fig`` as ``path`` with the suffix of ``fmt``, atomically
    (:func:`linmpc.io.atomic_write`), and return the file's path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : Path
        The file; its suffix becomes ``fmt``'s.
    fmt : {"png", "svg", "pdf"}
        The format.
    dpi : int
        Dots per inch (of a PNG, and of what a vector figure rasterises), at most
        :data:`linmpc.defaults.MAX_FIGURE_DPI`.
    """
    if fmt not in FORMATS:
        raise MissingDependency(f"figure format {fmt!r}: use one of {', '.join(FORMATS)}")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 1 <= dpi <= MAX_FIGURE_DPI:
        raise ConfigError(
            f"figure dpi must be a whole number from 1 to {MAX_FIGURE_DPI}, got {dpi!r}"
        )
    target = path.with_suffix("." + fmt)
    with atomic_write(target) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt)
    return target


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:
        hint = install_line("matplotlib", "plot")
        raise MissingDependency(f"plots need matplotlib: {hint}") from exc
    return plt


def drawable(text: str) -> str:
    """``text`` with each character that matplotlib's font cannot draw replaced by ``?``: a
    scenario's name in a title, where such a character would draw as an empty box and warn
    (``Glyph ... missing``) once a figure.

    Parameters
    ----------
    text : str
        The text, a scenario's name say.
    """
    if text.isascii():
        return text
    return "".join(c if _has_glyph(c) else "?" for c in text)


@functools.lru_cache(maxsize=1024)
def _has_glyph(char: str) -> bool:
    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font

    font = FT2Font(font_manager.findfont(font_manager.FontProperties()))
    return char.isascii() or font.get_char_index(ord(char)) != 0


_FREE, _OCCUPIED, _UNKNOWN = (1.0, 1.0, 1.0), (0.3, 0.3, 0.3), (0.72, 0.8, 0.9)
"""Map cell colours: free white, occupied dark grey, unknown (map_saver's grey) pale blue."""


def map_view(plan: Plan, margin: float = 1.0) -> tuple[float, float, float, float]:
    """The part of the arena a map figure shows, (x0, y0, x1, y1) in metres.

    The whole arena, or for a ROS map the part it has mapped (its known cells) together with
    the start, the goal, the path and the surprises, plus ``margin``: a small yard on a large
    canvas of unknown cells then fills the figure.

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    margin : float
        Metres added on every side (clipped to the arena).
    """
    sc = plan.scenario
    grid = sc.map_grid
    x0, y0, x1, y1 = sc.bounds
    if grid is None or grid.unknown is None or not grid.unknown.any():
        return x0, y0, x1, y1
    known = np.argwhere(~grid.unknown)
    points = [plan.path, np.array([sc.start[:2], sc.goal])]
    if len(known):
        points.append(grid.centers(known[[known[:, 0].argmin(), known[:, 0].argmax()]]))
        points.append(grid.centers(known[[known[:, 1].argmin(), known[:, 1].argmax()]]))
    points += [np.array(s.bounds(s.t0)).reshape(2, 2) for s in plan.surprises]
    pts = np.vstack(points)
    lo = np.maximum(pts.min(axis=0) - margin - grid.resolution, (x0, y0))
    hi = np.minimum(pts.max(axis=0) + margin + grid.resolution, (x1, y1))
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def draw_map(ax: Any, plan: Plan, *, surprises: bool = True) -> None:
    """Draw the arena, the known obstacles and (optionally) the surprises on ``ax``.

    A ROS map is drawn cell by cell, occupied and unknown cells in their own colours, and
    cropped to :func:`map_view`.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    plan : Plan
        The planned scenario.
    surprises : bool
        Also draw the surprises where they appear.
    """
    plt = _pyplot()
    sc = plan.scenario
    x0, y0, x1, y1 = map_view(plan)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if sc.map_grid is not None:
        _draw_cells(ax, sc.map_grid, (x0, y0, x1, y1))
    drawn = {id(b) for b in sc.map_boxes}  # the map's image shows those
    for i, ob in enumerate(ob for ob in plan.known if id(ob) not in drawn):
        label = "known obstacle" if i == 0 else None
        if isinstance(ob, Points):  # a cloud is its points, not the polygon through them
            ax.plot(*ob.xy.T, ".", ms=2, color="0.35", label=label)
        else:
            ax.add_patch(plt.Polygon(ob.outline(), closed=True, color="0.35", label=label))
    if surprises:
        _draw_surprises(ax, plan)
    ax.plot(*sc.start[:2], "go", label="start")
    ax.plot(*sc.goal, "r*", markersize=12, label="goal")


def _draw_cells(ax: Any, grid: Any, view: tuple[float, float, float, float]) -> None:
    """One image of the map's cells inside ``view`` (rather than a patch per merged box), with
    legend entries for its occupied and unknown cells."""
    x0, y0, x1, y1 = view
    (ox, oy), res = grid.origin, grid.resolution
    c0, r0 = max(0, math.floor((x0 - ox) / res)), max(0, math.floor((y0 - oy) / res))
    c1 = min(grid.shape[1], math.ceil((x1 - ox) / res))
    r1 = min(grid.shape[0], math.ceil((y1 - oy) / res))
    occupied = grid.occupied[r0:r1, c0:c1]
    unknown = np.zeros_like(occupied) if grid.unknown is None else grid.unknown[r0:r1, c0:c1]
    image = np.empty((*occupied.shape, 3))
    image[:] = _FREE
    image[occupied] = _OCCUPIED
    image[unknown] = _UNKNOWN
    ax.imshow(
        image,
        origin="lower",
        extent=(ox + c0 * res, ox + c1 * res, oy + r0 * res, oy + r1 * res),
        interpolation="nearest",
    )
    ax.fill([], [], color=_OCCUPIED, label="occupied (map)")  # legend entries only
    if unknown.any():
        ax.fill([], [], color=_UNKNOWN, label="unknown (map)")


def legend_outside(ax: Any, **kwargs: Any) -> Any:
    """The legend to the right of the axes, so it never covers the path or the robot.

    Parameters
    ----------
    ax : matplotlib Axes
        The axes.
    **kwargs
        Passed on to :meth:`matplotlib.axes.Axes.legend`.
    """
    kwargs.setdefault("fontsize", 8)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def _draw_track(ax: Any, disc: Any, until: float) -> None:
    """A moving disc's track from when it appears, with its centre marked every 5 s."""
    times = disc.t0 + np.arange(0.0, max(until - disc.t0, 0.0) + 1e-9, 5.0)
    if len(times) < 2:
        return
    centres = np.array([disc.center_at(t) for t in times])
    ax.plot(*centres.T, ":", color="tab:blue", lw=1)
    ax.plot(*centres.T, ".", color="tab:blue", ms=4)
    for (x, y), t in zip(centres, times, strict=True):
        ax.annotate(
            f"{t:.0f} s",
            (x, y),
            fontsize=6,
            color="tab:blue",
            xytext=(3, 3),
            textcoords="offset points",
        )


def map_figure(plan: Plan, width: float = 6.0) -> tuple[Any, Any]:
    """A figure and axes sized to the aspect of :func:`map_view` (no empty bands for a long
    arena), with room on the right for :func:`legend_outside`.

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    width : float
        Width of the map's axes in inches; the figure is 2 inches wider, for the legend.
    """
    plt = _pyplot()
    x0, y0, x1, y1 = map_view(plan)
    height = min(max(2.5, width * (y1 - y0) / (x1 - x0) + 0.6), 2.0 * width)
    fig, ax = plt.subplots(figsize=(width + 2.0, height))
    return fig, ax


def save_plan(plan: Plan, out_dir: str | Path, *, fmt: str = "png", dpi: int = DPI) -> Path:
    """Write the paper's Fig. 2, the path planned by A* on the map, as ``fig2_path.png`` in
    ``out_dir``; return its path.

    Parameters
    ----------
    plan : Plan
        The planned scenario.
    out_dir : str or Path
        Directory for the PNG file (created if needed).
    fmt : {"png", "svg", "pdf"}
        The files' format.
    dpi : int
        Dots per inch.
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = map_figure(plan)
    draw_map(ax, plan, surprises=False)
    ax.plot(*plan.grid.centers(plan.grid_path.cells).T, color="0.6", lw=1, label="A* cells")
    ax.plot(*plan.path.T, "k--", lw=1.5, label="planned path")
    ax.set_title("Path planned by A*")
    legend_outside(ax)
    fig.tight_layout()
    path = save_figure(fig, out / "fig2_path", fmt=fmt, dpi=dpi)
    plt.close(fig)
    return path


def save_figures(
    sim: SimResult, out_dir: str | Path, *, fmt: str = "png", dpi: int = DPI
) -> list[Path]:
    """Write the paper's figures into ``out_dir`` (PNG, or ``fmt``) and return their paths.

    Fig. 2 the planned path; Figs. 4-6 the trajectory with the obstacles and the surprise;
    Figs. 7-8 linear and angular velocity; Fig. 9 kinetic energy; Fig. 10 x and y error; and
    ``fig_horizon.png``, what the MPC predicted where it came nearest the obstacles
    (:func:`horizon_figure`).

    Parameters
    ----------
    sim : SimResult
        A closed-loop run.
    out_dir : str or Path
        Directory for the PNG files (created if needed).
    fmt : {"png", "svg", "pdf"}
        The files' format.
    dpi : int
        Dots per inch.
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = sim.plan
    written: list[Path] = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        written.append(save_figure(fig, out / name, fmt=fmt, dpi=dpi))
        plt.close(fig)

    written.append(save_plan(plan, out, fmt=fmt, dpi=dpi))

    fig, ax = map_figure(plan)
    draw_map(ax, plan)
    ax.plot(*plan.path.T, "k--", lw=1, label="planned path")
    for t0, replanned in sim.references[1:]:
        ax.plot(*replanned.states[:, :2].T, "b:", lw=1.2, label=f"replanned at {t0:.1f} s")
    ax.plot(sim.states[:, 0], sim.states[:, 1], "r-", lw=1.8, label="MPC trajectory")
    ax.set_title("MPC tracking and obstacle avoidance")
    legend_outside(ax)
    save(fig, "fig4_trajectory")

    t = sim.times[:-1]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    axes[0].plot(t, sim.velocities[:, 0], label="v")
    axes[0].plot(
        plan.reference.dt * np.arange(len(plan.reference.inputs)),
        plan.reference.inputs[:, 0],
        "k--",
        lw=0.8,
        label="reference",
    )
    axes[0].set_ylabel("v [m/s]")
    axes[0].legend()
    axes[1].plot(t, sim.velocities[:, 1], color="tab:orange")
    axes[1].set_ylabel("w [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title("Linear and angular velocity")
    save(fig, "fig7_8_velocities")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    mass = plan.scenario.mass
    ax.plot(t, kinetic_energy(sim.velocities[:, 0], mass))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("kinetic energy [J]")
    ax.set_title(f"Kinetic energy m v^2 / 2 (m = {mass:g} kg)")
    save(fig, "fig9_energy")

    ref = reference_positions(sim)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(sim.times, sim.states[:, 0] - ref[:, 0], label="x error")
    ax.plot(sim.times, sim.states[:, 1] - ref[:, 1], label="y error")
    ax.plot(sim.times, tracking_errors(sim), "k:", lw=0.8, label="|error|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error [m]")
    ax.set_title("Tracking error")
    ax.legend()
    save(fig, "fig10_error")

    save(horizon_figure(sim), "fig_horizon")
    return written


def save_comparison(
    sims: dict[str, SimResult],
    out_dir: str | Path,
    name: str,
    *,
    fmt: str = "png",
    dpi: int = DPI,
) -> list[Path]:
    """Controllers side by side on one scenario: trajectories on the map; v, w and kinetic energy
    over time; a histogram of step times. Returns the paths written into ``out_dir``.

    Parameters
    ----------
    sims : mapping of str to SimResult
        Runs of the same scenario, by controller label.
    out_dir : str or Path
        Directory for the PNG files (created if needed).
    name : str
        File name prefix, usually the scenario's name.
    fmt : {"png", "svg", "pdf"}
        The files' format.
    dpi : int
        Dots per inch.
    """
    plt = _pyplot()
    prefix = safe_name(name)  # a scenario's name never decides where a file goes
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    first = next(iter(sims.values()))
    written = []

    fig, ax = map_figure(first.plan)
    draw_map(ax, first.plan)
    ax.plot(*first.plan.path.T, color="0.5", ls=(0, (1, 1)), lw=1, label="planned path")
    styles = {label: _style(i) for i, label in enumerate(sims)}
    for label, sim in sims.items():
        ax.plot(sim.states[:, 0], sim.states[:, 1], lw=1.6, label=label, **styles[label])
    ax.set_title(f"{drawable(name)}: trajectories")
    legend_outside(ax)
    fig.tight_layout()
    written.append(save_figure(fig, out / f"{prefix}_trajectories", fmt=fmt, dpi=dpi))
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for label, sim in sims.items():
        t = sim.times[:-1]
        style = styles[label]
        axes[0].plot(t, sim.velocities[:, 0], lw=1, label=label, **style)
        axes[1].plot(t, sim.velocities[:, 1], lw=1, **style)
        energy = kinetic_energy(sim.velocities[:, 0], sim.plan.scenario.mass)
        axes[2].plot(t, energy, lw=1, **style)
    axes[0].set_ylabel("v [m/s]")
    axes[1].set_ylabel("w [rad/s]")
    axes[2].set_ylabel("kinetic energy [J]")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"{drawable(name)}: speeds and kinetic energy")
    fig.tight_layout()
    written.append(save_figure(fig, out / f"{prefix}_inputs", fmt=fmt, dpi=dpi))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    times = {
        label: 1e3 * np.array([r.step_time_s for r in sim.records]) for label, sim in sims.items()
    }
    every = np.concatenate([t[t > 0] for t in times.values()] or [np.ones(1)])
    # Log bins over the data's own range, a little wider, so the axis fits what was measured.
    bins = np.logspace(np.log10(every.min()) - 0.05, np.log10(every.max()) + 0.05, 60)
    for label, ms in times.items():  # outlines, not fills: one run's bars never hide another's
        ax.hist(ms, bins=bins, histtype="step", lw=1.4, label=label, **styles[label])
    ax.set_xscale("log")
    ax.set_xlabel("step time [ms]")
    ax.set_ylabel("steps")
    ax.set_title(f"{drawable(name)}: step times")
    ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(save_figure(fig, out / f"{prefix}_step_times", fmt=fmt, dpi=dpi))
    plt.close(fig)
    return written


LINE_STYLES = ("-", "--", "-.", ":")
"""The line styles comparison plots cycle through, with the colours: runs that lie on top of
each other stay apart in a printed grey-scale figure too."""


def _style(i: int) -> dict[str, Any]:
    """The colour and line style of the ``i``-th run of a comparison."""
    return {"color": f"C{i % 10}", "ls": LINE_STYLES[i % len(LINE_STYLES)]}


def cut_segments(sim: SimResult, k: int, length: float = 3.0) -> Array:
    """The obstacle cuts near the horizon MPC step ``k`` predicted, as line segments: for each
    obstacle in reach, the half-plane boundary at the predicted stage nearest to it (the tracker's
    cut at that stage: see :func:`linmpc.constraints.cuts.stage_cuts`), ``length`` metres long.

    Parameters
    ----------
    sim : SimResult
        A closed-loop run.
    k : int
        The step.
    length : float
        Metres.

    Returns
    -------
    ndarray (n, 2, 2)
        Each segment's two ends, metres.
    """
    from linmpc.obstacles import ObstacleSet
    from linmpc.scenarios.factory import mpc_config
    from linmpc.sim.loop import visible_obstacles

    rec = sim.records[k]
    if len(rec.states) < 2:
        return np.zeros((0, 2, 2))
    cfg = mpc_config(sim.plan.scenario, horizon=len(rec.states) - 1, dt=sim.plan.reference.dt)
    pts, headings = rec.states[1:, :2], rec.states[1:, 2]
    times = sim.times[k] + cfg.step * np.arange(1, len(pts) + 1)
    seen = ObstacleSet(visible_obstacles(sim.plan, sim.times[k])).near(pts, times, cfg.reach)
    if len(seen) == 0:
        return np.zeros((0, 2, 2))
    normal, offset, clear = stage_cuts(
        seen,
        pts,
        headings,
        times,
        sim.states[k, :2],
        cfg.robot_radius + cfg.obstacle_margin,
        cfg.arena,
        turn=cfg.turn_cuts,
    )
    stage = clear.argmin(axis=0)  # per obstacle, its nearest stage
    keep = clear[stage, np.arange(clear.shape[1])] < cfg.reach
    cols = np.flatnonzero(keep)
    n = normal[stage[cols], cols]
    p = pts[stage[cols]]
    foot = p - (np.einsum("ij,ij->i", n, p) - offset[stage[cols], cols])[:, None] * n
    along = np.column_stack([-n[:, 1], n[:, 0]]) * (length / 2)
    return np.stack([foot - along, foot + along], axis=1)


def horizon_figure(sim: SimResult, times: Sequence[float] | None = None) -> Any:
    """What the MPC planned at chosen times: one panel per time with the map, the trajectory so
    far, the predicted horizon and its obstacle cuts (:func:`cut_segments`), zoomed on the robot.

    Parameters
    ----------
    sim : SimResult
        A closed-loop run.
    times : sequence of float, optional
        Seconds; by default the three steps where the robot came nearest an obstacle, or
        evenly spaced ones.

    Returns
    -------
    matplotlib Figure
    """
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    steps = [_step_at(sim, t) for t in times] if times is not None else _nearest_steps(sim)
    fig, axes = plt.subplots(1, len(steps), figsize=(4.2 * len(steps) + 1.8, 4.4), squeeze=False)
    view = 2.5 * max(sim.plan.scenario.v_max * sim.plan.reference.dt * 20, 1.0)
    for ax, k in zip(axes[0], steps, strict=True):
        draw_map(ax, sim.plan, surprises=False)
        _draw_surprises(ax, sim.plan, sim.times[k])
        ax.plot(*sim.plan.path.T, "k--", lw=0.8, label="planned path")
        ax.plot(sim.states[: k + 1, 0], sim.states[: k + 1, 1], "r-", lw=1.5, label="trajectory")
        predicted = sim.records[k].states
        ax.plot(predicted[:, 0], predicted[:, 1], "b.-", lw=1, ms=3, label="predicted horizon")
        ax.add_collection(
            LineCollection(
                list(cut_segments(sim, k)),
                colors="m",
                lw=2.0,
                zorder=4,
                label="obstacle cuts",
            )
        )
        x, y = sim.states[k, :2]
        ax.set_xlim(x - view, x + view)
        ax.set_ylim(y - view, y + view)
        ax.set_title(f"t = {sim.times[k]:.1f} s")
    legend_outside(axes[0, -1], fontsize=7)
    fig.suptitle(f"{drawable(sim.plan.scenario.name)}: what the MPC predicts")
    fig.tight_layout()
    return fig


def _draw_surprises(ax: Any, plan: Plan, t: float | None = None) -> None:
    """The surprises seen by time ``t``, where they are then (with None: each where it appears),
    and the moving ones' tracks. A bold edge keeps a small one visible on a large map."""
    plt = _pyplot()
    seen = [s for s in plan.surprises if t is None or s.t0 <= t + 1e-9]
    labelled: set[str] = set()
    for s in seen:
        moving = s.velocity != (0.0, 0.0)
        kind = "moving surprise (track, time marks)" if moving else "surprise"
        ax.add_patch(
            plt.Polygon(
                s.outline(s.t0 if t is None else t),
                closed=True,
                facecolor="tab:cyan" if moving else "tab:blue",
                edgecolor="navy",
                lw=1.5,
                alpha=0.75,
                label=None if kind in labelled else kind,
            )
        )
        labelled.add(kind)
        if moving:
            _draw_track(ax, s, plan.reference.duration)


def _step_at(sim: SimResult, t: float) -> int:
    return int(np.clip(round(t / sim.plan.reference.dt), 0, len(sim.records) - 1))


def _nearest_steps(sim: SimResult, count: int = 3) -> list[int]:
    """The steps, at least a second apart, where the robot came nearest an obstacle; evenly
    spaced steps without obstacles."""
    from linmpc.obstacles import ObstacleSet

    K = len(sim.records)
    obstacles = [*sim.plan.known, *sim.plan.surprises]
    if not obstacles:
        return [int(k) for k in np.linspace(0, K - 1, count + 2)[1:-1]]
    everything = ObstacleSet(obstacles)
    since = everything.since
    clear = everything.least_clearance(sim.states[:K, :2], sim.times[:K], since)
    gap = max(1, round(1.0 / sim.plan.reference.dt))
    chosen: list[int] = []
    for k in np.argsort(clear):
        if all(abs(int(k) - c) >= gap for c in chosen):
            chosen.append(int(k))
        if len(chosen) == count:
            break
    return sorted(chosen)


MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
"""Pareto plots' markers, one a horizon."""

_FAMILIES = ("Blues", "Oranges", "Greens", "Purples", "Reds", "Greys")
"""Colour maps of the Pareto plots, one a controller; its shades tell the settings apart."""


def _swept(rows: list[dict[str, Any]]) -> list[str]:
    """The settings columns of a results table (``mpc.*``, ``navigation.*``)."""
    return sorted({k for r in rows for k in r if k.split(".")[0] in ("mpc", "navigation")})


def sweep_figures(
    rows: list[dict[str, Any]], out_dir: str | Path, *, fmt: str = "png", dpi: int = DPI
) -> list[Path]:
    """Figures of a sweep's results table: two Pareto plots (step time against tracking error,
    energy against time to goal), one point per run, told apart by controller (colour family),
    horizon (marker) and setting (shade); and, when the sweep varied two settings, a heat map of
    the median tracking error over them.

    Parameters
    ----------
    rows : list of dict
        The rows of a results table (:func:`linmpc.io.read_table`).
    out_dir : str or Path
        Directory for the files (created if needed).
    fmt : {"png", "svg", "pdf"}
        The files' format.
    dpi : int
        Dots per inch.
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if not r.get("error")]
    settings = _swept(rows)

    def group(r: dict[str, Any]) -> tuple[str, str, str]:
        combo = ", ".join(f"{k.split('.', 1)[1]}={r.get(k)}" for k in settings)
        return f"{r.get('controller')}:{r.get('solver')}", str(r.get("horizon")), combo

    groups = sorted({group(r) for r in ok})
    kinds = sorted({g[0] for g in groups})
    horizons = sorted({g[1] for g in groups}, key=lambda h: (len(h), h))
    combos = sorted({g[2] for g in groups})
    written = []
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for g in groups:
        mine = [r for r in ok if group(r) == g]
        family = plt.get_cmap(_FAMILIES[kinds.index(g[0]) % len(_FAMILIES)])
        shade = 0.85 - 0.5 * combos.index(g[2]) / max(len(combos) - 1, 1)
        look = {
            "color": family(shade),
            "marker": MARKERS[horizons.index(g[1]) % len(MARKERS)],
            "s": 18,
            "edgecolors": "k",
            "linewidths": 0.4,
        }
        label = f"{g[0]} N={g[1]}" + (f" {g[2]}" if g[2] else "")
        axes[0].scatter(
            [r["step_time_ms.median"] for r in mine],
            [r["tracking_rmse_m"] for r in mine],
            label=label,
            **look,
        )
        reached = [r for r in mine if r.get("time_to_goal_s") not in (None, "")]
        axes[1].scatter(
            [r["time_to_goal_s"] for r in reached], [r["energy"] for r in reached], **look
        )
    axes[0].set_xscale("log")
    axes[0].set_xlabel("median step time [ms]")
    axes[0].set_ylabel("tracking RMSE [m]")
    axes[0].set_title("Speed against tracking")
    axes[1].set_xlabel("time to goal [s]")
    axes[1].set_ylabel("energy, sum of v^2 dt [m^2/s]")
    axes[1].set_title("Energy against time to goal (runs that reached)")
    if groups:  # one legend for both plots, beside the second
        legend_outside(axes[1], handles=axes[0].collections, fontsize=7)
    fig.tight_layout()
    written.append(save_figure(fig, out / "sweep_pareto", fmt=fmt, dpi=dpi))
    plt.close(fig)
    if len(settings) >= 2:
        a, b = settings[:2]
        xs = sorted({r[a] for r in ok if r.get(a) is not None}, key=str)
        ys = sorted({r[b] for r in ok if r.get(b) is not None}, key=str)
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                vals = [r["tracking_rmse_m"] for r in ok if r.get(a) == x and r.get(b) == y]
                if vals:
                    grid[i, j] = float(np.median(vals))
        fig, ax = plt.subplots(figsize=(6, 4.5))
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.set_yticks(range(len(ys)), [str(y) for y in ys])
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.set_title("Median tracking RMSE [m]")
        fig.colorbar(image, ax=ax, label="median tracking RMSE [m]")
        fig.tight_layout()
        written.append(save_figure(fig, out / "sweep_heatmap", fmt=fmt, dpi=dpi))
        plt.close(fig)
    return written
