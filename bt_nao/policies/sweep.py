"""The sonar-sweep survey look shared by the frontier and coordinated policies."""

from __future__ import annotations

from dataclasses import dataclass

from bt_nao.behaviours.context import RobotContext
from bt_nao.geometry import Pose2D
from bt_nao.map.marks import sweep_mark
from bt_nao.map.updates import MapUpdate
from bt_nao.policies.seed import SeedTuning


@dataclass(frozen=True)
class SweepTuning(SeedTuning):
    """The seed's numbers plus the sweep's: less than ``min_free_reach`` proven ahead marks XH,
    as the source (something is right in front)."""

    min_free_reach: float = 0.10


def sweep_update(ctx: RobotContext, pose: Pose2D, left: float, right: float, tuning: SweepTuning,
                 free_reach: float, confirm: bool = False) -> MapUpdate:
    """One look's mark over the footprint-wide strip the sonar proves empty ahead, from the
    distances along the heading to which each half is proven empty (``map.marks.sweep_mark``):
    XO up to ``free_reach``, or with ``confirm`` O up to it; XH ``survey_reach`` deep when less
    than ``min_free_reach`` is proven."""
    proven = min(left, right) - ctx.front_offset()
    return sweep_mark(ctx.footprint_update, pose, proven, min_reach=tuning.min_free_reach,
                      suspect_reach=tuning.survey_reach, free_reach=free_reach, confirm=confirm)
