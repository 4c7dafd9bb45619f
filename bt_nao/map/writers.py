"""One writer per ``UpdateKind``: the only code that turns a map update into cells.

The robot that makes an update and every agent that receives it call ``apply``, so all copies
write the same cells. Geometry, all in the map frame; the footprint is the ``length`` x ``width``
rectangle centred on a pose and rotated by its heading; "ahead" is along the heading, "left" is
the heading turned +90 degrees:

- FREE_POSITION: the footprint at ``pose`` -> O.
- FREE_SEGMENT: the footprints at ``pose_from`` and ``pose`` plus the ``width``-wide rectangle swept
  between the two positions -> O.
- OBSTACLE: the FREE_SEGMENT ``pose_from`` -> ``pose`` when ``pose_from`` is given; then, on each
  half of the width (left half: ``d_left``, right half: ``d_right``, distances measured from the
  pose's position along its heading), the gap from the footprint's front edge to the obstacle
  -> O and a block ``reach`` deep beyond it -> H. An infinite side takes the other side's
  distance; with both infinite nothing is marked ahead (no echo: only the walk is known). An
  obstacle nearer than the front edge is placed at the front edge: the robot stands on its
  footprint, so its footprint is never an obstacle.
- SUSPECTED_FREE / SUSPECTED_OBSTACLE: a ``width`` x ``reach`` rectangle directly ahead of the
  footprint's front edge -> XO / XH.

Every writer validates the update (finite poses, positive finite sizes, distances >= 0 and not
NaN) and the resulting extent before touching the map, and raises ValueError otherwise.
Each returns the keys of the tiles that changed.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.map.cells import CELLS_PER_METRE, Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.raster import Rect, rasterise, union_box
from bt_nao.map.tiles import TileKey
from bt_nao.map.updates import MapUpdate, UpdateKind

Shapes = list[tuple[Rect, Cell]]
# m: no coordinate or size of an update may be larger: the shapes' geometry (x 100 cells per
# metre, differences, hypot) stays finite below it; the map's extent check then rejects the
# far ones with its own message (a decoded message may carry a finite 1e308)
MAX_LENGTH = 1e300


def _finite_pose(pose: Pose2D) -> bool:
    """Finite, and near enough for the geometry not to overflow (a decoded message may carry
    1e308: finite, but its shapes' corners would not be)."""
    return Pose2D(*pose).is_finite() and abs(pose.x) <= MAX_LENGTH and abs(pose.y) <= MAX_LENGTH


def _validate(update: MapUpdate) -> None:
    """Raise ValueError naming the first bad field of ``update``."""
    if not isinstance(update.kind, UpdateKind):
        raise ValueError(f"unknown update kind {update.kind!r}")
    if not _finite_pose(update.pose):
        raise ValueError(f"{update.kind.name}: pose must be finite and within {MAX_LENGTH:g} m, got {tuple(update.pose)}")
    if update.pose_from is not None and not _finite_pose(update.pose_from):
        raise ValueError(f"{update.kind.name}: pose_from must be finite and within {MAX_LENGTH:g} m, "
                         f"got {tuple(update.pose_from)}")
    for name in ("width", "length", "reach"):
        value = getattr(update, name)
        if not (math.isfinite(value) and 0 < value <= MAX_LENGTH):
            raise ValueError(f"{update.kind.name}: {name} must be positive and at most {MAX_LENGTH:g} m, got {value}")
    for name in ("d_left", "d_right"):
        value = getattr(update, name)
        if math.isnan(value) or value < 0 or (math.isfinite(value) and value > MAX_LENGTH):
            raise ValueError(f"{update.kind.name}: {name} must be >= 0 and at most {MAX_LENGTH:g} m (or inf), got {value}")
    if update.kind is UpdateKind.FREE_SEGMENT and update.pose_from is None:
        raise ValueError("FREE_SEGMENT: pose_from is required")


def footprint(pose: Pose2D, length: float, width: float) -> Rect:
    """The ``length`` x ``width`` rectangle centred on ``pose`` and rotated by its heading."""
    return Rect.along(pose.x, pose.y, pose.theta, -length / 2, length / 2, -width / 2, width / 2)


def _segment(a: Pose2D, b: Pose2D, length: float, width: float) -> Shapes:
    """The footprints at both ends and the swept rectangle between them, all O."""
    distance = math.hypot(b.x - a.x, b.y - a.y)
    if distance == 0:
        return [(footprint(a, length, width), Cell.O), (footprint(b, length, width), Cell.O)]
    heading = math.atan2(b.y - a.y, b.x - a.x)
    if _same_direction(a.theta, heading) and _same_direction(b.theta, heading):
        # Walking straight ahead: the three pieces are one rectangle (same cells, one pass).
        return [(Rect.along(a.x, a.y, heading, -length / 2, distance + length / 2, -width / 2, width / 2), Cell.O)]
    return [(footprint(a, length, width), Cell.O), (footprint(b, length, width), Cell.O),
            (Rect.along(a.x, a.y, heading, 0.0, distance, -width / 2, width / 2), Cell.O)]


def _same_direction(a: float, b: float) -> bool:
    return abs(wrap_angle(a - b)) < 1e-9


def free_position_shapes(update: MapUpdate) -> Shapes:
    """FREE_POSITION: the footprint at the pose."""
    return [(footprint(update.pose, update.length, update.width), Cell.O)]


def free_segment_shapes(update: MapUpdate) -> Shapes:
    """FREE_SEGMENT: the walk from ``pose_from`` to ``pose``."""
    assert update.pose_from is not None  # checked by _validate
    return _segment(update.pose_from, update.pose, update.length, update.width)


def obstacle_shapes(update: MapUpdate) -> Shapes:
    """OBSTACLE: the walk (if ``pose_from``), then the free gap and the obstacle block per side."""
    p, half_l, half_w = update.pose, update.length / 2, update.width / 2
    shapes = _segment(update.pose_from, p, update.length, update.width) if update.pose_from else []
    left = update.d_left if math.isfinite(update.d_left) else update.d_right
    right = update.d_right if math.isfinite(update.d_right) else update.d_left
    for distance, v0, v1 in ((left, 0.0, half_w), (right, -half_w, 0.0)):
        if not math.isfinite(distance):
            continue
        start = max(distance, half_l)
        if start > half_l:
            # The gap stops just short of the block, so its last row is not claimed by both.
            shapes.append((Rect.along(p.x, p.y, p.theta, half_l, start - 1e-6, v0, v1), Cell.O))
        shapes.append((Rect.along(p.x, p.y, p.theta, start, start + update.reach, v0, v1), Cell.H))
    return shapes


def _ahead(update: MapUpdate, state: Cell) -> Shapes:
    p, half_l, half_w = update.pose, update.length / 2, update.width / 2
    return [(Rect.along(p.x, p.y, p.theta, half_l, half_l + update.reach, -half_w, half_w), state)]


def suspected_free_shapes(update: MapUpdate) -> Shapes:
    """SUSPECTED_FREE: the rectangle ahead of the footprint, XO."""
    return _ahead(update, Cell.XO)


def suspected_obstacle_shapes(update: MapUpdate) -> Shapes:
    """SUSPECTED_OBSTACLE: the rectangle ahead of the footprint, XH."""
    return _ahead(update, Cell.XH)


SHAPES: dict[UpdateKind, Callable[[MapUpdate], Shapes]] = {
    UpdateKind.FREE_POSITION: free_position_shapes,
    UpdateKind.FREE_SEGMENT: free_segment_shapes,
    UpdateKind.OBSTACLE: obstacle_shapes,
    UpdateKind.SUSPECTED_FREE: suspected_free_shapes,
    UpdateKind.SUSPECTED_OBSTACLE: suspected_obstacle_shapes,
}


def write_shapes(grid: TiledMap, shapes: Shapes) -> set[TileKey]:
    """Rasterise ``shapes`` and max-merge them into ``grid`` all or nothing. Returns the keys of
    the tiles that changed; ValueError (map unchanged) if the result would exceed the extent."""
    if not shapes:
        return set()
    i0, j0, i1, j1 = union_box(shapes)
    # Refuse an absurd shape before rasterising it (the exact check follows below).
    if max(i1 - i0, j1 - j0) > grid.max_cells + 4:
        raise ValueError(
            f"shape spans {(i1 - i0) / CELLS_PER_METRE:.2f} m x {(j1 - j0) / CELLS_PER_METRE:.2f} m,"
            f" beyond max_extent_m={grid.max_extent_m}"
        )
    pieces = rasterise(shapes, (i0, j0, i1, j1))
    if not pieces:
        return set()
    grid.check_extent(min(p[0] for p in pieces), min(p[1] for p in pieces),
                      max(p[0] + p[2].shape[0] for p in pieces), max(p[1] + p[2].shape[1] for p in pieces))
    changed: set[TileKey] = set()
    for a, b, cells in pieces:  # valid cell values, cropped, extent checked: the trusted path
        changed |= grid.merge_validated(a, b, cells)
    return changed


def shapes_of(update: MapUpdate) -> Shapes:
    """The validated shapes an update writes; ValueError naming the bad field otherwise."""
    _validate(update)
    return SHAPES[update.kind](update)


def write_free_position(grid: TiledMap, update: MapUpdate) -> set[TileKey]:
    """Write a FREE_POSITION update; returns the changed tile keys."""
    return write_shapes(grid, free_position_shapes(_checked(update, UpdateKind.FREE_POSITION)))


def write_free_segment(grid: TiledMap, update: MapUpdate) -> set[TileKey]:
    """Write a FREE_SEGMENT update; returns the changed tile keys."""
    return write_shapes(grid, free_segment_shapes(_checked(update, UpdateKind.FREE_SEGMENT)))


def write_obstacle(grid: TiledMap, update: MapUpdate) -> set[TileKey]:
    """Write an OBSTACLE update; returns the changed tile keys."""
    return write_shapes(grid, obstacle_shapes(_checked(update, UpdateKind.OBSTACLE)))


def write_suspected_free(grid: TiledMap, update: MapUpdate) -> set[TileKey]:
    """Write a SUSPECTED_FREE update; returns the changed tile keys."""
    return write_shapes(grid, suspected_free_shapes(_checked(update, UpdateKind.SUSPECTED_FREE)))


def write_suspected_obstacle(grid: TiledMap, update: MapUpdate) -> set[TileKey]:
    """Write a SUSPECTED_OBSTACLE update; returns the changed tile keys."""
    return write_shapes(grid, suspected_obstacle_shapes(_checked(update, UpdateKind.SUSPECTED_OBSTACLE)))


def _checked(update: MapUpdate, kind: UpdateKind) -> MapUpdate:
    _validate(update)
    if update.kind is not kind:
        raise ValueError(f"writer for {kind.name} given a {update.kind.name} update")
    return update


WRITERS: dict[UpdateKind, Callable[[TiledMap, MapUpdate], set[TileKey]]] = {
    UpdateKind.FREE_POSITION: write_free_position,
    UpdateKind.FREE_SEGMENT: write_free_segment,
    UpdateKind.OBSTACLE: write_obstacle,
    UpdateKind.SUSPECTED_FREE: write_suspected_free,
    UpdateKind.SUSPECTED_OBSTACLE: write_suspected_obstacle,
}


def apply(map: TiledMap, update: MapUpdate) -> set[TileKey]:  # noqa: A002  (name fixed by the API)
    """Write ``update`` into ``map`` with the writer for its kind; returns the changed tile keys.
    ValueError (map unchanged) for an invalid update or a write beyond ``max_extent_m``."""
    writer = WRITERS.get(update.kind) if isinstance(update.kind, UpdateKind) else None
    if writer is None:
        raise ValueError(f"unknown update kind {update.kind!r}")
    return writer(map, update)  # the writer validates the rest
