"""Map files: PNG colours and orientation, the map_server pair, lossless round trip, and clear
errors for corrupt files."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from bt_nao.errors import InputError
from bt_nao.map.cells import COLOURS, PGM_VALUES, Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.io import load_map_yaml, save_map_yaml, save_png


def corner_map() -> TiledMap:
    """Bounds (-3, 2)..(2, 5): H at the top-left cell, O at the bottom-right, XO in the middle."""
    grid = TiledMap()
    grid.raise_cells(np.array([-3]), np.array([4]), Cell.H)
    grid.raise_cells(np.array([1]), np.array([2]), Cell.O)
    grid.raise_cells(np.array([0]), np.array([3]), Cell.XO)
    return grid


def test_png_uses_source_colours_and_top_row_first(tmp_path):
    save_png(corner_map(), tmp_path / "map.png")
    img = np.asarray(Image.open(tmp_path / "map.png").convert("RGB"))
    assert img.shape == (3, 5, 3)
    assert tuple(img[0, 0]) == COLOURS[Cell.H]
    assert tuple(img[2, 4]) == COLOURS[Cell.O]
    assert tuple(img[1, 3]) == COLOURS[Cell.XO]
    assert tuple(img[0, 4]) == COLOURS[Cell.X]
    save_png(corner_map(), tmp_path / "part.png", bounds=(0, 3, 2, 4))
    assert np.asarray(Image.open(tmp_path / "part.png").convert("RGB")).shape == (1, 2, 3)


def test_map_server_files_follow_the_interface(tmp_path):
    save_map_yaml(corner_map(), tmp_path / "map.yaml")
    meta = yaml.safe_load((tmp_path / "map.yaml").read_text())
    assert meta == {"image": "map.pgm", "resolution": 0.01, "origin": [-0.03, 0.02, 0.0], "negate": 0,
                    "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
    data = (tmp_path / "map.pgm").read_bytes()
    assert data.startswith(b"P5\n5 3\n255\n")
    pixels = np.frombuffer(data[len(b"P5\n5 3\n255\n"):], dtype=np.uint8).reshape(3, 5)
    assert pixels[0, 0] == PGM_VALUES[Cell.H] and pixels[2, 4] == PGM_VALUES[Cell.O]
    assert pixels[1, 3] == PGM_VALUES[Cell.XO] and pixels[0, 4] == PGM_VALUES[Cell.X]


def test_the_pgm_is_named_after_the_yaml(tmp_path):
    save_map_yaml(corner_map(), tmp_path / "final.yaml")
    assert yaml.safe_load((tmp_path / "final.yaml").read_text())["image"] == "final.pgm"
    assert load_map_yaml(tmp_path / "final.yaml") == corner_map()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_round_trip_is_lossless(tmp_path, maps, data):
    grid = data.draw(maps)
    save_map_yaml(grid, tmp_path / "map.yaml")
    assert load_map_yaml(tmp_path / "map.yaml") == grid


def test_empty_map_is_one_unknown_pixel_and_loads_back_empty(tmp_path):
    save_map_yaml(TiledMap(), tmp_path / "map.yaml")
    assert (tmp_path / "map.pgm").read_bytes() == b"P5\n1 1\n255\n" + bytes([PGM_VALUES[Cell.X]])
    loaded = load_map_yaml(tmp_path / "map.yaml")
    assert loaded == TiledMap() and loaded.bounds() is None


@pytest.fixture()
def saved(tmp_path):
    save_map_yaml(corner_map(), tmp_path / "map.yaml")
    return tmp_path


HEADER = len(b"P5\n5 3\n255\n")
PGM_DAMAGE = [
    (lambda d: b"P6" + d[2:], r"map.pgm: byte 0: not a binary PGM"),
    (lambda d: d.replace(b"5 3", b"5 x", 1), r"map.pgm: byte 5: height must be a positive integer"),
    (lambda d: d.replace(b"255\n", b"65535\n", 1), r"maxval must be 255"),
    (lambda d: d[:HEADER + 7], rf"map.pgm: byte {HEADER + 7}: truncated"),
    (lambda d: d + b"\0", rf"map.pgm: byte {HEADER + 15}: trailing data"),
    (lambda d: d[:5], r"map.pgm: byte 5: truncated header, missing height"),
    (lambda d: d[:HEADER + 6] + bytes([100]) + d[HEADER + 7:], rf"map.pgm: byte {HEADER + 6}: pixel value 100 at column 1, row 1"),
]


@pytest.mark.parametrize(("damage", "message"), PGM_DAMAGE, ids=[m for _, m in PGM_DAMAGE])
def test_corrupt_pgm_names_the_file_and_byte(saved, damage, message):
    pgm = saved / "map.pgm"
    pgm.write_bytes(damage(pgm.read_bytes()))
    with pytest.raises(InputError, match=message):
        load_map_yaml(saved / "map.yaml")


def test_pgm_header_comments_are_accepted(saved):
    pgm = saved / "map.pgm"
    pgm.write_bytes(pgm.read_bytes().replace(b"P5\n", b"P5\n# written by hand\n", 1))
    assert load_map_yaml(saved / "map.yaml") == corner_map()


YAML_DAMAGE = [
    ("image: [unclosed\n", r"map.yaml: line \d+ invalid YAML"),
    ("- just\n- a list\n", r"map.yaml: expected a mapping"),
    ("resolution: 0.01\norigin: [0, 0, 0]\n", r"field 'image'"),
    ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", r"field 'resolution' must be 0.01"),
    ("image: map.pgm\nresolution: fine\norigin: [0, 0, 0]\n", r"field 'resolution' must be a finite number"),
    ("image: map.pgm\nresolution: 0.01\norigin: [0, 0]\n", r"field 'origin' must be \[x, y, yaw\]"),
    ("image: map.pgm\nresolution: 0.01\norigin: [0.005, 0, 0]\n", r"field 'origin' must lie on the 1 cm grid"),
    ("image: map.pgm\nresolution: 0.01\norigin: [0, 0, 0]\nnegate: 1\n", r"field 'negate' must be 0"),
    ("image: map.pgm\nresolution: 0.01\norigin: [0, 0, 0]\nmode: scale\n", r"field 'mode'"),
    ("image: missing.pgm\nresolution: 0.01\norigin: [0, 0, 0]\n", r"missing.pgm: cannot read"),
]


@pytest.mark.parametrize(("text", "message"), YAML_DAMAGE, ids=[m for _, m in YAML_DAMAGE])
def test_corrupt_yaml_names_the_file_and_field(saved, text, message):
    (saved / "map.yaml").write_text(text)
    with pytest.raises(InputError, match=message):
        load_map_yaml(saved / "map.yaml")


def test_missing_yaml_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="nothing.yaml: cannot read"):
        load_map_yaml(tmp_path / "nothing.yaml")
