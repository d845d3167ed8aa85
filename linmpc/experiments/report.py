"""The tables of a bench and a sweep, as markdown: :func:`results_table` (one row per run,
with the speed-up over the NMPC) and :func:`sweep_report` (one row per controller, horizon and
setting); :func:`markdown_table` makes both, and the benchmark pages' tables."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from linmpc.errors import ConfigError
from linmpc.scenarios.files import SECTIONS


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table; floats get three significant digits (whole numbers from 1000).

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequences
        The cells, row by row; strings as they are.
    """

    def cell(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def results_table(results: Sequence[dict[str, Any]]) -> str:
    """The bench table: outcome, safety, tracking, energy, step time, speed-up over the NMPC.

    A run that did not reach the goal, or that collided, is marked in its ``reached`` and
    ``collisions`` cells (``no (stalled)``, ``12 (!)``). The speed-up and the energy ratio
    compare a run with the NMPC of the same scenario; a pair of which either run did not
    reach or collided is not like for like: its cells are marked ``*``, which a line under the
    table explains.

    Parameters
    ----------
    results : sequence of dict
        Result records (see :doc:`/result-json`), in run order.
    """
    nmpc = {r["scenario"]: r for r in results if r["controller"] == "nmpc"}
    header = [
        "scenario",
        "controller",
        "reached",
        "collisions",
        "min clearance m",
        "RMSE m",
        "to path RMSE m",
        "energy m^2/s",
        "step median ms",
        "step p95 ms",
        "step max ms",
        "speed-up vs NMPC",
        "energy vs NMPC",
    ]
    rows, unlike = [], False
    for r in results:
        ref = nmpc.get(r["scenario"])
        med = r["step_time_ms"]["median"]
        clear = r["min_clearance_m"]
        speed = energy = "-"
        if ref is not None and med > 0:
            mark = "" if _clean(r) and _clean(ref) else "*"
            unlike |= bool(mark)
            speed = f"{ref['step_time_ms']['median'] / med:.1f}x{mark}"
            if ref["energy"] > 0:
                energy = f"{r['energy'] / ref['energy']:.2f}{mark}"
        rows.append(
            [
                r["scenario"],
                f"{r['controller']}:{r['solver']}",
                "yes" if r["reached_goal"] else f"no ({r.get('termination', 'timeout')})",
                f"{r['collisions']} (!)" if r["collisions"] else "0",
                "-" if clear is None else f"{clear:.3f}",
                f"{r['tracking_rmse_m']:.3f}",
                f"{r.get('contour_rmse_m', 0.0):.3f}",
                f"{r['energy']:.1f}",
                f"{med:.3f}",
                f"{r['step_time_ms']['p95']:.3f}",
                f"{r['step_time_ms']['max']:.2f}",
                speed,
                energy,
            ]
        )
    table = markdown_table(header, rows)
    if unlike:
        table += (
            "\n\n*: not like for like: this run or the NMPC of its scenario did not reach the "
            "goal, or collided"
        )
    return table


def _clean(result: Mapping[str, Any]) -> bool:
    """Whether a run reached its goal without a collision."""
    return bool(result["reached_goal"]) and not result["collisions"]


def problems(result: Mapping[str, Any]) -> str | None:
    """One line saying what went wrong in a run (collisions, limits exceeded), or None.

    Parameters
    ----------
    result : mapping
        A result JSON object (see :doc:`/result-json`).
    """
    said = []
    if result["collisions"]:
        clear = result["min_clearance_m"]
        said.append(
            f"{result['collisions']} colliding samples (the robot {-clear:.3f} m deep at worst)"
            if clear is not None
            else f"{result['collisions']} colliding samples"
        )
    if result["limit_violation"]:
        said.append(f"limits exceeded by up to {result['limit_violation']:.3g}")
    step, period = result["step_time_ms"]["median"], 1e3 * result["dt"]
    if step > period:
        said.append(f"the median step, {step:.1f} ms, is longer than the {period:.0f} ms period")
    if not said:
        return None
    who = f"{result['scenario']} {result['controller']}:{result['solver']}"
    return f"warning: {who}: {', '.join(said)}"


SWEEP_COLUMNS = ("task", "scenario", "controller", "solver", "horizon", "error")
"""The columns of every row of a sweep's table, finished or failed."""


def sweep_report(rows: Sequence[Mapping[str, Any]]) -> str:
    """A markdown summary per controller and setting: runs, reached, failed, collisions, median
    RMSE and energy, and the median and 95th percentile of the runs' median step times.

    Parameters
    ----------
    rows : sequence of mapping
        A sweep's rows (:func:`linmpc.io.read_table`).

    Raises
    ------
    ConfigError
        No rows, or rows without the columns every sweep row has (:data:`SWEEP_COLUMNS`): a
        table that is not a sweep's.
    """
    if not rows:
        raise ConfigError("the results table has no rows: no sweep to report on")
    missing = [c for c in SWEEP_COLUMNS if c not in rows[0]]
    if missing:
        raise ConfigError(
            f"the results table lacks the columns every sweep row has ({', '.join(missing)}): "
            "is it a table `linmpc sweep` wrote?"
        )
    groups: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    setting_cols = sorted(
        {k for r in rows for k in r if k.split(".")[0] in SECTIONS and k != "task"}
    )
    for r in rows:
        label = f"{r.get('controller', '')}:{r.get('solver', '')}".rstrip(":")
        key = (label, str(r.get("horizon", "")), *(str(r.get(c, "")) for c in setting_cols))
        groups.setdefault(key, []).append(r)
    table = []
    for key, members in groups.items():
        ok = [m for m in members if not m.get("error")]

        def med(col: str, pick: Sequence[Mapping[str, Any]] = ok) -> str:
            vals = [float(m[col]) for m in pick if m.get(col) not in (None, "")]
            return f"{np.median(vals):.3f}" if vals else "-"

        steps = [
            float(m["step_time_ms.median"]) for m in ok if m.get("step_time_ms.median") is not None
        ]
        table.append(
            [
                *key,
                str(len(members)),
                str(sum(bool(m.get("reached_goal")) for m in ok)),
                str(len(members) - len(ok)),
                str(sum(int(m.get("collisions") or 0) for m in ok)),
                med("tracking_rmse_m"),
                med("energy"),
                f"{np.median(steps):.3f}" if steps else "-",
                f"{np.percentile(steps, 95):.3f}" if steps else "-",
            ]
        )
    header = ["controller", "horizon", *setting_cols, "runs", "reached", "failed", "collisions"]
    header += ["RMSE m (median)", "energy m^2/s (median)", "step ms (median)", "step ms (p95)"]
    return markdown_table(header, table)
