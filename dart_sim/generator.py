"""Random closed rectilinear rooms with box obstacles, for tests, benchmarks and experiments.

Kinds: ``rect``; ``L`` (a rectangle missing one corner); ``U`` (a rectangle with a notch in the
middle of one side); ``multi`` (two to four rooms in a row, each joined to the next by a door at
least 0.8 m wide through a 0.15 m wall). Boxes are at least ``min_box`` on a side and keep
``clearance`` from the walls and from each other, so the free space stays connected for a NAO.
The robots start back to back at the free point farthest from everything. Same seed, same room;
every generated room passes ``validate_room``.
"""

from __future__ import annotations

import math

import numpy as np

from bt_nao.geometry import Pose2D, wrap_angle
from dart_sim.polygon import point_in_polygon, remove_collinear, segment_distance, signed_area
from dart_sim.raster import farthest_free_point
from dart_sim.room_check import _polygons_cross, validate_room
from dart_sim.room_json import save_room as _save_room
from dart_sim.rooms import Box, Room, StartSpec

KINDS = ("rect", "L", "U", "multi")
DOOR_MIN = 0.8
INNER_WALL = 0.15
GRID = 0.05  # dimensions are rounded to this (m)


def _q(v: float) -> float:
    return round(round(v / GRID) * GRID, 6)


def _rect(w: float, h: float) -> np.ndarray:
    return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])


def _outline(kind: str, rng: np.random.Generator) -> np.ndarray:
    if kind == "rect":
        return _rect(_q(rng.uniform(3.0, 8.0)), _q(rng.uniform(3.0, 7.0)))
    if kind == "L":
        w, h = _q(rng.uniform(4.0, 9.0)), _q(rng.uniform(4.0, 8.0))
        nw, nh = _q(rng.uniform(0.35, 0.6) * w), _q(rng.uniform(0.35, 0.6) * h)
        poly = np.array([[0, 0], [w, 0], [w, h - nh], [w - nw, h - nh], [w - nw, h], [0, h]], dtype=float)
        return poly
    if kind == "U":
        w, h = _q(rng.uniform(5.0, 9.0)), _q(rng.uniform(4.0, 8.0))
        nw = _q(rng.uniform(0.3, 0.45) * w)
        nh = _q(rng.uniform(0.4, 0.6) * h)
        x0 = _q((w - nw) / 2.0)
        return np.array([[0, 0], [w, 0], [w, h], [x0 + nw, h], [x0 + nw, h - nh], [x0, h - nh], [x0, h], [0, h]], dtype=float)
    if kind == "multi":
        return _multi(rng)
    raise ValueError(f"kind: must be one of {KINDS}, got {kind!r}")


def _multi(rng: np.random.Generator) -> np.ndarray:
    """Rooms in a row along x, each joined to the next by a door through the wall between them."""
    n = int(rng.integers(2, 5))
    xs, ws, bs, ts = [], [], [], []
    x = 0.0
    for _ in range(n):
        w = _q(rng.uniform(2.5, 5.0))
        b = _q(rng.uniform(-0.5, 0.5))
        t = _q(b + rng.uniform(3.0, 5.0))
        xs.append(x)
        ws.append(w)
        bs.append(b)
        ts.append(t)
        x = _q(x + w + INNER_WALL)
    doors = []
    for k in range(n - 1):
        lo = max(bs[k], bs[k + 1]) + 0.35  # overlap of the two rooms' y ranges, minus margins
        hi = min(ts[k], ts[k + 1]) - 0.35
        width = max(_q(rng.uniform(DOOR_MIN, min(1.2, hi - lo))), DOOR_MIN)
        d = _q(rng.uniform(lo, hi - width))
        doors.append((d, round(d + width, 6)))
    # counter-clockwise: along the bottoms left to right, then along the tops right to left
    bottom: list[tuple[float, float]] = []
    for k in range(n):
        x0, x1 = xs[k], xs[k] + ws[k]
        if k > 0:
            bottom.append((x0, doors[k - 1][0]))
        bottom += [(x0, bs[k]), (x1, bs[k])]
        if k < n - 1:
            bottom.append((x1, doors[k][0]))
    top_rev: list[tuple[float, float]] = []
    for k in reversed(range(n)):
        part = []
        x0, x1 = xs[k], xs[k] + ws[k]
        if k < n - 1:
            part.append((x1, doors[k][1]))
        part += [(x1, ts[k]), (x0, ts[k])]
        if k > 0:
            part.append((x0, doors[k - 1][1]))
        top_rev += part
    return remove_collinear(np.array(bottom + top_rev, dtype=float))


def _poly_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between the boundaries of polygons a and b (0 when they cross)."""
    if _polygons_cross(a, b):
        return 0.0
    ea, eb = (a, np.roll(a, -1, axis=0)), (b, np.roll(b, -1, axis=0))
    d1 = min(float(segment_distance(x, y, *eb).min()) for x, y in a)
    d2 = min(float(segment_distance(x, y, *ea).min()) for x, y in b)
    return min(d1, d2)


def _place_boxes(outline: np.ndarray, rng: np.random.Generator, min_box: float, clearance: float) -> list[Box]:
    xmin, ymin = outline.min(axis=0)
    xmax, ymax = outline.max(axis=0)
    area = abs(signed_area(outline))
    wanted = int(rng.integers(0, max(1, int(area / 5.0)) + 1))
    boxes: list[Box] = []
    attempts = 0
    while len(boxes) < wanted and attempts < 300:
        attempts += 1
        sx = _q(max(min_box, rng.uniform(min_box, max(min_box, 1.0))))
        sy = _q(max(min_box, rng.uniform(min_box, max(min_box, 1.0))))
        sx, sy = max(sx, min_box), max(sy, min_box)
        yaw = 0.0 if rng.random() < 0.6 else round(float(rng.uniform(0.0, math.pi / 2)), 3)
        cx, cy = _q(rng.uniform(xmin, xmax)), _q(rng.uniform(ymin, ymax))
        box = Box((cx, cy), (sx, sy), yaw, round(float(rng.uniform(0.4, 0.8)), 2))
        c = box.corners()
        if not point_in_polygon(c[:, 0], c[:, 1], outline).all():
            continue
        if _poly_gap(c, outline) < clearance:
            continue
        if any(_poly_gap(c, other.corners()) < clearance or other.contains(cx, cy) for other in boxes):
            continue
        boxes.append(box)
    return boxes


def generate_room(seed: int, kind: str | None = None, min_box: float = 0.3, clearance: float = 0.6) -> Room:
    """A random valid room; ``kind`` None draws one of ``KINDS`` from the seed."""
    if min_box <= 0 or clearance < 0:
        raise ValueError(f"min_box must be > 0 and clearance >= 0, got {min_box}, {clearance}")
    rng = np.random.default_rng([seed, 7])
    kind = kind if kind is not None else KINDS[int(rng.integers(len(KINDS)))]
    outline = _outline(kind, rng)
    boxes = _place_boxes(outline, rng, min_box, clearance)
    name = f"gen-{kind}-{seed}"
    room = Room(name=name, outline=outline, boxes=boxes, start=StartSpec(), source=f"<generated {name}>")
    x, y = farthest_free_point(room)
    heading = wrap_angle(float(rng.integers(4)) * math.pi / 2.0)
    room.start = StartSpec(pose=Pose2D(round(x, 3), round(y, 3), heading), arrangement="back_to_back")
    validate_room(room, clearance=clearance)
    return room


def save_room(room: Room, path) -> None:
    """Write ``room`` in the project's JSON format (see ``room_json.save_room``)."""
    _save_room(room, path)
