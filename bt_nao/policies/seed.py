"""The ``seed`` policy: the source document's rules, faithfully.

Survey: 360 degrees in four 90-degree turns in one sense, alternating from one survey to the
next (``quarter_tour``); each look marks the neighbouring area XH when an echo lies within it,
else XO. Choose direction: a suspected obstacle first, else the undetermined area needing the
smallest turn (``source_direction``). Spiral search: the first cell in the source's spiral
order (``map.search.spiral_first``) that is unknown or undetermined and that a route can reach
("if no route reaches any unknown point, the room is explored"). A walk stops at any echo nearer
than ``stop_distance``; the obstacle block is "about its own size". No coordination.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from bt_nao.behaviours.context import RobotContext
from bt_nao.behaviours.policy import Pick
from bt_nao.behaviours.tuning import Numbers
from bt_nao.geometry import Pose2D
from bt_nao.map.route import PASSABLE, STOP_AT
from bt_nao.map.search import spiral_first
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.policies.areas import source_direction
from bt_nao.policies.reach import region
from bt_nao.policies.tours import quarter_tour


@dataclass(frozen=True)
class SeedTuning(Numbers):
    """The seed policy's numbers (the base of the other policies' too)."""

    POSITIVE: ClassVar[tuple[str, ...]] = ("survey_reach", "survey_step")

    # The walk stops when the nearest sonar echo (from the transducer) is closer than this.
    stop_distance: float = 0.30
    # Depth of the confirmed obstacle block marked at the sonar distance ("about its own size").
    obstacle_reach: float = 0.30
    # Survey: the suspected (XO/XH) rectangle ahead of the footprint is this deep (one coarse cell).
    survey_reach: float = 0.30
    # Survey: an echo closer than front edge + reach + margin makes the neighbour a suspected
    # obstacle; only a sonar that proves the whole rectangle empty (plus this margin) marks XO.
    sonar_margin: float = 0.05
    # Survey turn step (the source's 90 degrees).
    survey_step: float = math.pi / 2.0
    # Choose direction: an adjacent area is undetermined when at least this fraction of its fine
    # cells is X, XO or XH, and "suspected obstacle" when at least this fraction is XH.
    undetermined_fraction: float = 0.25


class SeedPolicy:
    """The source document's rules (see the module docstring); implements ``Policy``."""

    name = "seed"
    TUNING: ClassVar[type[SeedTuning]] = SeedTuning
    passable = PASSABLE
    stop_at = STOP_AT  # the coarse states a route is cut at (the first one met after the start)
    # Every stopped route is a visit of its target, as when the baselines were measured
    # (``docs/benchmarks.md``): the seed and frontier keep those figures.
    avoids_stopped_steps = False

    def __init__(self, tuning: SeedTuning | None = None) -> None:
        self.tuning = tuning if tuning is not None else self.TUNING()
        self._sense = 1.0  # the sense of the next survey's turns (+1 counter-clockwise)

    def survey_update(self, ctx: RobotContext, pose: Pose2D, left: float, right: float) -> MapUpdate:
        """The source's survey mark from the distances (m, along the heading from the base) to
        which the left and right halves ahead are proven empty: XH when the nearer is within the
        neighbouring area (front edge + ``survey_reach`` + ``sonar_margin``), else XO over it."""
        t = self.tuning
        if min(left, right) <= ctx.front_offset() + t.survey_reach + t.sonar_margin:
            return ctx.footprint_update(UpdateKind.SUSPECTED_OBSTACLE, pose, reach=t.survey_reach)
        return ctx.footprint_update(UpdateKind.SUSPECTED_FREE, pose, reach=t.survey_reach)

    def side_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float) -> list[MapUpdate]:
        """The source marks only the strip ahead: none."""
        return []

    def moving_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float, *,
                     lag: float) -> list[MapUpdate]:
        """The source learns only when it stops to look: none."""
        return []

    def choose_direction(self, ctx: RobotContext) -> float | None:
        return source_direction(ctx, self.tuning.survey_reach, self.tuning.undetermined_fraction)

    def skip_survey(self, ctx: RobotContext) -> bool:
        return False  # the source always surveys

    def stop_distance(self, ctx: RobotContext) -> float:
        return self.tuning.stop_distance

    def obstacle_gaps(self, ctx: RobotContext, left: float, right: float) -> tuple[float, float]:
        """The source: each half up to its own sonar distance."""
        return left, right

    def obstacle_reach(self, ctx: RobotContext) -> float:
        return self.tuning.obstacle_reach

    def walk_on_known_free(self, ctx: RobotContext, pose: Pose2D, distance: float) -> bool:
        """The source: never, any echo nearer than the stop distance stops a walk."""
        return False

    def survey_plan(self, ctx: RobotContext) -> list[float]:
        """The source's survey: 360 degrees in four 90-degree steps (``quarter_tour``), the
        sense alternating from one survey to the next, so the surveys' turns add up to 0 or
        one full turn and a turn-scale error of the odometry cannot build up over them."""
        plan = quarter_tour(self._sense, self.tuning.survey_step)
        self._sense = -self._sense
        return plan

    def pick_target(self, ctx: RobotContext) -> Pick | None:
        """The first reachable candidate in spiral order from the robot's cell."""
        reg = region(ctx, self.passable)
        hits = np.argwhere(reg.candidates)
        if hits.size == 0:
            return None
        a, b = hits[spiral_first(hits[:, 0] - reg.start[0], hits[:, 1] - reg.start[1])]
        return Pick(reg.cell(a, b))

    def claim(self, ctx: RobotContext, target: tuple[int, int], utility: float) -> None:
        pass

    def release(self, ctx: RobotContext) -> None:
        pass
