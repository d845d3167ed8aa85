"""The ``linmpc`` command: demo, run, plan, bench, solvers (see :doc:`/cli`).

Exit codes: 0 the run completed (goal reached or not), 2 bad input or usage, 1 internal error.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from linmpc import defaults
from linmpc.defaults import CONTROLLERS
from linmpc.errors import ConfigError, LinmpcError, ScenarioWarning, install_line

if TYPE_CHECKING:
    from linmpc.sim.result import SimResult

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE = 0, 1, 2
DEFAULT_OUT = "linmpc-out"  # demo, and run without --out, write to DEFAULT_OUT/SCENARIO_NAME


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _at_most(high: int, bound: str) -> Any:
    """An argparse type: a whole number from 1 to ``high``, the bound named ``bound``."""

    def parse(text: str) -> int:
        value = _positive_int(text)
        if value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high} ({bound}), got {value}")
        return value

    return parse


_FIGURE_DPI = _at_most(defaults.MAX_FIGURE_DPI, "linmpc.defaults.MAX_FIGURE_DPI")


def _named(text: str) -> str:
    """A name given on the command line: empty is refused (it would run the defaults)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "give a name, not an empty string (linmpc solvers lists them)"
        )
    return text.strip()


def _metres(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be metres, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be metres >= 0, got {text!r}")
    return value


def _figure_options(parser: argparse.ArgumentParser) -> None:
    """``--format`` and ``--dpi``, for a verb that writes figures."""
    parser.add_argument(
        "--format", choices=("png", "svg", "pdf"), default="png", help="the figures' format"
    )
    parser.add_argument(
        "--dpi", type=_FIGURE_DPI, default=110, help="the figures' dots per inch (at most 600)"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``linmpc`` command; each verb's sub-parser names its handler
    (``args.handler``)."""
    p = _Parser(prog="linmpc", description="A* + linear time-varying MPC path tracking.")
    from linmpc import __version__

    p.add_argument("--version", action="version", version=f"linmpc {__version__}")
    p.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    for verb in (_demo_parser, _run_parser, _plan_parser, _bench_parser, _sweep_parser):
        verb(sub)
    sub.add_parser("solvers", help="list the QP solvers available here").set_defaults(
        handler=_solvers
    )
    sub.add_parser(
        "scenarios", help="list the shipped scenarios (names that run and bench take)"
    ).set_defaults(handler=_scenarios)
    return p


Verbs = Any  # argparse's _SubParsersAction


def _demo_parser(sub: Verbs) -> None:
    demo = sub.add_parser("demo", help="the paper's scenario, end to end")
    demo.add_argument(
        "--out",
        default=None,
        help="directory for the figures and result.json (default: linmpc-out/paper, as run)",
    )
    demo.add_argument(
        "--solver", type=_named, default=None, help="QP solver name (default: the scenario's)"
    )
    demo.add_argument("--no-plots", action="store_true", help="skip the figures")
    _figure_options(demo)
    demo.set_defaults(handler=_demo)


def _run_parser(sub: Verbs) -> None:
    run = sub.add_parser("run", help="one closed-loop run of a scenario file")
    run.add_argument(
        "scenario", help="scenario TOML file, or a shipped scenario's name (linmpc scenarios)"
    )
    run.add_argument(
        "--solver",
        type=_named,
        default=None,
        help="QP solver name for the LTV tracker (default: the scenario's); the NMPC's is ipopt",
    )
    run.add_argument("--controller", choices=("ltv", "nmpc"), default="ltv")
    run.add_argument("--horizon", type=_positive_int, default=None, help="MPC horizon N")
    run.add_argument(
        "--out",
        default=None,
        help="directory for the figures and result.json (default: linmpc-out/SCENARIO_NAME, "
        "unless --no-plots)",
    )
    run.add_argument("--json", default=None, help="write the result JSON here")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    _figure_options(run)
    run.add_argument(
        "--animate", default=None, help="write an animation of the run here (.gif, or .mp4)"
    )
    run.add_argument(
        "--animate-width",
        type=_at_most(defaults.MAX_ANIMATION_WIDTH, "linmpc.defaults.MAX_ANIMATION_WIDTH"),
        default=1024,
        help="the frames' width, pixels (320 to 3840)",
    )
    run.add_argument(
        "--animate-dpi",
        type=_FIGURE_DPI,
        default=None,
        help="the frames' dots per inch (default: 100, less in a frame too narrow for it)",
    )
    run.add_argument(
        "--animate-stride",
        type=_positive_int,
        default=None,
        help="control steps per frame (default: at most 150 frames)",
    )
    run.add_argument(
        "--animate-follow",
        type=_metres,
        default=None,
        help="half-width in metres of a view that follows the robot; 0 for the whole map "
        "(default: follow when the robot would be under 20 px across on the whole map)",
    )
    run.set_defaults(handler=_run)


def _plan_parser(sub: Verbs) -> None:
    plan = sub.add_parser("plan", help="plan a scenario only: its path, clearance and time")
    plan.add_argument(
        "scenario", help="scenario TOML file, or a shipped scenario's name (linmpc scenarios)"
    )
    plan.add_argument("--out", default=None, help="directory for plan.json and the path figure")
    plan.set_defaults(handler=_plan)


def _bench_parser(sub: Verbs) -> None:
    bench = sub.add_parser("bench", help="every controller on every scenario")
    bench.add_argument("scenarios", nargs="+", help="scenario TOML files or shipped names")
    bench.add_argument(
        "--controllers",
        type=_named,
        default=None,
        help=f"comma-separated KIND:SOLVER list (default: {CONTROLLERS})",
    )
    bench.add_argument("--horizon", type=_positive_int, default=None, help="MPC horizon N")
    bench.add_argument("--json", default=None, help="write the results (a JSON list) here")
    bench.add_argument("--out", default=None, help="directory for the comparison plots")
    bench.add_argument("--no-plots", action="store_true", help="skip the plots")
    _figure_options(bench)
    bench.add_argument(
        "--resume",
        action="store_true",
        help="keep the finished runs already in --json and run only the others",
    )
    _engine_options(bench)
    bench.set_defaults(handler=_bench)


def _sweep_parser(sub: Verbs) -> None:
    sweep = sub.add_parser("sweep", help="the product of scenarios, controllers and settings")
    sweep.add_argument("sweep", nargs="?", default=None, help="sweep TOML file")
    sweep.add_argument(
        "--out",
        default=None,
        help="results table (.csv, or .parquet; default: SWEEP-results.csv); with --report, "
        "the folder for the figures",
    )
    sweep.add_argument("--resume", action="store_true", help="keep finished rows, run the rest")
    sweep.add_argument(
        "--report",
        default=None,
        help="summarise a results table instead (its figures too, with --out DIR)",
    )
    _figure_options(sweep)
    _engine_options(sweep)
    sweep.set_defaults(handler=_sweep)


def _engine_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--workers", type=_positive_int, default=None, help="a Dask LocalCluster of N workers"
    )
    group.add_argument(
        "--scheduler", default=None, help="an existing Dask scheduler, e.g. tcp://HOST:8786"
    )


def paper_scenario_path() -> Path:
    """Path of the paper's scenario file."""
    from linmpc.scenarios.files import scenario_dir

    return scenario_dir() / "paper.toml"


def run_scenario(
    path: str | Path,
    *,
    solver: str | None = None,
    controller: str = "ltv",
    horizon: int | None = None,
) -> tuple[Any, dict[str, Any]]:
    """Load, plan and simulate one scenario; return the simulation and its result JSON."""
    from linmpc.experiments.tasks import run_one
    from linmpc.scenarios.factory import ControllerSpec, parse_controllers
    from linmpc.scenarios.files import load_scenario
    from linmpc.scenarios.planning import plan

    scenario = load_scenario(path)
    if controller == "nmpc":
        if solver not in (None, "ipopt"):
            raise ConfigError(
                f"--controller nmpc solves with Ipopt only, not --solver {solver}: drop --solver "
                "(or give --solver ipopt); --solver names the LTV tracker's QP solver"
            )
        spec = parse_controllers("nmpc:ipopt")[0]
    else:
        spec = ControllerSpec("ltv", solver or scenario.mpc.solver)
    return run_one(plan(scenario), spec, horizon)


def _bench(args: argparse.Namespace) -> None:
    from linmpc.experiments.bench import load_results, run_bench
    from linmpc.experiments.report import problems, results_table
    from linmpc.io import write_json
    from linmpc.scenarios.factory import check_unique, parse_controllers

    specs = parse_controllers(args.controllers or CONTROLLERS)
    if args.controllers is None:  # the default list: what is installed here
        import importlib.util

        missing = [
            s for s in specs if s.kind == "nmpc" and importlib.util.find_spec("casadi") is None
        ]
        if missing:
            print(
                f"(left out {', '.join(s.label for s in missing)}: CasADi is not installed; "
                f"{install_line('casadi', 'nonlinear')})",
                file=sys.stderr,
            )
            specs = [s for s in specs if s not in missing]
    check_unique(specs)
    if args.resume and not args.json:
        raise ConfigError("--resume needs --json FILE: the results to resume from")
    earlier = load_results(args.json) if args.resume else []
    done: list[dict[str, Any]] = list(earlier)

    def keep(res: dict[str, Any]) -> None:
        done.append(res)
        if args.json:  # every finished run is on disk, even if the bench is interrupted
            write_json(args.json, done)

    results, sims = run_bench(
        args.scenarios,
        specs,
        horizon=args.horizon,
        progress=sys.stderr.isatty(),
        on_result=keep,
        workers=args.workers,
        scheduler=args.scheduler,
        done=earlier,
    )

    print(results_table(results))
    for res in results:
        said = problems(res)
        if said:
            print(f"linmpc: {said}", file=sys.stderr)
    if args.out and not args.no_plots:
        try:
            from linmpc.viz.plots import save_comparison

            for name, by_label in sims.items():
                save_comparison(by_label, args.out, name, fmt=args.format, dpi=args.dpi)
        except ImportError as exc:
            print(f"(no plots: {exc})", file=sys.stderr)


def _finish(
    sim: Any, res: dict[str, Any], out: str | None, json_path: str | None, args: argparse.Namespace
) -> None:
    from linmpc.experiments.report import problems
    from linmpc.io import write_json
    from linmpc.sim.metrics import summary

    print(summary(res))
    said = problems(res)
    if said:  # the exit status stays 0: the run completed; the result says how it went
        print(f"linmpc: {said}", file=sys.stderr)
    if json_path:
        write_json(json_path, res)
    if out:
        write_json(Path(out) / "result.json", res)
        if not args.no_plots:
            try:
                from linmpc.viz.plots import save_figures

                files = save_figures(sim, out, fmt=args.format, dpi=args.dpi)
                print(f"  figures: {', '.join(str(f) for f in files)}")
            except ImportError as exc:
                print(f"  (no figures: {exc})", file=sys.stderr)


def _plan(args: argparse.Namespace) -> None:
    """Plan only: print the path's length, its narrowest clearance and the time it took."""
    from linmpc.io import write_json
    from linmpc.scenarios.files import load_scenario
    from linmpc.scenarios.planning import plan

    planned = plan(load_scenario(args.scenario))
    sc = planned.scenario
    clear = planned.path_clearance
    print(
        f"{sc.name}: path {planned.path_length:.2f} m, {len(planned.path)} points, "
        f"narrowest clearance {clear:.3f} m (robot radius {sc.radius:g} m), "
        f"planned in {1e3 * planned.plan_time_s:.1f} ms"
    )
    if args.out:
        out = Path(args.out)
        write_json(
            out / "plan.json",
            {
                "scenario": sc.name,
                "path": planned.path.tolist(),
                "path_length_m": planned.path_length,
                "min_clearance_m": clear if clear != float("inf") else None,
                "plan_time_s": planned.plan_time_s,
            },
        )
        try:
            from linmpc.viz.plots import save_plan

            print(f"  figure: {save_plan(planned, out)}")
        except ImportError as exc:
            print(f"  (no figure: {exc})", file=sys.stderr)


def _sweep(args: argparse.Namespace) -> None:
    from linmpc.experiments import sweep
    from linmpc.experiments.report import sweep_report
    from linmpc.io import read_table

    if args.report:
        if args.sweep:
            raise ConfigError("give a sweep file or --report RESULTS, not both")
        path = Path(args.report)
        if not path.is_file():
            raise ConfigError(f"--report {args.report}: no such results table")
        rows = read_table(path)
        print(sweep_report(rows))
        if args.out is None:  # figures only where the user asked for them
            return
        _check_writable(args.out, "--out", directory=True)
        try:
            from linmpc.viz.plots import sweep_figures

            files = sweep_figures(rows, args.out, fmt=args.format, dpi=args.dpi)
            print(f"figures: {', '.join(str(f) for f in files)}")
        except ImportError as exc:
            print(f"(no figures: {exc})", file=sys.stderr)
        return
    if not args.sweep:
        raise ConfigError("sweep needs a sweep file (or --report RESULTS)")
    tasks = sweep.load_sweep(args.sweep)
    out = args.out or str(Path(args.sweep).with_name(Path(args.sweep).stem + "-results.csv"))
    _check_writable(out, "--out", directory=False)
    ran: list[dict[str, Any]] = []
    rows = sweep.run_sweep(
        tasks,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=sys.stderr.isatty(),
        on_row=ran.append,
    )
    if args.resume and not ran:
        print(f"nothing left to run: the {len(rows)} tasks of {args.sweep} are all in {out}")
    failed = sum(bool(r.get("error")) for r in rows)
    print(f"{len(rows)} runs ({failed} failed) in {out}")
    print(sweep_report(rows))


def _default_out(sim: SimResult) -> str:
    """Where a run without ``--out`` writes: ``linmpc-out/SCENARIO_NAME``, for demo as for run."""
    from linmpc.scenarios.files import safe_name

    return str(Path(DEFAULT_OUT) / safe_name(sim.plan.scenario.name))


def _demo(args: argparse.Namespace) -> None:
    sim, res = run_scenario(paper_scenario_path(), solver=args.solver)
    _finish(sim, res, args.out or _default_out(sim), None, args)


def _run(args: argparse.Namespace) -> None:
    sim, res = run_scenario(
        args.scenario, solver=args.solver, controller=args.controller, horizon=args.horizon
    )
    out = args.out
    if out is None and not args.no_plots:  # like demo: the figures go somewhere
        out = _default_out(sim)
    _finish(sim, res, out, args.json, args)
    if args.animate:
        from linmpc.viz.animation import animate as write_animation

        written = write_animation(
            sim,
            args.animate,
            stride=args.animate_stride or 0,
            dpi=args.animate_dpi,
            width=args.animate_width,
            follow=args.animate_follow,
            progress=sys.stderr.isatty(),
        )
        print(f"  animation: {written}")


def _scenarios(args: argparse.Namespace) -> None:
    from linmpc.scenarios.files import describe_shipped

    for name, what in describe_shipped():
        print(f"{name:<18} {what}".rstrip())


def _solvers(args: argparse.Namespace) -> None:
    from linmpc.solvers import EXTRAS, available_solvers, install_hint, is_native

    avail = available_solvers()
    print("available:")
    for name in avail:
        kind = "native" if is_native(name) else "via qpsolvers"
        print(f"  {name:<12} {kind}")
    missing = [n for n in EXTRAS if n not in avail and n != "proxqp"]
    if missing:
        print("not installed:")
        for name in missing:
            print(f"  {name:<12} {install_hint(name)}")
    print("any name also works as qpsolvers:NAME (the generic qpsolvers path)")


def _check_writable(path: str | None, flag: str, *, directory: bool) -> None:
    """Refuse, before any work, an output path the run could not write at its end: a folder
    (``directory``) or a file whose folder is made now if it is missing."""
    if path is None:
        return
    target = Path(path)
    folder = target if directory else target.parent
    try:
        if not directory and target.is_dir():
            raise OSError(f"{target} is a directory")
        folder.mkdir(parents=True, exist_ok=True)
        # Write a file there and remove it: os.access says yes to root under /sys and /proc,
        # where a file cannot be made.
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".linmpc-probe-"):
            pass
    except OSError as exc:
        raise ConfigError(f"{flag} {path}: cannot write there ({exc})") from None


def _inputs(args: argparse.Namespace) -> list[Path]:
    """The files a verb reads: its scenario files (a shipped name's too), the maps they name
    and the maps' images, the sweep file and the results table to report on."""
    names = [getattr(args, "scenario", None), *(getattr(args, "scenarios", None) or [])]
    found = []
    for name in (n for n in names if n):
        p = Path(name)
        if not p.exists():  # a shipped scenario's name (the only verbs that import numpy)
            from linmpc.scenarios.files import scenario_dir

            p = scenario_dir() / f"{p.name}.toml"
        found.append(p)
    found += [Path(f) for f in (getattr(args, "sweep", None), getattr(args, "report", None)) if f]
    for scenario in list(found):
        if scenario.suffix == ".toml" and scenario.is_file():
            found += _maps(scenario)
    return found


def _maps(scenario: Path) -> list[Path]:
    """The map a scenario file names and the map's image (none where it cannot be read)."""
    from linmpc.scenarios.files import read_toml

    try:
        name = read_toml(scenario, "scenario").get("arena", {}).get("map")
    except (LinmpcError, AttributeError):  # the run itself says what is wrong with the file
        return []
    if not isinstance(name, str):
        return []
    yaml_path = scenario.parent / name
    out = [yaml_path]
    try:
        import yaml

        image = yaml.safe_load(yaml_path.read_text()).get("image")
        if isinstance(image, str):
            out.append(yaml_path.parent / image)
    except Exception:  # no PyYAML, or a map the run itself will refuse with its reason
        pass
    return out


def _not_an_input(path: str | None, flag: str, inputs: list[Path]) -> None:
    """Refuse an output file that is one of the verb's inputs (``--json s.toml``)."""
    if path is None:
        return
    target = Path(path).resolve()
    for source in inputs:
        if source.exists() and source.resolve() == target:
            raise ConfigError(f"{flag} {path}: that is the input file {source}; write elsewhere")


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse, before any work, the output paths the run could not write at its end, or that
    would overwrite what it reads."""
    inputs = _inputs(args)
    for flag in ("json", "animate"):
        _not_an_input(getattr(args, flag, None), f"--{flag}", inputs)
    if args.command == "sweep":
        _not_an_input(args.out, "--out", inputs)
    figures_by_default = args.command == "demo" or (args.command == "run" and not args.no_plots)
    if figures_by_default and args.out is None:
        _check_writable(DEFAULT_OUT, "--out", directory=True)  # where the figures go
    if args.command != "sweep":  # a sweep's --out is a file
        _check_writable(getattr(args, "out", None), "--out", directory=True)
    _check_writable(getattr(args, "json", None), "--json", directory=False)
    animate = getattr(args, "animate", None)
    _check_writable(animate, "--animate", directory=False)
    if animate:  # .gif, or .mp4 with ffmpeg: refused now, never after the run
        from linmpc.viz.animation import animation_target, check_frame

        animation_target(animate)
        check_frame(args.animate_width, args.animate_dpi)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``linmpc`` command; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed by argparse
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    _log_to_stderr()
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _dispatch(args)


def _log_to_stderr() -> None:
    """linmpc's log (the library logs, never prints) as one-line notes on stderr, from INFO up:
    the Dask dashboard's address, a solver's failures."""
    logger = logging.getLogger("linmpc")
    if not any(isinstance(h, _Stderr) for h in logger.handlers):
        handler = _Stderr()
        handler.setFormatter(logging.Formatter("linmpc: %(message)s"))
        logger.addHandler(handler)
    logger.setLevel(logging.INFO)


class _Stderr(logging.StreamHandler):  # type: ignore[type-arg]
    """A handler that writes to whatever ``sys.stderr`` is when a record comes."""

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:
        pass


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """linmpc's own warnings as the CLI's one-line notes; others as Python prints them."""
    out = sys.stderr if file is None else file
    if issubclass(category, ScenarioWarning):
        print(f"linmpc: warning: {message}", file=out)
    else:
        out.write(warnings.formatwarning(message, category, filename, lineno, line))


def _dispatch(args: argparse.Namespace) -> int:
    try:
        _check_outputs(args)
        handler = getattr(args, "handler", None)
        if handler is None:  # plain ``linmpc``: what it can do
            build_parser().print_help()
        else:
            handler(args)
    except LinmpcError as exc:
        # One line, whatever a library's message holds (a parser's may draw a caret below).
        print(f"linmpc: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader went away (``linmpc ... | head``): not an error
        sys.stderr.close()
        return EXIT_OK
    except KeyboardInterrupt:
        print("linmpc: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug or os.environ.get("LINMPC_DEBUG", "") not in ("", "0"):
            import traceback

            traceback.print_exc()
        print(f"linmpc: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_INTERNAL
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
