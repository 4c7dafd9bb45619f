"""What the robot sees around it: the four neighbouring areas a survey marks, and walks over
ground already walked."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_nao.behaviours.context import RobotContext
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell
from bt_nao.map.raster import Rect, read_inside


@dataclass(frozen=True)
class Area:
    """The fine cells of the neighbouring area in one survey direction."""

    turn: float  # relative to the current heading
    total: int
    unknown: int  # X
    suspected_free: int  # XO
    suspected_obstacle: int  # XH

    @property
    def undetermined(self) -> int:
        return self.unknown + self.suspected_free + self.suspected_obstacle


def area_cells(ctx: RobotContext, pose: Pose2D, reach: float) -> np.ndarray:
    """The fine cell states of the ``width`` x ``reach`` rectangle directly ahead of the
    footprint at ``pose`` (the rectangle a survey marks, read by the writers' own rule)."""
    half_l, half_w = ctx.body.spec.length / 2, ctx.body.spec.width / 2
    return read_inside(ctx.map, [Rect.along(pose.x, pose.y, pose.theta, half_l, half_l + reach, -half_w, half_w)])


def adjacent_areas(ctx: RobotContext, reach: float) -> list[Area]:
    """The four neighbouring areas (ahead, left, behind, right), the ``reach``-deep rectangles
    a survey marks, with their fine-cell counts."""
    pose = ctx.pose()
    out = []
    for k, turn in enumerate((0.0, math.pi / 2, math.pi, -math.pi / 2)):
        cells = area_cells(ctx, Pose2D(pose.x, pose.y, pose.theta + k * math.pi / 2), reach)
        counts = np.bincount(cells, minlength=5)
        out.append(Area(turn, int(cells.size), int(counts[Cell.X]), int(counts[Cell.XO]), int(counts[Cell.XH])))
    return out


def walked_ahead(ctx: RobotContext, pose: Pose2D, distance: float, peer_clearance: float) -> bool:
    """True when a straight walk of ``distance`` from ``pose`` stays on ground a footprint has
    already stood on or walked through: every fine cell the footprint would sweep is O (the
    body lies inside its footprint), and no teammate was last seen within ``peer_clearance`` of
    the walk's reach (O is where a robot *was*; a teammate may be there now)."""
    if distance <= 0:
        return True
    reach = distance + ctx.body.spec.length
    if any(math.hypot(p.x - pose.x, p.y - pose.y) < reach + peer_clearance for p in ctx.peer_poses.values()):
        return False
    cells = area_cells(ctx, pose, distance)
    return bool(cells.size) and bool((cells == Cell.O).all())


def source_direction(ctx: RobotContext, reach: float, fraction: float) -> float | None:
    """The source's rule: among the undetermined adjacent areas (at least ``fraction`` of an
    area's cells X, XO or XH), a suspected obstacle first (at least ``fraction`` XH), else the
    one needing the smallest turn; None when all four are known."""
    open_areas = [a for a in adjacent_areas(ctx, reach) if a.total and a.undetermined >= fraction * a.total]
    if not open_areas:
        return None
    suspected = [a for a in open_areas if a.suspected_obstacle >= fraction * a.total]
    pool = suspected or open_areas
    return min(pool, key=lambda a: abs(a.turn)).turn
