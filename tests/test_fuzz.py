"""Hostile files: generated TOML scenarios, ROS maps (YAML + PGM) and MovingAI maps.

Only the project's own exceptions may escape the loaders (ScenarioError, MapError), never a
crash, a hang or a huge allocation. ``benchmarks/fuzz.py`` runs these same generators many more
times and counts the inputs, the distinct errors and the crashes.

Then the same kinds, and the sizes, bounds and names users get wrong, through the command line
(``linmpc plan`` and ``linmpc run`` in a fresh folder): exit 0 or 2 (never 1, an internal
error), on exit 2 one line ``linmpc: error: ...`` and no traceback, and no file written outside
the output folder, whatever the scenario's name says.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from linmpc.cli import main
from linmpc.errors import LinmpcError
from linmpc.scenarios.files import KEYS
from linmpc.scenarios.generate import random_scenario, to_toml
from planners import MapError, OccupancyGrid

OWN = (LinmpcError, MapError)

# --- generators ------------------------------------------------------------------------------

scalars = st.one_of(
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from([0, 1, -1, 0.0, 1e308, -1e-308, 1e9, 3, "3", "", "nan"]),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)
SCENARIO_KEYS = {table: sorted(keys) for table, keys in KEYS.items()}


@st.composite
def scenario_texts(draw: st.DrawFn) -> str:
    """A valid generated scenario, then mutated: fields replaced, deleted, or the text damaged."""
    data = random_scenario(np.random.default_rng(draw(st.integers(0, 2**32 - 1))), size=12.0)
    for _ in range(draw(st.integers(0, 4))):
        table = draw(st.sampled_from(sorted(SCENARIO_KEYS)))
        key = draw(st.sampled_from(SCENARIO_KEYS[table]))
        target = data if table == "" else data.setdefault(table, {})
        if isinstance(target, list):  # [[obstacles]] and the like: mutate their first entry
            target = target[0] if target else {}
            data[table] = [target, *data[table][1:]]
        if not isinstance(target, dict):
            continue
        if draw(st.booleans()):
            target[key] = draw(values)
        else:
            target.pop(key, None)
    try:
        text = to_toml(data)
    except Exception:
        text = "name = 1\n"
    mode = draw(st.sampled_from(["as is", "truncate", "insert", "flip"]))
    if mode == "truncate":
        text = text[: draw(st.integers(0, len(text)))]
    elif mode == "insert":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.text(max_size=20)) + text[at:]
    elif mode == "flip" and text:
        at = draw(st.integers(0, len(text) - 1))
        text = (
            text[:at] + chr((ord(text[at]) ^ draw(st.integers(1, 127))) % 0x10FFFF) + text[at + 1 :]
        )
    return text


ROS_KEYS = ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"]


@st.composite
def ros_maps(draw: st.DrawFn) -> tuple[str, bytes]:
    """A map_server YAML (valid fields, then some replaced by junk) and a PGM (maybe damaged)."""
    fields: dict[str, object] = {
        "image": "m.pgm",
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    for _ in range(draw(st.integers(0, 3))):
        key = draw(st.sampled_from(ROS_KEYS))
        if draw(st.booleans()):
            fields[key] = draw(values)
        else:
            fields.pop(key, None)
    lines = [f"{k}: {v!r}" if isinstance(v, str) else f"{k}: {v}" for k, v in fields.items()]
    yaml_text = "\n".join(lines) + "\n"
    if draw(st.booleans()):
        yaml_text = draw(
            st.sampled_from(
                [
                    "image: !!python/object/apply:os.system ['true']\n",
                    "- just\n- a list\n",
                    "{unclosed: [1, 2\n",
                    "resolution: &a [*a]\n",
                    "",
                ]
            )
        )
    w, h = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    maxval = 255
    body = draw(st.binary(min_size=w * h, max_size=w * h))
    damage = draw(st.sampled_from(["none", "none", "header", "short", "junk"]))
    if damage == "header":
        w = draw(st.sampled_from([0, -1, 100_000, 3]))
        h = draw(st.sampled_from([0, 100_000, 2]))
        maxval = draw(st.sampled_from([255, 100, 65535, 0]))
    elif damage == "short":
        body = body[: draw(st.integers(0, len(body)))]
    pgm = f"P5\n{w} {h}\n{maxval}\n".encode() + body
    if damage == "junk":
        pgm = draw(st.binary(max_size=80))
    return yaml_text, pgm


@st.composite
def movingai_texts(draw: st.DrawFn) -> str:
    """A valid .map, or one with a bad header, ragged rows or no 'map' line, or junk."""
    h, w = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    cells = st.text(alphabet=".@TGSW", min_size=w, max_size=w)
    rows = draw(st.lists(cells, min_size=h, max_size=h))
    height, width = str(h), str(w)
    damage = draw(st.sampled_from(["none", "none", "header", "rows", "no map line"]))
    if damage == "header":
        height = draw(st.sampled_from([height, "0", "-2", "x", "99999999"]))
        width = draw(st.sampled_from([width, "0", "4.5", "99999999"]))
    elif damage == "rows":
        rows = draw(st.lists(st.text(alphabet=".@TGSW\t ", max_size=8), max_size=8))
    header = ["type octile", f"height {height}", f"width {width}"]
    if damage != "no map line":
        header.append("map")
    nl = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = nl.join(header + rows)
    if draw(st.booleans()):
        text = draw(st.text(max_size=60))
    return text


# --- checks (shared with benchmarks/fuzz.py) --------------------------------------------------


def error_kind(exc: BaseException) -> str:
    """A short name for a distinct error: its type and message, numbers and paths blanked."""
    text = re.sub(r"\S*(s\.toml|m\.yaml|m\.pgm|m\.map)", "FILE", str(exc))
    text = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "N", text)
    text = re.sub(r"'[^']*'|\"[^\"]*\"", "'S'", text)
    return f"{type(exc).__name__}: {text[:80]}"


def load_scenario_text(text: str) -> None:
    from linmpc.scenarios.files import load_scenario
    from linmpc.scenarios.planning import plan

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.toml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        plan(load_scenario(path))


def load_ros_map(yaml_text: str, pgm: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "m.pgm").write_bytes(pgm)
        (Path(d) / "m.yaml").write_text(yaml_text, encoding="utf-8", errors="surrogatepass")
        OccupancyGrid.from_ros_yaml(Path(d) / "m.yaml")


def load_movingai_text(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "m.map").write_text(text, encoding="utf-8", errors="surrogatepass")
        OccupancyGrid.from_movingai(Path(d) / "m.map")


def outcome(load, *args) -> str:
    """ "ok", or the kind of the project's own error; anything else propagates (a crash)."""
    try:
        load(*args)
    except OWN as exc:
        return error_kind(exc)
    return "ok"


# --- the tests --------------------------------------------------------------------------------

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))


@FUZZ
@given(scenario_texts())
def test_scenario_loader_raises_only_its_own_errors(text):
    outcome(load_scenario_text, text)


@FUZZ
@given(ros_maps())
def test_ros_map_loader_raises_only_its_own_errors(case):
    pytest_importorskip()
    outcome(load_ros_map, *case)


@FUZZ
@given(movingai_texts())
def test_movingai_loader_raises_only_its_own_errors(text):
    outcome(load_movingai_text, text)


def pytest_importorskip() -> None:
    import pytest

    pytest.importorskip("yaml")
    pytest.importorskip("PIL")


def test_huge_headers_are_refused_before_allocating():
    import pytest

    pytest_importorskip()
    # Pillow refuses it first (a "decompression bomb"), else our cap does: a MapError either way.
    with pytest.raises(MapError, match=r"cap|decompression bomb"):
        load_ros_map(
            "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", b"P5\n100000 100000\n255\n"
        )
    with pytest.raises(MapError, match="cap"):
        load_movingai_text("type octile\nheight 99999999\nwidth 99999999\nmap\n....\n")
    from linmpc.errors import ScenarioError

    huge = "[arena]\nwidth = 1e6\nheight = 1e6\n[start]\nx = 1.0\ny = 1.0\n"
    with pytest.raises(ScenarioError, match=r"arena.width .* cap"):
        load_scenario_text(huge + "[goal]\nx = 5.0\ny = 5.0\n")


# --- through the command line ----------------------------------------------------------------

DEPTH = ("work", "deep", "deeper")
"""The folders the command runs in, inside the case's own: a name of ``../../../x`` stays in."""


def hostile_names(base: Path) -> list[str]:
    """Scenario names that would write elsewhere if they were taken as paths."""
    return [
        "../../../escape",
        str(base / "elsewhere" / "x"),
        "a/b/../../../../up",
        "..",
        ".",
        "",
        "nul\x00byte",
        "试验 ✓",
        "x" * 300,
    ]


def hostile_tables(draw: st.DrawFn) -> dict[str, Any]:
    """A generated scenario's data with one of the sizes, bounds and speeds users get wrong."""
    data = random_scenario(np.random.default_rng(draw(st.integers(0, 2**32 - 1))), size=12.0)
    kind = draw(st.sampled_from(["horizon", "polygon", "coordinate", "speed", "cruise", "plain"]))
    if kind == "horizon":
        data["mpc"]["horizon"] = draw(st.sampled_from([10**6, 2**63 - 1, 1001, 0, -1]))
    elif kind == "polygon":
        big = draw(st.sampled_from([1e308, -1e308, 1e7]))
        data["polygons"] = [{"points": [[big, 0.0], [0.0, 1.0], [1.0, 1.0]]}]
    elif kind == "coordinate":
        data["obstacles"] = [{"x": draw(st.sampled_from([3e7, 1e300])), "y": 1.0, "radius": 0.5}]
    elif kind == "speed":
        data["mpc"]["reference_speed"] = draw(st.sampled_from([100.0, 0.95, 1e9]))
    elif kind == "cruise":
        data["mpc"].update(reference="progress", cruise_speed=draw(st.sampled_from([5.0, 1e9])))
    return data


@st.composite
def hostile_scenarios(draw: st.DrawFn) -> tuple[str, str | None, bytes | None]:
    """A scenario's text, and the map YAML and PGM it names (or None): a hostile table, a
    damaged file (the loader fuzz's own), or a map with generated, maybe crossed, thresholds."""
    base = Path("/nonexistent")  # names with a folder: placed under the case's folder later
    kind = draw(st.sampled_from(["table", "text", "map", "name"]))
    if kind == "text":
        return draw(scenario_texts()), None, None
    data = hostile_tables(draw)
    if kind == "name":
        data["name"] = draw(st.sampled_from(hostile_names(base)))
    if kind != "map":
        return to_toml(data), None, None
    yaml_text, pgm = draw(ros_maps())
    low, high = sorted(draw(st.lists(st.floats(-0.5, 1.5), min_size=2, max_size=2)))
    if draw(st.booleans()):
        low, high = high, low  # crossed thresholds
    yaml_text += f"occupied_thresh: {high}\nfree_thresh: {low}\n"
    data["arena"] = {"map": "m.yaml"}
    return to_toml(data), yaml_text, pgm


@contextlib.contextmanager
def case_folder() -> Iterator[Path]:
    """A fresh folder, the command's working directory three levels inside it."""
    with tempfile.TemporaryDirectory() as d:
        base = Path(d)
        cwd = base.joinpath(*DEPTH)
        cwd.mkdir(parents=True)
        old = os.getcwd()
        os.chdir(cwd)
        try:
            yield base
        finally:
            os.chdir(old)


def files_under(base: Path) -> set[Path]:
    return {p for p in base.rglob("*") if p.is_file()}


def check_cli(args: list[str], base: Path, allowed: Path) -> tuple[int, str]:
    """Run ``linmpc args`` and check the exit, the message and what it left outside ``allowed``."""
    before = files_under(base)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    text = err.getvalue()
    assert code in (0, 2), (code, text)
    assert "Traceback" not in text, text
    if code == 2:
        errors = [line for line in text.splitlines() if not line.startswith("linmpc: warning:")]
        assert len(errors) == 1 and errors[0].startswith("linmpc: error: "), text
    stray = {p for p in files_under(base) - before if allowed not in p.parents}
    assert not stray, stray
    return code, text


CLI_FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))


@CLI_FUZZ
@given(hostile_scenarios())
def test_hostile_scenarios_through_plan(case):
    """``linmpc plan FILE --out DIR`` on a hostile scenario: exit 0 or 2 with one line."""
    pytest.importorskip("matplotlib")
    text, yaml_text, pgm = case
    with case_folder() as base:
        cwd = base.joinpath(*DEPTH)
        scen = cwd / "s.toml"
        scen.write_text(text, encoding="utf-8", errors="surrogatepass")
        if yaml_text is not None and pgm is not None:
            (cwd / "m.yaml").write_text(yaml_text, encoding="utf-8", errors="surrogatepass")
            (cwd / "m.pgm").write_bytes(pgm)
        check_cli(["plan", str(scen), "--out", str(cwd / "out")], base, cwd / "out")


@pytest.mark.parametrize("index", range(len(hostile_names(Path("/")))))
def test_a_hostile_name_never_decides_where_run_writes(index):
    """``linmpc run FILE`` with its default output folder, ``linmpc-out/NAME``: whatever the
    name, the figures and result land inside ``linmpc-out``."""
    pytest.importorskip("matplotlib")
    with case_folder() as base:
        cwd = base.joinpath(*DEPTH)
        data = random_scenario(np.random.default_rng(index), size=8.0)
        data["name"] = hostile_names(base)[index]
        data["sim"]["max_time"] = 3.0  # a few steps: the files are what is checked
        scen = cwd / "s.toml"
        scen.write_text(to_toml(data), encoding="utf-8", errors="surrogatepass")
        code, _ = check_cli(["run", str(scen)], base, cwd / "linmpc-out")
        if code == 0:  # (a NUL byte is refused: TOML has no raw NUL in a string)
            assert (next((cwd / "linmpc-out").iterdir()) / "result.json").is_file()
        assert not (base / "elsewhere").exists() and not (base / "escape").exists()
