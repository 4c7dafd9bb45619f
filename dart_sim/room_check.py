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
ROBOT_HALF = 0.15  # a start pose needs this much room around it (half the NAO footprint, m)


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
    """The pose is finite, in the free space, and the robot standing there overlaps nothing."""
    src = room.source
    if not pose.is_finite():
        raise InputError(f"{src}: {field}: must be finite")
    where = f"({pose.x:.2f}, {pose.y:.2f})"
    x, y = np.array([pose.x]), np.array([pose.y])
    if room.free_mask is not None:
        fm = room.free_mask
        ix = int(math.floor((pose.x - fm.origin[0]) / fm.resolution))
        iy = int(math.floor((pose.y - fm.origin[1]) / fm.resolution))
        if not (0 <= ix < fm.mask.shape[0] and 0 <= iy < fm.mask.shape[1]) or not fm.mask[ix, iy]:
            raise InputError(f"{src}: {field}: {where} is not on a free pixel")
        k = int(math.ceil(ROBOT_HALF / fm.resolution)) - 1  # pixels whose centres the robot covers
        window = fm.mask[max(ix - k, 0): ix + k + 1, max(iy - k, 0): iy + k + 1]
        gi, gj = np.nonzero(~window)
        if len(gi):
            dx = (gi + max(ix - k, 0) - ix) * fm.resolution
            dy = (gj + max(iy - k, 0) - iy) * fm.resolution
            if np.hypot(dx, dy).min() < ROBOT_HALF - fm.resolution:
                raise InputError(f"{src}: {field}: a robot at {where} would overlap a wall")
        return
    poly = np.asarray(room.outline, dtype=float)
    if not point_in_polygon(x, y, poly)[0]:
        raise InputError(f"{src}: {field}: {where} is outside the outline")
    for i, box in enumerate(room.boxes):
        if box.contains(x, y)[0]:
            raise InputError(f"{src}: {field}: {where} is inside boxes[{i}]")
    wall = float(segment_distance(pose.x, pose.y, *_edges(poly)).min())
    if wall < ROBOT_HALF:
        raise InputError(f"{src}: {field}: a robot at {where} would overlap a wall ({wall:.2f} m away, needs {ROBOT_HALF} m)")
    for i, box in enumerate(room.boxes):
        c = box.corners()
        d = float(segment_distance(pose.x, pose.y, *_edges(c)).min())
        if d < ROBOT_HALF:
            raise InputError(f"{src}: {field}: a robot at {where} would overlap boxes[{i}] ({d:.2f} m away, needs {ROBOT_HALF} m)")


def _check_apart(room: Room, poses: list[Pose2D], field: str) -> None:
    for i in range(len(poses)):
        for k in range(i):
            if poses[i].distance_to(poses[k]) < 2 * ROBOT_HALF - 0.01 - 1e-9:
                raise InputError(f"{room.source}: {field}[{i}]: overlaps the robot at {field}[{k}]")


def validate_room(room: Room, clearance: float = 0.6) -> None:
    """Raise InputError for the first problem found; return None for a valid room."""
    if room.free_mask is None:
        _check_outline(room)
        _check_boxes(room, clearance)
    s = room.start
    if s.arrangement == "poses":
        for i, p in enumerate(s.poses):
            _check_pose(room, p, f"start.poses[{i}]")
        _check_apart(room, list(s.poses), "start.poses")
    elif s.pose is not None:
        _check_pose(room, s.pose, "start.pose")


def check_start_poses(room: Room, poses: list[Pose2D]) -> None:
    """Raise InputError unless every robot of an arrangement stands free of walls, boxes and the
    others (a room valid for one robot may have no room for the second one's back-to-back place)."""
    arrangement = room.start.arrangement
    for i, p in enumerate(poses):
        _check_pose(room, p, f"start ({arrangement}, robot {i + 1} of {len(poses)})")
    _check_apart(room, poses, f"start ({arrangement}) robot")
