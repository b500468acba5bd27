"""map_server maps: YAML + PGM/Pillow images, thresholds, modes, origin yaw, round trips."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rldwa.errors import MapError
from rldwa.world.grid import OccupancyGrid
from rldwa.world.mapio import FREE, OCCUPIED, UNKNOWN, read_pgm, rotate_to_map_frame, write_pgm


def _write_map(tmp_path: Path, pixels: np.ndarray, **meta) -> Path:
    write_pgm(tmp_path / "m.pgm", pixels)
    fields = {
        "image": "m.pgm",
        "resolution": 0.1,
        "origin": [1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    fields.update(meta)
    text = "\n".join(f"{k}: {v}" for k, v in fields.items() if v is not None)
    (tmp_path / "m.yaml").write_text(text + "\n")
    return tmp_path / "m.yaml"


def test_pgm_rows_are_flipped_so_row0_is_the_bottom(tmp_path: Path) -> None:
    px = np.full((4, 3), 254, dtype=np.uint8)
    px[0, 0] = 0  # top-left pixel of the image
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px))
    assert g.data[3, 0] == OCCUPIED  # top row of the image is the highest y
    # that cell's centre: x = 1.0 + 0.05, y = 2.0 + 3.5 * 0.1
    assert g.is_obstacle(np.array([1.05, 2.35]))
    assert not g.is_obstacle(np.array([1.05, 2.05]))


def test_trinary_thresholds_and_negate(tmp_path: Path) -> None:
    px = np.array([[0, 80, 205, 254, 255]], dtype=np.uint8)
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px))
    assert list(g.data[0]) == [OCCUPIED, OCCUPIED, UNKNOWN, FREE, FREE]
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px, negate=1))
    # negated: p = v / 255 -> 0 free, 80 -> 0.31 unknown, 205 -> 0.80 occupied
    assert list(g.data[0]) == [FREE, UNKNOWN, OCCUPIED, OCCUPIED, OCCUPIED]


def test_scale_and_raw_modes(tmp_path: Path) -> None:
    px = np.array([[0, 128, 254]], dtype=np.uint8)
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px, mode="scale"))
    p = (255 - 128) / 255
    assert list(g.data[0]) == [OCCUPIED, round(99 * (p - 0.196) / (0.65 - 0.196)), FREE]
    px = np.array([[0, 42, 100, 255]], dtype=np.uint8)
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px, mode="raw"))
    assert list(g.data[0]) == [0, 42, 100, UNKNOWN]


def test_ascii_pgm_with_comments(tmp_path: Path) -> None:
    (tmp_path / "m.pgm").write_text("P2\n# made by hand\n3 1\n# max\n255\n0 205 254\n")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n")
    g = OccupancyGrid.from_yaml(tmp_path / "m.yaml")
    assert list(g.data[0]) == [OCCUPIED, UNKNOWN, FREE]


def test_save_load_round_trip(tmp_path: Path, box_world: OccupancyGrid) -> None:
    box_world.data[5, 5:9] = UNKNOWN
    path = box_world.to_yaml(tmp_path / "box.yaml")
    back = OccupancyGrid.from_yaml(path)
    np.testing.assert_array_equal(back.data, box_world.data)
    assert back.resolution == box_world.resolution
    assert back.origin == box_world.origin


def test_small_house_round_trip(tmp_path: Path, small_house: OccupancyGrid) -> None:
    back = OccupancyGrid.from_yaml(small_house.to_yaml(tmp_path / "house.yaml"))
    np.testing.assert_array_equal(back.data, small_house.data)


@pytest.mark.parametrize(
    ("yaml_text", "pgm", "needle"),
    [
        (
            "image: m.pgm\nresolution: -0.05\norigin: [0, 0, 0]\n",
            True,
            "'resolution' must be positive",
        ),
        ("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", True, "map image not found"),
        ("resolution: 0.05\norigin: [0, 0, 0]\n", True, "missing required field 'image'"),
        ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\nmode: fancy\n", True, "'mode'"),
        ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, nan]\n", True, "origin"),
        (
            "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n",
            True,
            "free_thresh",
        ),
        (
            "image: m.pgm\nresolution: fast\norigin: [0, 0, 0]\n",
            True,
            "'resolution' must be a number",
        ),
        ("image: [unclosed\n", True, "cannot read map YAML"),
    ],
)
def test_malformed_yaml_errors(tmp_path: Path, yaml_text: str, pgm: bool, needle: str) -> None:
    if pgm:
        write_pgm(tmp_path / "m.pgm", np.full((2, 2), 254, np.uint8))
    (tmp_path / "m.yaml").write_text(yaml_text)
    with pytest.raises(MapError, match=needle.replace("[", r"\[")):
        OccupancyGrid.from_yaml(tmp_path / "m.yaml")


def test_missing_yaml() -> None:
    with pytest.raises(MapError, match="map file not found"):
        OccupancyGrid.from_yaml("/nonexistent/map.yaml")


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"P6\n2 2\n255\n" + bytes(12), "not a PGM"),
        (b"P5\n2 two\n255\n" + bytes(4), "bad PGM header"),
        (b"P5\n2 2\n0\n" + bytes(4), "bad PGM header"),
        (b"P5\n4 4\n255\n" + bytes(5), "truncated PGM data"),
        (b"P2\n2 2\n255\n0 1 2\n", "truncated PGM data"),
        (b"", "not a PGM"),
    ],
)
def test_bad_pgm(tmp_path: Path, content: bytes, needle: str) -> None:
    (tmp_path / "m.pgm").write_bytes(content)
    with pytest.raises(MapError, match=needle):
        read_pgm(tmp_path / "m.pgm")


def test_sixteen_bit_pgm(tmp_path: Path) -> None:
    data = np.array([[0, 65535]], dtype=">u2")
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 1\n65535\n" + data.tobytes())
    px, maxval = read_pgm(tmp_path / "m.pgm")
    assert maxval == 65535
    assert list(px[0]) == [0, 65535]


def test_origin_yaw_quarter_turn_places_known_cells(tmp_path: Path) -> None:
    # 3 rows x 4 cols image, resolution 0.1; the lower-left pixel's corner at (1, 2), map x axis
    # along world +y (yaw = pi/2). Image row 2 is the bottom row (map row 0).
    px = np.full((3, 4), 254, dtype=np.uint8)
    px[2, 3] = 0  # map cell (row 0, col 3): centre (3.5 r, 0.5 r) in the map's own frame
    px[0, 0] = 205  # map cell (row 2, col 0): unknown
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px, origin=[1.0, 2.0, math.pi / 2]))
    assert g.shape == (4, 3)  # the footprint turned: 0.4 m tall, 0.3 m wide
    assert g.origin == pytest.approx((1.0 - 0.3, 2.0))
    # R(pi/2) (u, v) = (-v, u): (0.35, 0.05) -> world (1 - 0.05, 2 + 0.35)
    assert g.is_obstacle(np.array([0.95, 2.35]))
    assert g.counts() == {"occupied": 1, "free": 10, "unknown": 1}
    # (0.05, 0.25) -> world (1 - 0.25, 2 + 0.05)
    assert g.data[g.world_to_cell(np.array([0.75, 2.05]))] == UNKNOWN


def test_origin_yaw_oblique_rotates_a_block() -> None:
    res, yaw, origin = 0.05, 0.5, (2.0, -1.0)
    data = np.zeros((40, 60), dtype=np.int8)
    data[10:30, 20:40] = OCCUPIED  # a 1 m x 1 m block, corner cells (10, 20) .. (29, 39)
    m = rotate_to_map_frame(data, res, origin, yaw)
    g = OccupancyGrid(m.data, m.resolution, m.origin)
    c, s = math.cos(yaw), math.sin(yaw)

    def world(u: float, v: float) -> np.ndarray:
        return np.array([origin[0] + c * u - s * v, origin[1] + s * u + c * v])

    # points well inside the block (a cell away from its edges) are occupied, well outside free
    for u, v in [(1.5, 1.0), (1.1, 0.6), (1.9, 1.4), (1.1, 1.4)]:
        assert g.is_obstacle(world(u, v)), (u, v)
    for u, v in [(0.5, 1.0), (2.5, 1.0), (1.5, 0.2), (1.5, 1.8)]:
        assert not g.is_obstacle(world(u, v)), (u, v)
        assert g.data[g.world_to_cell(world(u, v))] == FREE
    # area preserved to within the boundary cells; outside the rotated image: unknown
    assert abs(g.counts()["occupied"] - 400) < 40
    rows, cols = g.world_to_cell(world(1.5, -0.3))  # inside the new grid, off the image
    assert g.in_bounds(rows, cols) and g.data[rows, cols] == UNKNOWN
    # a full turn is no rotation at all
    same = rotate_to_map_frame(data, res, origin, 2.0 * math.pi)
    assert same.origin == origin and same.data is data


def test_yaw_map_save_and_load_keeps_the_resampled_grid(tmp_path: Path) -> None:
    px = np.full((6, 5), 254, dtype=np.uint8)
    px[1:3, 1:4] = 0
    g = OccupancyGrid.from_yaml(_write_map(tmp_path, px, origin=[0.0, 0.0, 0.7]))
    back = OccupancyGrid.from_yaml(g.to_yaml(tmp_path / "out" / "saved.yaml"))
    np.testing.assert_array_equal(back.data, g.data)
    assert back.origin == pytest.approx(g.origin)
