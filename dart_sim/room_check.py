"""Geometric validation of rooms; every failure is an InputError naming the file and the field.

Checks: a simple, non-degenerate outline; boxes inside it; boxes neither overlapping nor closer
to each other than the minimum clearance; start poses neither outside the room nor inside an
obstacle.
"""

from __future__ import annotations

import math

import numpy as np

from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from dart_sim.polygon import point_in_polygon, segment_distance, self_intersection, signed_area
from dart_sim.rooms import Box, Room

MIN_AREA = 1e-4  # m^2; below this an outline is degenerate


def _edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return poly, np.roll(poly, -1, axis=0)


def _polygons_cross(p: np.ndarray, q: np.ndarray) -> bool:
    """True when any edge of convex-or-not polygon p crosses an edge of q."""
    from dart_sim.polygon import _segments_cross

    pa, pb = _edges(p)
    qa, qb = _edges(q)
    return any(_segments_cross(pa[i], pb[i], qa[k], qb[k]) for i in range(len(p)) for k in range(len(q)))


def box_distance(a: Box, b: Box) -> float:
    """The distance between two boxes' floor rectangles (0 when they touch or overlap)."""
    ca, cb = a.corners(), b.corners()
    if _polygons_cross(ca, cb) or a.contains(cb[:, 0], cb[:, 1]).any() or b.contains(ca[:, 0], ca[:, 1]).any():
        return 0.0
    da = min(float(segment_distance(x, y, *_edges(cb)).min()) for x, y in ca)
    db = min(float(segment_distance(x, y, *_edges(ca)).min()) for x, y in cb)
    return min(da, db)


def _check_outline(room: Room) -> None:
    src, poly = room.source, np.asarray(room.outline, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
        raise InputError(f"{src}: outline: needs at least 3 [x, y] vertices")
    if not np.isfinite(poly).all():
        raise InputError(f"{src}: outline: coordinates must be finite")
    crossing = self_intersection(poly)
    if crossing is not None:
        i, k = crossing
        raise InputError(f"{src}: outline: not a simple polygon (edge {i} touches or crosses edge {k})")
    if abs(signed_area(poly)) < MIN_AREA:
        raise InputError(f"{src}: outline: degenerate (area {abs(signed_area(poly)):.2g} m^2)")


def _check_boxes(room: Room, clearance: float) -> None:
    src, poly = room.source, np.asarray(room.outline, dtype=float)
    for i, box in enumerate(room.boxes):
        c = box.corners()
        if not point_in_polygon(c[:, 0], c[:, 1], poly).all() or _polygons_cross(c, poly):
            raise InputError(f"{src}: boxes[{i}]: not inside the outline")
    for i in range(len(room.boxes)):
        for k in range(i + 1, len(room.boxes)):
            d = box_distance(room.boxes[i], room.boxes[k])
            if d <= 0.0:
                raise InputError(f"{src}: boxes[{k}]: overlaps boxes[{i}]")
            if d < clearance - 1e-9:
                raise InputError(
                    f"{src}: boxes[{k}]: {d:.3f} m from boxes[{i}], closer than the minimum clearance {clearance:.2f} m"
                )


def _check_pose(room: Room, pose: Pose2D, field: str) -> None:
    src = room.source
    if not pose.is_finite():
        raise InputError(f"{src}: {field}: must be finite")
    x, y = np.array([pose.x]), np.array([pose.y])
    if room.free_mask is not None:
        fm = room.free_mask
        ix = int(math.floor((pose.x - fm.origin[0]) / fm.resolution))
        iy = int(math.floor((pose.y - fm.origin[1]) / fm.resolution))
        if not (0 <= ix < fm.mask.shape[0] and 0 <= iy < fm.mask.shape[1]) or not fm.mask[ix, iy]:
            raise InputError(f"{src}: {field}: ({pose.x:.2f}, {pose.y:.2f}) is not on a free pixel")
        return
    if not point_in_polygon(x, y, np.asarray(room.outline, dtype=float))[0]:
        raise InputError(f"{src}: {field}: ({pose.x:.2f}, {pose.y:.2f}) is outside the outline")
    for i, box in enumerate(room.boxes):
        if box.contains(x, y)[0]:
            raise InputError(f"{src}: {field}: ({pose.x:.2f}, {pose.y:.2f}) is inside boxes[{i}]")


def validate_room(room: Room, clearance: float = 0.6) -> None:
    """Raise InputError for the first problem found; return None for a valid room."""
    if room.free_mask is None:
        _check_outline(room)
        _check_boxes(room, clearance)
    s = room.start
    if s.arrangement == "poses":
        for i, p in enumerate(s.poses):
            _check_pose(room, p, f"start.poses[{i}]")
    elif s.pose is not None:
        _check_pose(room, s.pose, "start.pose")
        if s.arrangement == "back_to_back":
            _check_pose(room, room.start_poses(2)[1], "start.pose (second robot, back to back)")
