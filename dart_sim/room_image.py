"""Occupancy-image rooms: PNG/PGM files and ROS ``map_server`` YAML maps.

Free pixels (grey value above 150 for PNG, above 250 for PGM, or below ``free_thresh`` occupancy
for YAML) form the free space; the non-free pixels bordering it become wall rectangles, pixel
runs merged into few rectangles. The image border counts as wall. The start is the centroid of
the yellow pixels if there are any (a PNG convention of the DungeonMaps set), else the default.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError
from scipy import ndimage

from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from dart_sim.rooms import Box, FreeMask, Room, StartSpec

PNG_FREE_ABOVE = 150
PGM_FREE_ABOVE = 250
WALL_BAND_PIXELS = 2  # how deep into the non-free region wall rectangles reach
IMAGE_WALL_HEIGHT = 1.0


def _read_image(src: Path) -> Image.Image:
    try:
        img = Image.open(src)
        img.load()
    except (OSError, UnidentifiedImageError) as exc:
        raise InputError(f"{src}: not a readable image: {exc}") from exc
    return img


def _yellow(img: Image.Image) -> np.ndarray | None:
    """Yellow pixels (strong red and green, little blue), rows first; None for grey images."""
    if img.mode not in ("RGB", "RGBA", "P"):
        return None
    rgb = np.asarray(img.convert("RGB"), dtype=int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    mask = (r > 180) & (g > 150) & (b < 100)
    return mask if mask.any() else None


def merge_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the true pixels of ``mask[row, col]`` by rectangles (r0, c0, r1, c1), half-open.

    Each row is split into runs; a run identical to one in the previous row extends that
    rectangle downwards. Exact cover, no overlaps.
    """
    rects: list[list[int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    for r in range(mask.shape[0]):
        row = mask[r]
        padded = np.concatenate([[False], row, [False]])
        edges = np.flatnonzero(padded[1:] != padded[:-1])
        runs = list(zip(edges[0::2], edges[1::2], strict=True))
        next_open: dict[tuple[int, int], int] = {}
        for c0, c1 in runs:
            key = (int(c0), int(c1))
            if key in open_runs:
                idx = open_runs[key]
                rects[idx][2] = r + 1
            else:
                idx = len(rects)
                rects.append([r, key[0], r + 1, key[1]])
            next_open[key] = idx
        open_runs = next_open
    return [tuple(x) for x in rects]  # type: ignore[misc]


def image_room(
    free_rows: np.ndarray, resolution: float, origin: tuple[float, float], src: Path, yellow: np.ndarray | None
) -> Room:
    """A Room from a free mask given image-style (row 0 at the top)."""
    if not free_rows.any():
        raise InputError(f"{src}: image: no free pixels")
    h, w = free_rows.shape
    # walls: non-free pixels within a band of free space, the border of the image included
    padded = np.pad(free_rows, 1, constant_values=False)
    near = ndimage.binary_dilation(padded, structure=np.ones((3, 3), bool), iterations=WALL_BAND_PIXELS)
    band = near & ~padded
    walls = []
    ox, oy = origin
    for r0, c0, r1, c1 in merge_rectangles(band):
        # padded row r is image row r-1; image row i spans y in [oy + (h-1-i) res, oy + (h-i) res)
        x_lo = ox + (c0 - 1) * resolution
        x_hi = ox + (c1 - 1) * resolution
        y_hi = oy + (h - (r0 - 1)) * resolution
        y_lo = oy + (h - (r1 - 1)) * resolution
        walls.append(
            Box(
                center=((x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0),
                size=(x_hi - x_lo, y_hi - y_lo),
                yaw=0.0,
                height=IMAGE_WALL_HEIGHT,
            )
        )
    mask_xy = np.ascontiguousarray(free_rows[::-1, :].T)  # [ix, iy], iy = 0 at the bottom
    outline = np.array([[ox, oy], [ox + w * resolution, oy], [ox + w * resolution, oy + h * resolution], [ox, oy + h * resolution]])
    start = StartSpec()
    if yellow is not None:
        rows, cols = np.nonzero(yellow)
        x = ox + (cols.mean() + 0.5) * resolution
        y = oy + (h - rows.mean() - 0.5) * resolution
        start = StartSpec(pose=Pose2D(float(x), float(y), 0.0))
    return Room(
        name=src.stem,
        outline=outline,
        boxes=[],
        start=start,
        source=str(src),
        walls=walls,
        free_mask=FreeMask(mask_xy, (ox, oy), resolution),
    )


def load_image_room(src: Path, resolution: float) -> Room:
    """A PNG (free = grey > 150) or PGM (free = value > 250) room at ``resolution`` m/pixel."""
    img = _read_image(src)
    grey = np.asarray(img.convert("L"), dtype=int)
    threshold = PGM_FREE_ABOVE if src.suffix.lower() == ".pgm" else PNG_FREE_ABOVE
    return image_room(grey > threshold, resolution, (0.0, 0.0), src, _yellow(img))


def _yaml_number(data: dict, key: str, src: Path, default: float | None = None) -> float:
    if key not in data:
        if default is None:
            raise InputError(f"{src}: {key}: missing")
        return default
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{src}: {key}: must be a finite number, got {v!r}")
    return float(v)


def load_yaml_room(src: Path) -> Room:
    """A ``map_server`` map: occupancy p = (255 - v) / 255 (or v / 255 with ``negate``); free when
    p < free_thresh; everything else (occupied and unknown) is wall."""
    try:
        data = yaml.safe_load(src.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise InputError(f"{src}: {line}YAML syntax error: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{src}: cannot read: {exc}") from exc
    if not isinstance(data, dict):
        raise InputError(f"{src}: top level: must be a mapping with image, resolution, origin")
    if not isinstance(data.get("image"), str):
        raise InputError(f"{src}: image: missing or not a file name")
    resolution = _yaml_number(data, "resolution", src)
    if resolution <= 0:
        raise InputError(f"{src}: resolution: must be positive, got {resolution}")
    origin = data.get("origin")
    if not isinstance(origin, list) or len(origin) < 2:
        raise InputError(f"{src}: origin: must be [x, y, yaw]")
    ox = _yaml_number({"origin[0]": origin[0]}, "origin[0]", src)
    oy = _yaml_number({"origin[1]": origin[1]}, "origin[1]", src)
    free_thresh = _yaml_number(data, "free_thresh", src, 0.196)
    negate = data.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise InputError(f"{src}: negate: must be 0 or 1, got {negate!r}")
    image_path = (src.parent / data["image"]).resolve()
    if not image_path.is_file():
        raise InputError(f"{src}: image: file {image_path} not found")
    img = _read_image(image_path)
    grey = np.asarray(img.convert("L"), dtype=float)
    occupancy = grey / 255.0 if negate else (255.0 - grey) / 255.0
    room = image_room(occupancy < free_thresh, resolution, (ox, oy), src, None)
    room.name = src.stem
    return room
