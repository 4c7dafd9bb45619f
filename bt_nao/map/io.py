"""Map files: a PNG in the source's colours and the ROS ``map_server`` pair ``map.yaml`` +
``map.pgm`` (``design/interfaces.md`` section 3), read back losslessly.

Both images cover the map's ``bounds()`` with one pixel per 1 cm cell, first row = top (largest
y). An empty map has no bounds; it is written as a single X pixel at the origin (and that file
loads back as an empty map). The PGM is binary P5 with maxval 255 and the five state values;
``origin`` is the lower-left corner of the lower-left pixel in the map frame.
``load_map_yaml`` accepts exactly that, and raises ``InputError`` naming the file and the field
or byte offset for anything else, building the map only after the whole file was checked.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import yaml
from PIL import Image

from bt_nao.errors import InputError, is_finite_number
from bt_nao.map.cells import CELLS_PER_METRE, COLOUR_LUT, PGM_INVERSE, PGM_LUT, RESOLUTION
from bt_nao.map.grid import TiledMap

PathLike = str | os.PathLike[str]
_WHITESPACE = b" \t\n\r\v\f"


def _image_cells(grid: TiledMap, bounds: tuple[int, int, int, int] | None) -> tuple[np.ndarray, int, int]:
    """``(rows, i0, j0)``: cell values as an image (row 0 = top), over ``bounds`` or the map's."""
    box = bounds if bounds is not None else grid.bounds()
    if box is None:
        return np.zeros((1, 1), dtype=np.uint8), 0, 0
    i0, j0, i1, j1 = box
    return grid.read(i0, j0, i1, j1).T[::-1], i0, j0


def save_png(map: TiledMap, path: PathLike, bounds: tuple[int, int, int, int] | None = None) -> None:  # noqa: A002
    """Write the map (or the half-open fine box ``bounds``) as a PNG in the source colours: a
    palette image (one byte per cell in memory, small files) whose palette is ``COLOURS``."""
    rows, _, _ = _image_cells(map, bounds)
    image = Image.fromarray(np.ascontiguousarray(rows), "P")
    image.putpalette(COLOUR_LUT.ravel().tolist())
    image.save(os.fspath(path), format="PNG")


def save_map_yaml(map: TiledMap, yaml_path: PathLike) -> Path:  # noqa: A002
    """Write ``<stem>.yaml`` and ``<stem>.pgm`` side by side; returns the PGM's path."""
    yaml_path = Path(yaml_path)
    pgm_path = yaml_path.with_suffix(".pgm")
    rows, i0, j0 = _image_cells(map, None)
    height, width = rows.shape
    pgm_path.write_bytes(b"P5\n%d %d\n255\n" % (width, height) + PGM_LUT[rows].tobytes())
    meta = {
        "image": pgm_path.name,
        "resolution": RESOLUTION,
        "origin": [i0 / CELLS_PER_METRE, j0 / CELLS_PER_METRE, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False, default_flow_style=None))
    return pgm_path


def save_outputs(map: TiledMap, out_dir: PathLike) -> list[Path]:  # noqa: A002
    """Write the ``map.*`` outputs of interfaces.md (``map.png``, ``map.yaml`` + ``map.pgm``) into
    ``out_dir`` (created); returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    save_png(map, out / "map.png")
    pgm = save_map_yaml(map, out / "map.yaml")
    return [out / "map.png", out / "map.yaml", pgm]


def _number(meta: dict, key: str, where: Path) -> float:
    value = meta.get(key)
    if not is_finite_number(value):
        raise InputError(f"{where}: field '{key}' must be a finite number, got {value!r}")
    return float(value)


def _read_meta(yaml_path: Path) -> tuple[Path, int, int]:
    """``(pgm_path, i0, j0)`` from a checked ``map.yaml``; InputError naming the field otherwise."""
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except OSError as exc:
        raise InputError(f"{yaml_path}: cannot read: {exc.strerror or exc}") from exc
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{yaml_path}:{line} invalid YAML: {exc}") from exc
    if not isinstance(meta, dict):
        raise InputError(f"{yaml_path}: expected a mapping of map_server fields, got {type(meta).__name__}")
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise InputError(f"{yaml_path}: field 'image' must name the PGM file, got {image!r}")
    resolution = _number(meta, "resolution", yaml_path)
    if not math.isclose(resolution, RESOLUTION, rel_tol=1e-9):
        raise InputError(f"{yaml_path}: field 'resolution' must be {RESOLUTION}, got {resolution}")
    origin = meta.get("origin")
    if not (isinstance(origin, list) and len(origin) == 3):
        raise InputError(f"{yaml_path}: field 'origin' must be [x, y, yaw], got {origin!r}")
    ox, oy, yaw = (_number({"origin": v}, "origin", yaml_path) for v in origin)
    i0, j0 = round(ox * CELLS_PER_METRE), round(oy * CELLS_PER_METRE)
    if yaw != 0 or abs(ox * CELLS_PER_METRE - i0) > 1e-6 or abs(oy * CELLS_PER_METRE - j0) > 1e-6:
        raise InputError(f"{yaml_path}: field 'origin' must lie on the 1 cm grid with yaw 0, got {origin}")
    if meta.get("negate", 0) != 0:
        raise InputError(f"{yaml_path}: field 'negate' must be 0, got {meta['negate']!r}")
    if meta.get("mode", "trinary") != "trinary":
        raise InputError(f"{yaml_path}: field 'mode' must be 'trinary', got {meta['mode']!r}")
    return yaml_path.parent / image, i0, j0


def _header_token(data: bytes, pos: int, path: Path, name: str) -> tuple[bytes, int, int]:
    """The next header token at or after ``pos`` (skipping whitespace and # comments), its offset
    and the offset just past it."""
    while pos < len(data):
        if data[pos] in _WHITESPACE:
            pos += 1
        elif data[pos] == ord("#"):
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
        else:
            break
    start = pos
    while pos < len(data) and data[pos] not in _WHITESPACE and data[pos] != ord("#"):
        pos += 1
    if start == pos:
        raise InputError(f"{path}: byte {start}: truncated header, missing {name}")
    return data[start:pos], start, pos


def read_pgm(path: Path) -> np.ndarray:
    """The pixel rows of a binary P5 PGM with maxval 255; InputError naming the byte offset of
    the first problem (bad header, truncated or extra data) otherwise."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if data[:2] != b"P5":
        raise InputError(f"{path}: byte 0: not a binary PGM (magic {data[:2]!r}, expected b'P5')")
    pos, values = 2, []
    for name in ("width", "height", "maxval"):
        token, at, pos = _header_token(data, pos, path, name)
        if not token.isdigit() or int(token) <= 0:
            raise InputError(f"{path}: byte {at}: {name} must be a positive integer, got {token!r}")
        values.append(int(token))
    width, height, maxval = values
    if maxval != 255:
        raise InputError(f"{path}: header field maxval must be 255, got {maxval}")
    if pos >= len(data) or data[pos] not in _WHITESPACE:
        raise InputError(f"{path}: byte {pos}: expected one whitespace byte before the pixels")
    start, expected = pos + 1, width * height
    found = len(data) - start
    if found != expected:
        what = "truncated" if found < expected else "trailing data"
        raise InputError(f"{path}: byte {start + min(found, expected)}: {what}: {width}x{height} needs"
                         f" {expected} pixel bytes from byte {start}, found {found}")
    return np.frombuffer(data, dtype=np.uint8, count=expected, offset=start).reshape(height, width)


def load_map_yaml(yaml_path: PathLike) -> TiledMap:
    """The map stored in a ``map.yaml`` + PGM pair written by ``save_map_yaml``; InputError naming
    the file and the field or byte offset if either file is corrupt (nothing is returned then)."""
    yaml_path = Path(yaml_path)
    pgm_path, i0, j0 = _read_meta(yaml_path)
    rows = read_pgm(pgm_path)
    cells = PGM_INVERSE[rows]
    bad = np.flatnonzero(cells.ravel() == 255)
    if bad.size:
        k = int(bad[0])
        header = len(pgm_path.read_bytes()) - rows.size
        raise InputError(f"{pgm_path}: byte {header + k}: pixel value {int(rows.ravel()[k])} at column"
                         f" {k % rows.shape[1]}, row {k // rows.shape[1]} is not one of the five map states")
    height, width = rows.shape
    grid = TiledMap(max_extent_m=max(200.0, (max(width, height) + 1) * RESOLUTION))
    grid.merge_array(i0, j0, cells[::-1].T)
    return grid
