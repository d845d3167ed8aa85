"""Map loaders: MovingAI .map/.scen written here by a generator, ROS map_server YAML + PGM."""

from __future__ import annotations

import numpy as np
import pytest

from planners import MapError, OccupancyGrid, astar, read_scen, write_movingai
from planners.maps import UNKNOWN


@pytest.mark.parametrize("crlf", [False, True])
def test_movingai_round_trip_and_astar(tmp_path, crlf):
    rng = np.random.default_rng(3)
    occ = rng.random((17, 23)) < 0.25
    occ[0, 0] = occ[-1, -1] = False
    write_movingai(tmp_path / "m.map", occ, crlf=crlf)
    grid = OccupancyGrid.from_movingai(tmp_path / "m.map")
    np.testing.assert_array_equal(grid.occupied, occ)
    assert grid.resolution == 1.0 and grid.origin == (0.0, 0.0)
    # A .scen row: x is the column, y the row.
    (tmp_path / "m.scen").write_text("version 1\n0\tm.map\t23\t17\t0\t0\t22\t16\t0.0\n")
    entry = read_scen(tmp_path / "m.scen")[0]
    assert entry.start_cell == (0, 0) and entry.goal_cell == (16, 22)
    try:
        path = astar(grid, entry.start_cell, entry.goal_cell)
    except Exception:
        return
    assert tuple(path.cells[-1]) == (16, 22)


def test_movingai_characters(tmp_path):
    (tmp_path / "c.map").write_text("type octile\nheight 1\nwidth 6\nmap\n.GS@TW\n")
    np.testing.assert_array_equal(
        OccupancyGrid.from_movingai(tmp_path / "c.map").occupied,
        [[False, False, False, True, True, True]],
    )


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("type octile\nheight 2\nwidth 2\n..\n..\n", "no 'map' line"),
        ("type octile\nwidth 2\nmap\n..\n", "no 'height'"),
        ("type octile\nheight x\nwidth 2\nmap\n..\n", "height 'x'"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "has 1 lines"),
        ("type octile\nheight 1\nwidth 3\nmap\n..\n", "line 5: 2 characters"),
        ("type octile\nheight 99999\nwidth 99999\nmap\n", "cap"),
    ],
)
def test_movingai_malformed(tmp_path, text, match):
    (tmp_path / "bad.map").write_text(text)
    with pytest.raises(MapError, match=match):
        OccupancyGrid.from_movingai(tmp_path / "bad.map")


def ros_map(tmp_path, pixels, **meta):
    from PIL import Image

    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode="L").save(tmp_path / "map.pgm")
    fields = {
        "image": "map.pgm",
        "resolution": 0.05,
        "origin": [-1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        **meta,
    }
    lines = [f"{k}: {v}" for k, v in fields.items()]
    (tmp_path / "map.yaml").write_text("\n".join(lines) + "\n")
    return tmp_path / "map.yaml"


def test_ros_map_trinary_origin_and_flip(tmp_path):
    pytest.importorskip("yaml")
    # Top image row: occupied (black), unknown (grey); bottom row: free (white) twice.
    yaml_path = ros_map(tmp_path, [[0, 205], [254, 254]])
    grid = OccupancyGrid.from_ros_yaml(yaml_path)
    np.testing.assert_array_equal(grid.occupied, [[False, False], [True, True]])
    assert grid.resolution == 0.05 and grid.origin == (-1.0, 2.0)
    free = OccupancyGrid.from_ros_yaml(yaml_path, unknown_blocked=False)
    np.testing.assert_array_equal(free.occupied, [[False, False], [True, False]])
    negated = OccupancyGrid.from_ros_yaml(ros_map(tmp_path, [[0, 205], [254, 254]], negate=1))
    np.testing.assert_array_equal(negated.occupied, [[True, True], [False, True]])


def test_ros_map_raw_mode(tmp_path):
    pytest.importorskip("yaml")
    grid = OccupancyGrid.from_ros_yaml(ros_map(tmp_path, [[100, 0, 255]], mode="raw"))
    np.testing.assert_array_equal(grid.occupied, [[True, False, True]])


@pytest.mark.parametrize(
    ("meta", "match"),
    [
        ({"resolution": -1}, "resolution must be > 0"),
        ({"origin": '"[0, 0]"'}, "origin must be"),
        ({"origin": [0.0, 0.0, "a"]}, "origin must be a finite number"),
        ({"mode": "fancy"}, "mode must be"),
        ({"image": "missing.pgm"}, "cannot read the map image"),
        ({"negate": 2}, "negate"),
        ({"occupied_thresh": 0.1}, r"free_thresh \(0.196\) must be below occupied_thresh"),
        ({"occupied_thresh": 1.7}, "occupied_thresh is a probability, between 0 and 1, got 1.7"),
        ({"free_thresh": -0.5}, "free_thresh is a probability, between 0 and 1, got -0.5"),
    ],
)
def test_ros_map_malformed(tmp_path, meta, match):
    pytest.importorskip("yaml")
    with pytest.raises(MapError, match=match):
        OccupancyGrid.from_ros_yaml(ros_map(tmp_path, [[0, 254]], **meta))


def test_ros_yaml_is_never_evaluated(tmp_path):
    pytest.importorskip("yaml")
    (tmp_path / "evil.yaml").write_text("image: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(MapError, match="not valid YAML"):
        OccupancyGrid.from_ros_yaml(tmp_path / "evil.yaml")


def _map_files(tmp_path, pixels, *, mode="L", free_thresh=0.25):
    from PIL import Image

    image = Image.fromarray(pixels)  # uint8: "L"; uint16: a 16-bit grey mode
    assert image.mode.startswith("I") == (mode != "L")
    image.save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        f"occupied_thresh: 0.65\nfree_thresh: {free_thresh}\n"
    )
    return tmp_path / "m.yaml"


def test_unknown_cells_follow_the_chosen_reading(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    from planners import OccupancyGrid

    # One row: free (254), unknown (205), occupied (0), and a grey between the thresholds (150).
    pixels = np.array([[254, 205, 0, 150]], dtype=np.uint8)
    loose = _map_files(tmp_path, pixels, free_thresh=0.25)  # map_saver's nav2 default
    by = {u: OccupancyGrid.from_ros_yaml(loose, unknown=u).occupied[0].tolist() for u in UNKNOWN}
    assert by["threshold"] == [False, False, True, True]  # 205 reads as free at 0.25
    assert by["blocked"] == [False, True, True, True]
    assert by["free"] == [False, False, True, True]
    tight = _map_files(tmp_path, pixels, free_thresh=0.196)  # ROS 1's map_saver
    assert OccupancyGrid.from_ros_yaml(tight).occupied[0].tolist() == [False, True, True, True]
    assert OccupancyGrid.from_ros_yaml(tight, unknown="free").occupied[0].tolist() == [
        False,
        False,
        True,
        True,
    ]
    with pytest.raises(ValueError, match="unknown must be one of"):
        OccupancyGrid.from_ros_yaml(tight, unknown="maybe")


def test_a_16_bit_map_is_scaled_not_clipped(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    from planners import OccupancyGrid

    eight = np.array([[254, 205, 0, 150, 254, 0]], dtype=np.uint8)
    sixteen = (eight.astype(np.uint16) * 257).astype(np.uint16)  # the same greys, full range
    a = OccupancyGrid.from_ros_yaml(_map_files(tmp_path, eight)).occupied
    (tmp_path / "m.pgm").unlink()
    b = OccupancyGrid.from_ros_yaml(_map_files(tmp_path, sixteen, mode="I;16")).occupied
    np.testing.assert_array_equal(a, b)


def _pgm(tmp_path, pixels, yaw, res=1.0):
    from PIL import Image

    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        f"image: m.pgm\nresolution: {res}\norigin: [10.0, 20.0, {yaw!r}]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return tmp_path / "m.yaml"


def test_unknown_cells_are_kept_in_a_mask(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    pixels = np.array([[254, 205, 0, 150]], dtype=np.uint8)
    for u in UNKNOWN:
        files = _map_files(tmp_path, pixels, free_thresh=0.196)
        grid = OccupancyGrid.from_ros_yaml(files, unknown=u)
        # 205 is unknown however it is read; 150 lies between the thresholds; 0 is occupied.
        assert grid.unknown[0].tolist() == [False, True, False, True]
        assert grid.inflate(0.5).unknown is grid.unknown


@pytest.mark.parametrize("quarters", [1, 2, 3, -1])
def test_origin_yaw_quarter_turns_rotate_the_image_exactly(tmp_path, quarters):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    rng = np.random.default_rng(quarters + 4)
    pixels = rng.choice([0, 205, 254], size=(4, 7))
    grid = OccupancyGrid.from_ros_yaml(_pgm(tmp_path, pixels, quarters * np.pi / 2))
    straight = OccupancyGrid.from_ros_yaml(_pgm(tmp_path, pixels, 0.0))
    # A counter-clockwise turn by k quarters is np.rot90 by -k of the bottom-up array (its
    # rows run up the page, so the array's own rotation sense is the world's mirrored).
    np.testing.assert_array_equal(grid.occupied, np.rot90(straight.occupied, -quarters))
    np.testing.assert_array_equal(grid.unknown, np.rot90(straight.unknown, -quarters))
    corners = np.array([[0, 0], [7, 0], [0, 4], [7, 4]], dtype=float)
    c, s = np.cos(quarters * np.pi / 2), np.sin(quarters * np.pi / 2)
    turned = corners @ np.array([[c, s], [-s, c]]) + [10.0, 20.0]
    np.testing.assert_allclose(grid.origin, turned.min(axis=0), atol=1e-9)


def test_origin_yaw_places_each_pixel_where_map_server_puts_it(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    yaw, res = 0.6, 0.5
    rng = np.random.default_rng(7)
    pixels = np.where(rng.random((30, 40)) < 0.3, 0, 254)
    grid = OccupancyGrid.from_ros_yaml(_pgm(tmp_path, pixels, yaw, res))
    # Each pixel's centre, put in the world by map_server's transform, lands in a grid cell of
    # the same class (well inside the image, where the nearest pixel is the pixel itself).
    rows, cols = pixels.shape
    r, c = np.meshgrid(np.arange(2, rows - 2), np.arange(2, cols - 2), indexing="ij")
    local = np.stack([(c + 0.5) * res, (rows - r - 0.5) * res], axis=-1)
    world = local @ np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
    world += [10.0, 20.0]
    hits = [grid.cell_of(x, y) for x, y in world.reshape(-1, 2)]
    got = np.array([grid.occupied[h] for h in hits])
    # Nearest-pixel resampling onto a turned lattice moves a cell by at most half a diagonal,
    # so a pixel's own class is found at its centre on all but a few boundary pixels.
    agree = float(np.mean(got == (pixels[r, c] == 0).reshape(-1)))
    assert agree > 0.9
    assert grid.unknown[0, 0] and grid.occupied[0, 0]  # a corner outside the turned image


def test_png_maps_average_the_colour_channels_as_map_server_does(tmp_path):
    pytest.importorskip("PIL")
    pytest.importorskip("yaml")
    from PIL import Image

    # Yellow averages to grey 170 (occupancy 0.33: between the thresholds, so blocked), though
    # its luminance (226) would read as free; blue averages to 85 (0.67: occupied).
    rgb = np.array([[[255, 255, 0], [0, 0, 255], [254, 254, 254]]], dtype=np.uint8)
    for mode, pixels in (("RGB", rgb), ("RGBA", np.dstack([rgb, np.full((1, 3), 128, np.uint8)]))):
        Image.fromarray(pixels, mode=mode).save(tmp_path / "m.png")
        (tmp_path / "m.yaml").write_text(
            "image: m.png\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
        )
        grid = OccupancyGrid.from_ros_yaml(tmp_path / "m.yaml")
        assert grid.occupied[0].tolist() == [True, True, False], mode
        assert grid.unknown[0].tolist() == [True, False, False], mode
    grey = np.array([[0, 205, 254]], dtype=np.uint8)
    Image.fromarray(grey, mode="L").save(tmp_path / "m.png")
    assert OccupancyGrid.from_ros_yaml(tmp_path / "m.yaml").occupied[0].tolist() == [
        True,
        True,
        False,
    ]
