"""Map-update builders: what one sonar look proves, as the ``MapUpdate`` objects the writers apply.

Pure geometry: the caller says where the robot stands, what the sonar saw and how large the
marks may be; nothing here reads a body, a map or a policy. ``mark`` is the caller's footprint
factory (``RobotContext.footprint_update``: the body's footprint), so every footprint-sized
mark has the one footprint rule; the pose's uncertainty comes off the sonar-proven distances.

- ``sweep_mark``: the footprint-wide strip ahead that the sonar proves empty (a sonar sweep);
- ``wing_marks``: the rest of each sonar cone its nearest echo proves empty, beside that strip;
- ``cone_marks``: all of each sonar cone its nearest echo proves empty (a reading taken while
  the robot walks or turns).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from bt_nao.geometry import Pose2D, bands_in_cone, bands_in_sector
from bt_nao.map.cells import Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.raster import read_inside
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.map.writers import SHAPES


class FootprintMark(Protocol):
    """Makes a footprint-sized MapUpdate of ``kind`` at ``pose`` (other fields as keywords)."""

    def __call__(self, kind: UpdateKind, pose: Pose2D, **kwargs: float | Pose2D | None) -> MapUpdate: ...


class Transducer(Protocol):
    """The part of a sonar's mount (``bodies.base.SonarSpec``) the builders read."""

    name: str
    x: float
    y: float
    yaw: float
    cone: float
    max_range: float


def sweep_mark(mark: FootprintMark, pose: Pose2D, proven: float, *, min_reach: float, suspect_reach: float,
               free_reach: float, confirm: bool = False) -> MapUpdate:
    """A sonar sweep's mark over the footprint-wide strip proven empty ``proven`` m ahead of the
    footprint's front edge: XH ``suspect_reach`` deep when less than ``min_reach`` is proven
    (something is right in front, as the source's survey); else XO up to ``free_reach``, or with
    ``confirm`` O (``FREE from X to X'``) up to ``free_reach``, so the free space right up to a
    wall counts."""
    if proven < min_reach:
        return mark(UpdateKind.SUSPECTED_OBSTACLE, pose, reach=suspect_reach)
    if confirm:
        return mark(UpdateKind.FREE_SEGMENT, pose.ahead(min(proven, free_reach)), pose_from=pose)
    return mark(UpdateKind.SUSPECTED_FREE, pose, reach=min(proven, free_reach))


def wing_marks(pose: Pose2D, looks: Iterable[tuple[Transducer, float]], length: float, width: float, *,
               fan_fraction: float, margin: float, pose_margin: float, free_reach: float, depth: float,
               min_width: float) -> list[MapUpdate]:
    """XO beside the survey strip: the rest of each sonar cone that its nearest echo proves
    empty, as ``XO POS`` rectangles ``depth`` deep (``bands_in_sector``), for a body of
    ``length`` x ``width`` standing at ``pose``; ``looks`` are (transducer, nearest echo m).

    A transducer's nearest echo at ``d`` means nothing that reflects lies in its cone nearer
    than ``d``. The rectangles run from the footprint's side edge outward, reach no farther
    from the transducer than ``d`` (less ``margin`` and ``pose_margin``, as every sonar-proven
    distance), stay within ``fan_fraction`` of the cone's half angle (the rim is where a real
    sonar is least sensitive and the simulated one's rays are sparsest), no deeper than
    ``free_reach`` ahead of the footprint and at least ``min_width`` wide. Suspected, not
    confirmed free: the sonar has not seen the floor, and a later obstacle mark outranks XO.
    Presence (0) marks nothing; a transducer given twice (a body with one sonar has it on both
    sides) looks once. Near the robot the cones are no wider than the footprint, so the first
    band is usually empty; a wall 1.6 m ahead leaves three bands per side, 0.35, 0.69 and 0.73 m
    wide (about 1 m^2 on both sides, against the strip's 0.45)."""
    front, half_width = length / 2.0, width / 2.0
    out = []
    for sonar, echo in {s.name: (s, echo) for s, echo in looks}.values():
        if not echo > 0.0 or abs(sonar.y) > half_width:
            continue
        side = 1.0 if sonar.yaw >= 0.0 else -1.0  # mirror a right-pointing cone to the left
        axis, half = side * sonar.yaw, sonar.cone / 2.0 * fan_fraction
        bands = bands_in_sector((sonar.x, side * sonar.y), max(axis - half, -1.5), min(axis + half, 1.5),
                                min(echo, sonar.max_range) - margin - pose_margin, half_width,
                                front, front + free_reach, depth, min_width)
        for x0, x1, y0, y1 in bands:
            centre = pose * Pose2D(x0 - front, side * (y0 + y1) / 2.0, 0.0)
            out.append(MapUpdate(UpdateKind.SUSPECTED_FREE, centre, width=y1 - y0, length=length, reach=x1 - x0))
    return out


def cone_marks(pose: Pose2D, looks: Iterable[tuple[Transducer, float]], *, fan_fraction: float, margin: float,
               reach: float, depth: float, min_width: float, angle_slack: float = 0.0) -> list[MapUpdate]:
    """XO over what each sonar cone's nearest echo proves empty, for a body at ``pose``;
    ``looks`` are (transducer, nearest echo m), as ``wing_marks``.

    Each cone becomes ``XO POS`` rectangles along its axis, ``depth`` deep from the transducer
    (``bands_in_cone``), reaching no farther than the echo (or the transducer's range, or
    ``reach``) less ``margin``, and within ``fan_fraction`` of the cone's half angle less
    ``angle_slack`` (rad: how far the body may have turned since the reading was taken).
    Presence (0) marks nothing; a transducer given twice looks once."""
    out = []
    for sonar, echo in {s.name: (s, echo) for s, echo in looks}.values():
        radius = min(echo, sonar.max_range, reach) - margin
        half = sonar.cone / 2.0 * fan_fraction - angle_slack
        if not (echo > 0.0 and radius > depth and half > 0.0):
            continue
        axis = pose * Pose2D(sonar.x, sonar.y, sonar.yaw)
        for x0, x1, half_width in bands_in_cone(radius, half, depth, min_width):
            # XO POS marks the rectangle just ahead of a (tiny) footprint centred at x0
            start = axis * Pose2D(x0 - _TINY / 2.0, 0.0, 0.0)
            out.append(MapUpdate(UpdateKind.SUSPECTED_FREE, start, width=2.0 * half_width, length=_TINY,
                                 reach=x1 - x0))
    return out


_TINY = 0.001  # m: the footprint a cone mark is placed with (a MapUpdate's length must be > 0)


def adds_unknown(grid: TiledMap, update: MapUpdate, at_least: int) -> bool:
    """Whether ``update`` would cover at least ``at_least`` unknown (X) fine cells of ``grid``."""
    rects = [rect for rect, _ in SHAPES[update.kind](update)]
    return int((read_inside(grid, rects) == Cell.X).sum()) >= at_least
