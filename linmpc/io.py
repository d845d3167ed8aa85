"""Every file linmpc writes goes through :func:`atomic_write`: a temporary file beside the
target, flushed to disk, given the user's usual mode, then renamed over the target. An
interrupted run never leaves a half-written file, and a reader never sees one.

The result JSON (:func:`write_json`, see :doc:`/result-json`) and the sweep tables
(:func:`write_table`, :func:`read_table`, see :doc:`/sweeps`) are written here; the figures and
animations of :mod:`linmpc.viz.plots` and the benchmark pages use :func:`atomic_write` too.
"""

from __future__ import annotations

import contextlib
import csv
import importlib
import io
import json
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from linmpc.errors import MissingDependency, install_line


@contextlib.contextmanager
def atomic_write(path: str | Path) -> Iterator[Path]:
    """Write ``path`` atomically: yield a temporary path beside it to write to, then make it
    the target.

    The temporary file keeps the target's suffix, so that writers which pick their format by
    the name (matplotlib, pandas) pick the same one. On success it is flushed to disk, given
    the mode a new file of the user's gets (``0o666`` less the umask) and renamed over the
    target; on any error it is removed and the target is left as it was.

    Parameters
    ----------
    path : str or Path
        The target file; its folder is created if needed.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # whatever wrote it, its bytes reach the disk first
            os.fsync(fh.fileno())
        umask = os.umask(0)  # mkstemp makes the file private (0600)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : str or Path
        The target file.
    text : str
        Its contents.
    """
    with atomic_write(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : str or Path
        The target file.
    data : object
        Anything :func:`json.dumps` accepts.
    """
    write_text(path, json.dumps(data, indent=2) + "\n")


def write_table(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ``rows`` atomically: Parquet (pyarrow) for a ``.parquet`` name, else CSV.

    Parameters
    ----------
    path : str or Path
        The table.
    rows : sequence of mapping
        One row per run; the columns are the union of their keys.
    """
    columns = _columns(rows)
    with atomic_write(path) as tmp:
        if Path(path).suffix == ".parquet":
            parquet = check_table(path)
            cells = [{k: row.get(k) for k in columns} for row in rows]
            parquet.write_table(importlib.import_module("pyarrow").Table.from_pylist(cells), tmp)
            return
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if row.get(k) is None else row.get(k) for k in columns})
        tmp.write_text(buf.getvalue(), encoding="utf-8", newline="")


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results table written by :func:`write_table`, as plain Python values (numbers
    and booleans parsed back; an empty cell is None), whichever the format.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` or ``.parquet`` table.
    """
    p = Path(path)
    if p.suffix == ".parquet":
        records = check_table(p).read_table(p).to_pylist()
        return [{k: _plain(v) for k, v in r.items()} for r in records]
    with open(p, encoding="utf-8", newline="") as fh:
        return [{k: _parse(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def check_table(path: str | Path) -> Any:
    """pyarrow's Parquet module where ``path`` is a ``.parquet`` table (None for a CSV one),
    so that a sweep is refused before its runs when it could not write its table.

    Parameters
    ----------
    path : str or Path
        A results table.

    Raises
    ------
    MissingDependency
        A ``.parquet`` table without pyarrow (the ``parquet`` extra).
    """
    if Path(path).suffix != ".parquet":
        return None
    try:
        return importlib.import_module("pyarrow.parquet")
    except ImportError as exc:
        hint = install_line("pyarrow", "parquet")
        raise MissingDependency(f"{path}: a .parquet table needs pyarrow: {hint}") from exc


def _columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        for k in row:
            seen.setdefault(k, None)
    return list(seen)


def _plain(value: Any) -> Any:
    """A Parquet cell as the CSV reading gives it: numpy scalars as Python ones, "" as None."""
    if isinstance(value, np.generic):
        value = value.item()
    return None if value == "" else value


def _parse(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text
