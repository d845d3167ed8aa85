"""Hostile files: generated TOML scenarios, ROS maps (YAML + PGM) and MovingAI maps.

Only the project's own exceptions may escape the loaders (ScenarioError, MapError), never a
crash, a hang or a huge allocation. ``benchmarks/fuzz.py`` runs these same generators many more
times and counts the inputs, the distinct errors and the crashes.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from linmpc.errors import LinmpcError
from linmpc.generate import random_scenario, to_toml
from linmpc.scenario import KEYS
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
    from linmpc.pipeline import plan
    from linmpc.scenario import load_scenario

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
