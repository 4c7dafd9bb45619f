"""Map updates: the COORDINATION messages of the source, as geometry in the map frame.

A ``MapUpdate`` is what a robot discovered, in the form it is sent; ``apply`` turns it into cells
with the one writer for its kind. The robot that made it and every agent that receives it call
the same ``apply``, so there are never two pieces of code turning one message into cells.

Text forms (as the source writes them, shown by the spy and the logs):

- ``FREE position X``                    FREE_POSITION: the robot stands at ``pose``
- ``FREE from X1 to X2``                 FREE_SEGMENT: walked straight ``pose_from`` -> ``pose``
- ``OBS from X1 to X2 dist D1 to D2``    OBSTACLE: walked ``pose_from`` -> ``pose``, then the
                                         left/right sonar saw an obstacle at ``d_left``/``d_right``
- ``XO POS``                             SUSPECTED_FREE in front of the robot at ``pose``
- ``XH POS``                             SUSPECTED_OBSTACLE in front of the robot at ``pose``
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from bt_nao.geometry import Pose2D


class UpdateKind(IntEnum):
    FREE_POSITION = 1
    FREE_SEGMENT = 2
    OBSTACLE = 3
    SUSPECTED_FREE = 4
    SUSPECTED_OBSTACLE = 5


@dataclass(frozen=True)
class MapUpdate:
    """One discovery. ``width``/``length`` are the reporting body's footprint (m); ``reach`` is
    how far ahead a suspected mark or an obstacle block extends (m)."""

    kind: UpdateKind
    pose: Pose2D
    pose_from: Pose2D | None = None
    d_left: float = math.inf
    d_right: float = math.inf
    width: float = 0.30
    length: float = 0.30
    reach: float = 0.30

    def text(self) -> str:
        """The source document's text form of this update."""

        def p(q: Pose2D | None) -> str:
            q = q or self.pose
            return f"({q.x:.2f},{q.y:.2f},{math.degrees(q.theta):.0f})"

        if self.kind is UpdateKind.FREE_POSITION:
            return f"FREE position {p(self.pose)}"
        if self.kind is UpdateKind.FREE_SEGMENT:
            return f"FREE from {p(self.pose_from)} to {p(self.pose)}"
        if self.kind is UpdateKind.OBSTACLE:
            return f"OBS from {p(self.pose_from)} to {p(self.pose)} dist {self.d_left:.2f} to {self.d_right:.2f}"
        if self.kind is UpdateKind.SUSPECTED_FREE:
            return f"XO {p(self.pose)}"
        return f"XH {p(self.pose)}"
