"""The two JSON room formats: the project's own (``outline``) and HouseExpo (``verts``).

Parsing checks types and shapes field by field and raises InputError naming the file and the
field (``boxes[2].size: must be positive``); geometric checks live in ``room_check``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from dart_sim.polygon import simplify
from dart_sim.rooms import ARRANGEMENTS, Box, Room, StartSpec

HOUSE_EXPO_TOLERANCE = 0.02  # Douglas-Peucker tolerance removing the ~1 cm staircase jitter (m)


def _number(value: Any, where: str, src: Path) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{src}: {where}: must be a finite number, got {value!r}")
    return float(value)


def _vector(value: Any, n: int, where: str, src: Path) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise InputError(f"{src}: {where}: must be a list of {n} numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]", src) for i, v in enumerate(value))


def _points(value: Any, where: str, src: Path) -> np.ndarray:
    if not isinstance(value, list) or len(value) < 3:
        raise InputError(f"{src}: {where}: must be a list of at least 3 [x, y] points")
    return np.array([_vector(p, 2, f"{where}[{i}]", src) for i, p in enumerate(value)], dtype=float)


def _box(value: Any, where: str, src: Path) -> Box:
    if not isinstance(value, dict):
        raise InputError(f"{src}: {where}: must be an object with center and size")
    for key in ("center", "size"):
        if key not in value:
            raise InputError(f"{src}: {where}.{key}: missing")
    center = _vector(value["center"], 2, f"{where}.center", src)
    size = _vector(value["size"], 2, f"{where}.size", src)
    if min(size) <= 0:
        raise InputError(f"{src}: {where}.size: must be positive, got {list(size)}")
    yaw = _number(value.get("yaw", 0.0), f"{where}.yaw", src)
    height = _number(value.get("height", 0.5), f"{where}.height", src)
    if height <= 0:
        raise InputError(f"{src}: {where}.height: must be positive, got {height}")
    return Box(center=(center[0], center[1]), size=(size[0], size[1]), yaw=yaw, height=height)


def _start(value: Any, src: Path) -> StartSpec:
    if value is None:
        return StartSpec()
    if not isinstance(value, dict):
        raise InputError(f"{src}: start: must be an object")
    pose = None
    if "pose" in value:
        pose = Pose2D(*_vector(value["pose"], 3, "start.pose", src))
    if "poses" in value:
        raw = value["poses"]
        if not isinstance(raw, list) or not raw:
            raise InputError(f"{src}: start.poses: must be a non-empty list of [x, y, theta]")
        poses = tuple(Pose2D(*_vector(p, 3, f"start.poses[{i}]", src)) for i, p in enumerate(raw))
        arrangement = value.get("arrangement", "poses")
        if arrangement != "poses":
            raise InputError(f"{src}: start.arrangement: must be 'poses' when start.poses is given")
        return StartSpec(pose=poses[0], arrangement="poses", poses=poses)
    arrangement = value.get("arrangement", "back_to_back")
    if arrangement not in ARRANGEMENTS or arrangement == "poses":
        raise InputError(f"{src}: start.arrangement: must be 'back_to_back' or 'line', got {arrangement!r}")
    return StartSpec(pose=pose, arrangement=arrangement)


def parse_room_dict(data: Any, src: Path) -> Room:
    """A Room from the decoded JSON of either format (not yet geometrically validated)."""
    if not isinstance(data, dict):
        raise InputError(f"{src}: top level: must be an object with 'outline' or 'verts'")
    if "outline" in data:
        name = data.get("name", src.stem)
        if not isinstance(name, str):
            raise InputError(f"{src}: name: must be a string")
        outline = _points(data["outline"], "outline", src)
        raw_boxes = data.get("boxes", [])
        if not isinstance(raw_boxes, list):
            raise InputError(f"{src}: boxes: must be a list")
        boxes = [_box(b, f"boxes[{i}]", src) for i, b in enumerate(raw_boxes)]
        return Room(name=name, outline=outline, boxes=boxes, start=_start(data.get("start"), src), source=str(src))
    if "verts" in data:
        verts = _points(data["verts"], "verts", src)
        if len(verts) > 3 and np.allclose(verts[0], verts[-1]):
            verts = verts[:-1]
        outline = simplify(verts, HOUSE_EXPO_TOLERANCE)
        # the file's name, not the dataset's hash id, is what people recognise in stats and logs
        return Room(name=src.stem, outline=outline, boxes=[], start=StartSpec(), source=str(src))
    raise InputError(f"{src}: top level: neither 'outline' (our format) nor 'verts' (HouseExpo) found")


def load_json_room(src: Path) -> Room:
    """Parse a JSON room file; syntax errors name the line and column."""
    try:
        text = src.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{src}: cannot read: {exc}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{src}: line {exc.lineno} column {exc.colno}: JSON syntax error: {exc.msg}") from exc
    return parse_room_dict(data, src)


def room_to_dict(room: Room) -> dict[str, Any]:
    """The project's JSON form of a polygon room (image rooms have no such form)."""
    if room.free_mask is not None:
        raise ValueError(f"{room.source}: an image room cannot be saved as JSON")
    out: dict[str, Any] = {
        "name": room.name,
        "outline": [[round(float(x), 6), round(float(y), 6)] for x, y in room.outline],
        "boxes": [
            {
                "center": [round(b.center[0], 6), round(b.center[1], 6)],
                "size": [round(b.size[0], 6), round(b.size[1], 6)],
                "yaw": round(b.yaw, 6),
                "height": round(b.height, 6),
            }
            for b in room.boxes
        ],
    }
    s = room.start
    if s.arrangement == "poses":
        out["start"] = {"poses": [[round(v, 6) for v in p] for p in s.poses]}
    elif s.pose is not None or s.arrangement != "back_to_back":
        start: dict[str, Any] = {"arrangement": s.arrangement}
        if s.pose is not None:
            start["pose"] = [round(v, 6) for v in s.pose]
        out["start"] = start
    return out


def save_room(room: Room, path: str | Path) -> None:
    """Write a polygon room in the project's JSON format."""
    Path(path).write_text(json.dumps(room_to_dict(room), indent=2) + "\n", encoding="utf-8")
